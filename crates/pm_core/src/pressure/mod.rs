//! Inner pressure loops (paper §3.1, §3.2, §5.2): per muscle, the gain-scheduled
//! nonlinear H2-optimal feedback (13)-(15) from Lukes' power series, the flatness feedforward (16) and
//! the compensation of the valve characteristic by its inverse.
//!
//! Each step: the coefficients k1..k4 of (13) at the measured `x_S`, `v_S` ([`Schedule`]); the expansion
//! (14) about the absolute pressure 0; the weights (15) from the bandwidth sigma of the linearised loop
//! (`r_p = 1`, `q_p = (sigma^2 - f_1^2) / g_0^2`) or given; the Lukes law `u_FB` of degree K
//! ([`crate::lukes`]); then `u = u_FF + u_FB(p)` with
//! `u_FF = (V/n + dV/dp p_d) dp_d/dt + dV/ddl ddl/dx v_S p_d - u_FB(p_d)` (16), `mdot = u / (R T0)` and the
//! spool command from the inverse valve characteristic at the measured pressure, saturated to [-1, 1].
//! Nothing here allocates; errors are values and leave the controller as it was.

mod coupled;
mod pair;
mod schedule;

pub use coupled::{error_problem, CoupledLaw, GRID_NODES, MAX_COUPLED_DEGREE};
pub use pair::PressureLoops;
pub use schedule::{Schedule, PRESSURE_SCALE};

use crate::error::{finite, Error, Result};
use crate::lukes::{horner, Names, ScalarLaw, MAX_DEGREE, N_COEFF};
use crate::model::Side;
use crate::params::{AxisModel, ValveParams, P_ATM, P_SUP, RHO0};
use crate::schema::{check, check_in, Section};
use crate::valve::Valve;

/// Default degree of the Lukes law (the paper: 3).
pub const DEFAULT_LUKES_DEGREE: usize = 3;
/// Default bandwidth of the linearised pressure loop, 1/s.
pub const DEFAULT_PRESSURE_BANDWIDTH: f64 = 80.0;

const WEIGHT_NAMES: Names = [
    "pressure_loop.expansion.f",
    "pressure_loop.expansion.g",
    "controller.pressure_weights.q",
    "controller.pressure_weights.r",
    "controller.lukes_degree",
];
const BANDWIDTH_NAMES: Names = [
    "pressure_loop.expansion.f",
    "pressure_loop.expansion.g",
    "controller.pressure_bandwidth",
    "controller.pressure_bandwidth",
    "controller.lukes_degree",
];

/// How the weights (15) are chosen.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum PressureTuning {
    /// Bandwidth sigma (1/s) of the linearised loop at every operating point:
    /// `r_p = 1`, `q_p = (sigma^2 - f_1^2) / g_0^2`.
    Bandwidth(f64),
    /// Constant weights for pressure in bar and `u` in bar m^3/s.
    Weights {
        /// State weight q_p (> 0).
        q: f64,
        /// Input weight r_p (> 0).
        r: f64,
    },
}

/// Which feedback law the two pressure loops use.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum PressureLaw {
    /// The paper's two scheduled scalar laws (13)-(15) with the feedforward (16) (default).
    #[default]
    Scalar,
    /// One coupled law for both loops from the multivariable Lukes method in error coordinates, with
    /// the bandwidth `mean_bandwidth` (1/s) for the mean-pressure error and `difference_bandwidth` for
    /// the pressure-difference error (see [`CoupledLaw`]); its degree is `lukes_degree` (`<= 7`). The
    /// scalar laws are still scheduled (and their tuning checked) but not applied.
    Coupled {
        /// Bandwidth sigma_M of the mean-pressure error, 1/s.
        mean_bandwidth: f64,
        /// Bandwidth sigma_D of the pressure-difference error, 1/s.
        difference_bandwidth: f64,
    },
}

/// Options of the pressure controller (the `[controller]` keys `lukes_degree`, `pressure_bandwidth`,
/// `pressure_weights`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PressureOptions {
    /// Degree K of the Lukes law, `1..=MAX_DEGREE` (default 3).
    pub lukes_degree: usize,
    /// Weights of (15) (default: bandwidth 80 1/s).
    pub tuning: PressureTuning,
    /// Use the measured velocity in the scheduling and the motion term of (16) (default true). Off:
    /// scheduling at `v_S = 0` and no motion term (for comparisons).
    pub motion_terms: bool,
    /// Supply pressure of the controller's valve model, Pa (`controller.model.supply_pressure`,
    /// default 7e5).
    pub supply_pressure: f64,
    /// The controller's valve model (`controller.model.valve`; its time constant is not used: the
    /// inverse valve characteristic is static).
    pub valve: ValveParams,
    /// The feedback law (default: the paper's scalar laws).
    pub law: PressureLaw,
}

impl Default for PressureOptions {
    fn default() -> Self {
        PressureOptions {
            lukes_degree: DEFAULT_LUKES_DEGREE,
            tuning: PressureTuning::Bandwidth(DEFAULT_PRESSURE_BANDWIDTH),
            motion_terms: true,
            supply_pressure: P_SUP,
            valve: ValveParams::NOMINAL,
            law: PressureLaw::Scalar,
        }
    }
}

impl PressureOptions {
    /// Checks every field (ranges of the schema; errors name the `controller` keys).
    pub fn validate(&self) -> Result<()> {
        check("controller.lukes_degree", self.lukes_degree as f64)?;
        match self.tuning {
            PressureTuning::Bandwidth(s) => {
                check("controller.pressure_bandwidth", s)?;
            }
            PressureTuning::Weights { q, r } => {
                check("controller.pressure_weights.q", q)?;
                check("controller.pressure_weights.r", r)?;
            }
        }
        if let PressureLaw::Coupled {
            mean_bandwidth,
            difference_bandwidth,
        } = self.law
        {
            coupled::check_options(mean_bandwidth, difference_bandwidth, self.lukes_degree)?;
        }
        check_in(
            Section::ControllerModel,
            "supply_pressure",
            self.supply_pressure,
        )?;
        self.valve.validate(Section::ControllerModel)?;
        Ok(())
    }
}

/// The feedback law at one operating point: the schedule, the weights and the Lukes coefficients.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScheduledLaw {
    /// Coefficients k1..k4 of (13).
    pub schedule: Schedule,
    /// State weight q_p used (pressure in bar, u in bar m^3/s).
    pub q: f64,
    /// Input weight r_p used.
    pub r: f64,
    law: ScalarLaw,
}

impl ScheduledLaw {
    /// Schedules and solves the law for muscle `side` at `x_s`, `v_s`: (13), (14), weights, Lukes.
    pub fn new(
        model: &AxisModel,
        side: Side,
        x_s: f64,
        v_s: f64,
        tuning: PressureTuning,
        degree: usize,
    ) -> Result<Self> {
        let mut law = Self::ZERO;
        law.solve_into(model, side, x_s, v_s, tuning, degree)?;
        Ok(law)
    }

    /// A slot for [`ScheduledLaw::solve_into`].
    const ZERO: ScheduledLaw = ScheduledLaw {
        schedule: Schedule {
            k1: 0.0,
            k2: 0.0,
            k3: 0.0,
            k4: 0.0,
            n: 0.0,
        },
        q: 0.0,
        r: 0.0,
        law: ScalarLaw::ZERO,
    };

    /// [`ScheduledLaw::new`] written into `self` (the per-sample path: no copy of the law). On error
    /// `self` may be partly written.
    pub fn solve_into(
        &mut self,
        model: &AxisModel,
        side: Side,
        x_s: f64,
        v_s: f64,
        tuning: PressureTuning,
        degree: usize,
    ) -> Result<()> {
        let schedule = Schedule::at(model, side, x_s, v_s)?;
        let mut f = [0.0; N_COEFF];
        let mut g = [0.0; N_COEFF];
        schedule.expand(degree, &mut f, &mut g);
        let (q, r, names) = match tuning {
            PressureTuning::Bandwidth(sigma) => {
                let (f1, g0) = (f[1], g[0]);
                if sigma.is_nan() || sigma <= f1.abs() {
                    return Err(Error::invalid(
                        "controller.pressure_bandwidth",
                        "must exceed |f_1| of the scheduled expansion",
                        sigma,
                    ));
                }
                ((sigma * sigma - f1 * f1) / (g0 * g0), 1.0, &BANDWIDTH_NAMES)
            }
            PressureTuning::Weights { q, r } => (q, r, &WEIGHT_NAMES),
        };
        let d = degree.min(MAX_DEGREE);
        self.law
            .solve_into(&f[..=d], &g[..d.max(1)], q, r, degree, names)?;
        self.schedule = schedule;
        self.q = q;
        self.r = r;
        Ok(())
    }

    /// The Lukes law in the internal units (x in bar, u in bar m^3/s).
    pub fn scaled_law(&self) -> &ScalarLaw {
        &self.law
    }

    /// `u_FB(p)` in W (`R T0 mdot`), `p` absolute in Pa.
    #[inline]
    pub fn feedback(&self, p: f64) -> f64 {
        PRESSURE_SCALE * self.law.eval(p / PRESSURE_SCALE)
    }

    /// The linear part `u_1 p` of `u_FB(p)`, W.
    #[inline]
    pub fn feedback_linear(&self, p: f64) -> f64 {
        self.law.feedback()[1] * p
    }

    /// The nonlinear part (degree 2 and above) of `u_FB(p)`, W.
    #[inline]
    pub fn feedback_nonlinear(&self, p: f64) -> f64 {
        let c = self.law.feedback();
        let x = p / PRESSURE_SCALE;
        PRESSURE_SCALE * x * x * horner(&c[2..], x)
    }
}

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
        self.check(x_s, v_s, p, p_d, dp_d)?;
        let v = if self.options.motion_terms { v_s } else { 0.0 };
        let u_ff = self.flat_input(x_s, v, p_d, dp_d) - law.feedback(p_d);
        let u_fb = law.feedback(p);
        self.actuate(u_ff, u_fb, p)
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
