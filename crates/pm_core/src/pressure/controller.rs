//! The pressure controller of one muscle: the gain-scheduled law (13)-(15) prepared per sample into a
//! pending slot and committed with the step, the flatness feedforward (16) and the inverse valve
//! characteristic.

use super::law::ScheduledLaw;
use super::options::PressureOptions;
use crate::consts::{P_ATM, RHO0};
use crate::error::{finite, Error, Result};
use crate::limits::Section;
use crate::model::Side;
use crate::params::AxisModel;
use crate::valve::Valve;

/// What one step of a pressure controller produced.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PressureOutput {
    /// Spool command in [-1, 1].
    pub spool: f64,
    /// `u = u_FF + u_FB(p)`, W (`R T0 mdot`).
    pub u: f64,
    /// Feedforward (16) including `-u_FB(p_d)`, W.
    pub u_ff: f64,
    /// Feedback `u_FB(p)`, W.
    pub u_fb: f64,
    /// Demanded mass flow `u / (R T0)`, kg/s.
    pub mass_flow: f64,
    /// True where the valve cannot deliver the demanded flow at the measured pressure.
    pub capped: bool,
}

/// The pressure controller of one muscle.
#[derive(Clone)]
pub struct PressureController {
    model: AxisModel,
    side: Side,
    valve: Valve,
    options: PressureOptions,
    /// Two law slots: the committed one (`cur`, None before the first step) and the pending one the
    /// next step schedules into (no copies per sample).
    laws: [ScheduledLaw; 2],
    cur: Option<usize>,
    last: PressureOutput,
    names: [&'static str; 3],
}

/// The controller's state: the pending law slot is scratch (what a step schedules before it commits)
/// and is not shown, so that a step rejected before its commit leaves the Debug form unchanged.
impl std::fmt::Debug for PressureController {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("PressureController")
            .field("model", &self.model)
            .field("side", &self.side)
            .field("valve", &self.valve)
            .field("options", &self.options)
            .field("last_law", &self.last_law())
            .field("last", &self.last)
            .finish()
    }
}

impl PressureController {
    /// A controller for muscle `side` on the axis `model` (the controller's model: normally
    /// [`AxisModel::NOMINAL`]); the valve model is `options.valve` on `options.supply_pressure`.
    pub fn new(model: AxisModel, side: Side, options: PressureOptions) -> Result<Self> {
        model.validate(Section::ControllerModel)?;
        options.validate()?;
        let valve = Valve::from_params(&options.valve, RHO0, options.supply_pressure, P_ATM);
        let names = match side {
            Side::Left => ["p_l", "p_ld", "dp_ld"],
            Side::Right => ["p_r", "p_rd", "dp_rd"],
        };
        Ok(PressureController {
            model,
            side,
            valve,
            options,
            laws: [ScheduledLaw::ZERO; 2],
            cur: None,
            last: PressureOutput::default(),
            names,
        })
    }

    /// The muscle this controller drives.
    pub fn side(&self) -> Side {
        self.side
    }

    /// The options.
    pub fn options(&self) -> &PressureOptions {
        &self.options
    }

    /// The controller's valve model.
    pub fn valve(&self) -> &Valve {
        &self.valve
    }

    /// The law of the last successful step (None before the first).
    pub fn last_law(&self) -> Option<&ScheduledLaw> {
        self.cur.map(|c| &self.laws[c])
    }

    /// The slot the next step schedules into.
    #[inline]
    fn pending_slot(&self) -> usize {
        self.cur.map_or(0, |c| 1 - c)
    }

    /// Schedules the law of the next step at the measured `x_s`, `v_s` into the pending slot (at
    /// `v_S = 0` with the motion terms off); the committed law and output are untouched, so a caller that
    /// must not change state on error prepares first.
    #[inline]
    pub fn prepare(&mut self, x_s: f64, v_s: f64) -> Result<()> {
        finite("x_S", x_s)?;
        finite("v_S", v_s)?;
        let v = if self.options.motion_terms { v_s } else { 0.0 };
        let k = self.pending_slot();
        self.laws[k].solve_into(
            &self.model,
            self.side,
            x_s,
            v,
            self.options.tuning,
            self.options.lukes_degree,
        )
    }

    /// The law [`PressureController::prepare`] scheduled.
    #[inline]
    pub fn pending_law(&self) -> &ScheduledLaw {
        &self.laws[self.pending_slot()]
    }

    /// Commits the prepared law with the output computed with it.
    #[inline]
    pub fn commit(&mut self, out: PressureOutput) {
        self.cur = Some(self.pending_slot());
        self.last = out;
    }

    /// The output of the last successful step.
    pub fn last_output(&self) -> &PressureOutput {
        &self.last
    }

    /// The flatness feedforward (16) without the `-u_FB(p_d)` term, W: what (13) needs to follow
    /// `p_d`, `dp_d` at `x_s`, `v_s` exactly.
    #[inline]
    pub fn flat_input(&self, x_s: f64, v_s: f64, p_d: f64, dp_d: f64) -> f64 {
        let dl = self.model.contraction(self.side, x_s);
        let (vol, dv_ddl, dv_dp) = self.model.volume_partials(dl, p_d);
        (vol / self.model.n + dv_dp * p_d) * dp_d + dv_ddl * self.side.ddl_dx() * v_s * p_d
    }

    /// One inner sample: measured carriage position `x_s` (m), velocity `v_s` (m/s) and muscle pressure
    /// `p` (Pa), desired pressure `p_d` (Pa) and its rate `dp_d` (Pa/s). Returns the spool command and
    /// diagnostics. Non-finite or non-positive pressures, non-finite position/velocity/rate are
    /// [`Error::InvalidInput`] and leave the controller unchanged. Allocation-free.
    pub fn step(
        &mut self,
        x_s: f64,
        v_s: f64,
        p: f64,
        p_d: f64,
        dp_d: f64,
    ) -> Result<PressureOutput> {
        self.prepare(x_s, v_s)?;
        let out = self.output(self.pending_law(), x_s, v_s, p, p_d, dp_d)?;
        self.commit(out);
        Ok(out)
    }

    /// Checks the inputs of a step (finite, pressures positive) without changing anything.
    #[inline]
    pub fn check(&self, x_s: f64, v_s: f64, p: f64, p_d: f64, dp_d: f64) -> Result<()> {
        let [np, npd, ndpd] = self.names;
        finite("x_S", x_s)?;
        finite("v_S", v_s)?;
        check_pressure(np, p)?;
        check_pressure(npd, p_d)?;
        finite(ndpd, dp_d)?;
        Ok(())
    }

    /// The output of a step with a law scheduled at the same `x_s`, `v_s` (normally
    /// [`PressureController::pending_law`]):
    /// feedforward (16) plus feedback, mass flow, inverse valve; computed without changing anything.
    pub fn output(
        &self,
        law: &ScheduledLaw,
        x_s: f64,
        v_s: f64,
        p: f64,
        p_d: f64,
        dp_d: f64,
    ) -> Result<PressureOutput> {
        let u_ff = self.checked_flat_input(x_s, v_s, p, p_d, dp_d)? - law.feedback(p_d);
        let u_fb = law.feedback(p);
        self.actuate(u_ff, u_fb, p)
    }

    /// The feedforward (16) at `p_d` after checking the inputs ([`PressureController::check`]); the motion
    /// term only with `motion_terms`.
    #[inline]
    fn checked_flat_input(&self, x_s: f64, v_s: f64, p: f64, p_d: f64, dp_d: f64) -> Result<f64> {
        self.check(x_s, v_s, p, p_d, dp_d)?;
        let v = if self.options.motion_terms { v_s } else { 0.0 };
        Ok(self.flat_input(x_s, v, p_d, dp_d))
    }

    /// The output for the input `u = u_ff + u_fb` (W) at the measured pressure `p`: mass flow and the
    /// spool command from the inverse valve characteristic.
    #[inline]
    fn actuate(&self, u_ff: f64, u_fb: f64, p: f64) -> Result<PressureOutput> {
        let u = u_ff + u_fb;
        let mdot = u / self.model.rt0;
        if !mdot.is_finite() {
            return Err(Error::Solver {
                reason: "pressure law produced a non-finite mass flow",
            });
        }
        let (spool, capped) = self.valve.inverse(mdot, p);
        Ok(PressureOutput {
            spool: spool.clamp(-1.0, 1.0),
            u,
            u_ff,
            u_fb,
            mass_flow: mdot,
            capped,
        })
    }

    /// The output of one muscle under the coupled law: `v_fb` is this muscle's entry of
    /// [`CoupledLaw::feedback`]; `u_ff` is the feedforward (16) at `p_d` (without `-u_FB(p_d)`), `u_fb` the
    /// motion term's correction to the measured pressure plus `v_fb`. Checks the inputs like
    /// [`PressureController::output`]; changes nothing.
    #[allow(clippy::too_many_arguments)]
    pub fn output_coupled(
        &self,
        law: &ScheduledLaw,
        x_s: f64,
        v_s: f64,
        p: f64,
        p_d: f64,
        dp_d: f64,
        v_fb: f64,
    ) -> Result<PressureOutput> {
        let u_ff = self.checked_flat_input(x_s, v_s, p, p_d, dp_d)?;
        let s = &law.schedule;
        let motion = |q: f64| (s.k1 + s.k2 * q) * q;
        let u_fb = motion(p) - motion(p_d) + v_fb;
        self.actuate(u_ff, u_fb, p)
    }
}

#[inline]
fn check_pressure(field: &'static str, p: f64) -> Result<f64> {
    finite(field, p)?;
    if p <= 0.0 {
        return Err(Error::invalid(
            field,
            "must be > 0 (absolute pressure, Pa)",
            p,
        ));
    }
    Ok(p)
}
