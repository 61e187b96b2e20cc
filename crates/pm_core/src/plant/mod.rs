//! The truth plant: carriage (5) with friction and end stops, muscle pressures (3) fed by ISO 6358
//! valves, first-order spool lag. Carriage and pressures are integrated by RK4 in steps no longer than
//! `integration_step`; the spool lag, linear with the command held, is integrated exactly, and a step
//! ends where a spool passes through 0 (the valve switches there between supply and exhaust, a kink of
//! the flow that would cost RK4 its order), so the plant converges at fourth order with or without lag.
//!
//! State `[x_S, v_S, p_l, p_r, s_l, s_r]`. The carriage can also be held at a position or moved along a
//! prescribed path (a test bench for the pressure side): the pressures then see the prescribed motion.

mod integrator;
mod motion;

pub use motion::{Motion, Path};

use crate::effects::MaxwellSlip;
use crate::error::{finite, positive, Error, Result};
use crate::faults::FaultEffects;
use crate::model::{end_stop_force, Side};
use crate::params::PlantParams;
use crate::valve::Valve;

/// Number of plant states.
pub const NX: usize = 6;
/// Largest number of RK4 steps one call may take (bounded work).
pub const MAX_SUBSTEPS: usize = 10_000_000;

/// A plant's state at a [`Plant::mark`].
#[derive(Debug, Clone, Copy)]
pub struct PlantMark {
    state: [f64; NX],
    time: f64,
    end_stop_hit: bool,
    extra: ExtraState,
    faults: FaultEffects,
}

/// The simulated test rig.
#[derive(Debug, Clone)]
pub struct Plant {
    pub(super) params: PlantParams,
    pub(super) valve: Valve,
    pub(super) state: [f64; NX],
    pub(super) time: f64,
    pub(super) motion: Motion,
    pub(super) end_stop_hit: bool,
    /// Effect states (hysteresis sliders, reservoir pressures): see [`Plant::extra_state`].
    pub(super) extra: ExtraState,
    /// Faults acting on the plant now (see [`Plant::set_fault_effects`]).
    pub(super) faults: FaultEffects,
    /// The spool lag's decay over the last step length used: `(h, [exp(-h / 2 tau), exp(-h / tau)])`.
    pub(super) lag_decay: (f64, [f64; 2]),
}

/// The plant's states beyond the six of [`Plant::state`]: those of its effects
/// ([`crate::params::PlantEffects`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ExtraState {
    /// Maxwell-slip state of the left and right muscle (None: no hysteresis).
    pub hysteresis: Option<[MaxwellSlip; 2]>,
    /// Pressures of the left and right valve's supply reservoir, Pa (the constant supply pressure
    /// without reservoirs).
    pub supply: [f64; 2],
}

impl Plant {
    /// A plant at rest at mid-stroke with both muscles at 4 bar and closed spools.
    pub fn new(params: PlantParams) -> Result<Self> {
        let params = params.validated()?;
        let mid = 0.5 * params.axis.dl_max;
        let extra = ExtraState {
            hysteresis: params.effects.hysteresis.map(|h| {
                [
                    MaxwellSlip::new(h, params.axis.contraction(Side::Left, mid)),
                    MaxwellSlip::new(h, params.axis.contraction(Side::Right, mid)),
                ]
            }),
            supply: [params.supply_pressure; 2],
        };
        Ok(Plant {
            valve: Valve::of_plant(&params),
            params,
            state: [mid, 0.0, 4e5, 4e5, 0.0, 0.0],
            time: 0.0,
            motion: Motion::Free,
            end_stop_hit: false,
            extra,
            faults: FaultEffects::NONE,
            lag_decay: (0.0, [1.0; 2]),
        })
    }

    /// The parameters.
    pub fn params(&self) -> &PlantParams {
        &self.params
    }

    /// The valve model the plant uses.
    pub fn valve(&self) -> &Valve {
        &self.valve
    }

    /// The state `[x_S, v_S, p_l, p_r, s_l, s_r]`.
    pub fn state(&self) -> [f64; NX] {
        self.state
    }

    /// The states of the plant's effects (hysteresis, supply reservoirs).
    pub fn extra_state(&self) -> &ExtraState {
        &self.extra
    }

    /// The hysteresis force `F_H` of both muscles at the current state, N (0 without hysteresis).
    pub fn hysteresis_forces(&self) -> [f64; 2] {
        let s = &self.state;
        [
            self.hysteresis_force(0, s[0], s[2]),
            self.hysteresis_force(1, s[0], s[3]),
        ]
    }

    /// `F_H` of muscle `i` (0 left, 1 right) at position `x` and pressure `p`.
    #[inline(always)]
    fn hysteresis_force(&self, i: usize, x: f64, p: f64) -> f64 {
        match &self.extra.hysteresis {
            None => 0.0,
            Some(h) => {
                let side = if i == 0 { Side::Left } else { Side::Right };
                h[i].force(
                    self.params.axis.contraction(side, x),
                    p - self.params.atmospheric_pressure,
                )
            }
        }
    }

    /// Moves the hysteresis sliders to the current contraction (after an integration step), or relaxes
    /// them there (`relax`).
    fn update_hysteresis(&mut self, relax: bool) {
        self.update_hysteresis_at(self.state[0], relax);
    }

    fn update_hysteresis_at(&mut self, x: f64, relax: bool) {
        let a = self.params.axis;
        if let Some(h) = &mut self.extra.hysteresis {
            for (m, side) in h.iter_mut().zip(Side::BOTH) {
                let dl = a.contraction(side, x);
                if relax {
                    m.relax(dl);
                } else {
                    m.update(dl);
                }
            }
        }
    }

    /// Simulated time, s.
    pub fn time(&self) -> f64 {
        self.time
    }

    /// Sets the simulated time (the clock a prescribed path is read against).
    pub fn set_time(&mut self, t: f64) -> Result<()> {
        self.time = finite("t", t)?;
        Ok(())
    }

    /// True once the carriage has touched an end stop (sticky until [`Plant::clear_end_stop`]).
    pub fn end_stop_hit(&self) -> bool {
        self.end_stop_hit
    }

    /// Clears the end-stop flag.
    pub fn clear_end_stop(&mut self) {
        self.end_stop_hit = false;
    }

    /// Sets the faults acting on the plant from now on (supply, leaks, extra mass; see
    /// [`crate::faults`]).
    pub fn set_fault_effects(&mut self, faults: FaultEffects) {
        self.faults = faults;
    }

    /// What a step changes (state, clock, end-stop flag, effect states, fault effects), for
    /// [`Plant::rollback`].
    pub fn mark(&self) -> PlantMark {
        PlantMark {
            state: self.state,
            time: self.time,
            end_stop_hit: self.end_stop_hit,
            extra: self.extra,
            faults: self.faults,
        }
    }

    /// Takes back every step and fault effect since `m` (the motion mode is left as it is).
    pub fn rollback(&mut self, m: &PlantMark) {
        self.state = m.state;
        self.time = m.time;
        self.end_stop_hit = m.end_stop_hit;
        self.extra = m.extra;
        self.faults = m.faults;
    }

    /// The current motion mode.
    pub fn motion(&self) -> &Motion {
        &self.motion
    }

    /// Sets the state after checking it: finite, pressures positive, spools within [-1, 1]. On error the
    /// state is unchanged.
    pub fn set_state(&mut self, s: [f64; NX]) -> Result<()> {
        const NAMES: [&str; NX] = ["x_S", "v_S", "p_l", "p_r", "s_l", "s_r"];
        for (name, &v) in NAMES.iter().zip(&s) {
            finite(name, v)?;
        }
        positive("p_l", s[2])?;
        positive("p_r", s[3])?;
        check_command("s_l", s[4])?;
        check_command("s_r", s[5])?;
        self.state = s;
        self.apply_motion(self.time);
        self.update_hysteresis(true);
        Ok(())
    }

    /// Sets how the carriage moves; a held or prescribed carriage is put on its path at once.
    pub fn set_motion(&mut self, motion: Motion) -> Result<()> {
        if let Motion::Held(x) = motion {
            finite("x_S", x)?;
        }
        self.motion = motion;
        self.apply_motion(self.time);
        self.update_hysteresis(false);
        Ok(())
    }

    fn apply_motion(&mut self, t: f64) {
        match &self.motion {
            Motion::Free => {}
            Motion::Held(x) => {
                self.state[0] = *x;
                self.state[1] = 0.0;
            }
            Motion::Path(p) => {
                let (x, v) = p.eval(t);
                self.state[0] = x;
                self.state[1] = v;
            }
        }
    }

    /// The true mass flows into both muscles for the current state.
    pub fn mass_flows(&self) -> [f64; 2] {
        let sup = self.extra.supply;
        [
            self.valve_at(sup[0])
                .mass_flow(self.state[4], self.state[2]),
            self.valve_at(sup[1])
                .mass_flow(self.state[5], self.state[3]),
        ]
    }

    /// The valve fed at supply pressure `p_sup` (the plant's own valve without reservoirs).
    #[inline(always)]
    fn valve_at(&self, p_sup: f64) -> Valve {
        let mut v = self.valve;
        if self.params.effects.reservoir.is_some() {
            v.p_sup = p_sup;
        }
        v
    }

    /// The true (clipped) muscle forces `[F_l, F_r]` at the current state.
    pub fn muscle_forces(&self) -> [f64; 2] {
        let a = &self.params.axis;
        let x = self.state[0];
        let h = self.hysteresis_forces();
        [
            (a.muscle_force(Side::Left, x, self.state[2]) - h[0]).max(0.0),
            (a.muscle_force(Side::Right, x, self.state[3]) - h[1]).max(0.0),
        ]
    }

    /// Right-hand side of the plant ODE at time `t`, state `y`, spool commands `cmd`, into `dy`.
    /// With a spool lag of 0 the spools are algebraic (`s = cmd`) and their derivatives are 0.
    pub fn derivatives(&self, t: f64, y: &[f64; NX], cmd: &[f64; 2], dy: &mut [f64; NX]) {
        let mut d_sup = [0.0; 2];
        self.derivatives_with_supply(t, y, &self.extra.supply, cmd, dy, &mut d_sup);
    }

    /// [`Plant::derivatives`] at supply-reservoir pressures `sup`, with their rates into `d_sup` (0
    /// without reservoirs).
    pub fn derivatives_with_supply(
        &self,
        t: f64,
        y: &[f64; NX],
        sup: &[f64; 2],
        cmd: &[f64; 2],
        dy: &mut [f64; NX],
        d_sup: &mut [f64; 2],
    ) {
        let p = &self.params;
        let a = &p.axis;
        let (x, v) = match &self.motion {
            Motion::Free => (y[0], y[1]),
            Motion::Held(x) => (*x, 0.0),
            Motion::Path(path) => path.eval(t),
        };
        let tau = p.valve.time_constant;
        let (s_l, s_r) = if tau > 0.0 {
            (y[4], y[5])
        } else {
            (cmd[0], cmd[1])
        };
        let (p_l, p_r) = (y[2], y[3]);
        // A supply_drop fault replaces the valves' supply (reservoirs included); leaks vent to atmosphere.
        let e = &self.faults;
        let (flow_l, flow_r) = match &e.valve {
            Some(v) => (v.mass_flow(s_l, p_l), v.mass_flow(s_r, p_r)),
            // The common case: the valves' own supply (no copy of the valve model).
            None if p.effects.reservoir.is_none() => (
                self.valve.mass_flow(s_l, p_l),
                self.valve.mass_flow(s_r, p_r),
            ),
            None => (
                self.valve_at(sup[0]).mass_flow(s_l, p_l),
                self.valve_at(sup[1]).mass_flow(s_r, p_r),
            ),
        };
        if let Some(res) = &p.effects.reservoir {
            let draw_l = if s_l > 0.0 { flow_l } else { 0.0 };
            let draw_r = if s_r > 0.0 { flow_r } else { 0.0 };
            d_sup[0] = res.pressure_rate(a.rt0, sup[0], p.supply_pressure, draw_l);
            d_sup[1] = res.pressure_rate(a.rt0, sup[1], p.supply_pressure, draw_r);
        }
        let leak = |i: usize, p: f64| e.leak[i].map_or(0.0, |l| l.mass_flow(-1.0, p));
        let mdot_l = flow_l + leak(0, p_l);
        let mdot_r = flow_r + leak(1, p_r);
        dy[2] = a.pressure_rate(Side::Left, x, v, p_l, mdot_l);
        dy[3] = a.pressure_rate(Side::Right, x, v, p_r, mdot_r);
        if tau > 0.0 {
            dy[4] = (cmd[0] - y[4]) / tau;
            dy[5] = (cmd[1] - y[5]) / tau;
        } else {
            dy[4] = 0.0;
            dy[5] = 0.0;
        }
        if let Motion::Free = self.motion {
            let f_l =
                (a.muscle_force(Side::Left, x, p_l) - self.hysteresis_force(0, x, p_l)).max(0.0);
            let f_r =
                (a.muscle_force(Side::Right, x, p_r) - self.hysteresis_force(1, x, p_r)).max(0.0);
            let f_fric = p.friction.map_or(0.0, |f| f.force(v));
            let f_stop = end_stop_force(x, v, a.dl_max, p.end_stop_stiffness, p.end_stop_damping);
            dy[0] = v;
            dy[1] = (f_l - f_r - f_fric + f_stop) / (a.mass + e.extra_mass);
        } else {
            dy[0] = 0.0;
            dy[1] = 0.0;
        }
    }
}

/// Checks a spool command: finite and within [-1, 1].
pub fn check_command(field: &'static str, s: f64) -> Result<f64> {
    finite(field, s)?;
    if !(-1.0..=1.0).contains(&s) {
        return Err(Error::invalid(field, "must be within [-1, 1]", s));
    }
    Ok(s)
}
