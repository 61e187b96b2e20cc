//! The truth plant: carriage (5) with friction and end stops, muscle pressures (3) fed by ISO 6358
//! valves, first-order spool lag. Carriage and pressures are integrated by RK4 in steps no longer than
//! `integration_step`; the spool lag, linear with the command held, is integrated exactly, and a step
//! ends where a spool passes through 0 (the valve switches there between supply and exhaust, a kink of
//! the flow that would cost RK4 its order), so the plant converges at fourth order with or without lag.
//!
//! State `[x_S, v_S, p_l, p_r, s_l, s_r]`. The carriage can also be held at a position or moved along a
//! prescribed path (a test bench for the pressure side): the pressures then see the prescribed motion.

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

/// How the carriage moves.
#[derive(Debug, Clone, PartialEq)]
pub enum Motion {
    /// Newton's law (5) with friction and end stops.
    Free,
    /// Held at a position (velocity zero).
    Held(f64),
    /// Moved along a path: samples `t`, `x`, `v`, cubic Hermite between them (held past the end).
    Path(Path),
}

/// A prescribed carriage path, C1 (cubic Hermite on position and velocity samples).
#[derive(Debug, Clone, PartialEq)]
pub struct Path {
    t: Vec<f64>,
    x: Vec<f64>,
    v: Vec<f64>,
}

impl Path {
    /// A path through the samples `(t, x, v)`; `t` strictly increasing, at least two samples.
    pub fn new(t: Vec<f64>, x: Vec<f64>, v: Vec<f64>) -> Result<Self> {
        if t.len() < 2 {
            return Err(Error::invalid(
                "t",
                "a path needs at least two samples",
                t.len() as f64,
            ));
        }
        if x.len() != t.len() {
            return Err(Error::invalid(
                "x",
                "must have the length of t",
                x.len() as f64,
            ));
        }
        if v.len() != t.len() {
            return Err(Error::invalid(
                "v",
                "must have the length of t",
                v.len() as f64,
            ));
        }
        for &ti in &t {
            finite("t", ti)?;
        }
        for w in t.windows(2) {
            if w[1] <= w[0] {
                return Err(Error::invalid("t", "must be strictly increasing", w[1]));
            }
        }
        for (&xi, &vi) in x.iter().zip(&v) {
            finite("x", xi)?;
            finite("v", vi)?;
        }
        Ok(Path { t, x, v })
    }

    /// Position and velocity at time `t` (end samples held outside, velocity zero there).
    pub fn eval(&self, t: f64) -> (f64, f64) {
        let n = self.t.len();
        if t <= self.t[0] {
            return (self.x[0], if t == self.t[0] { self.v[0] } else { 0.0 });
        }
        if t >= self.t[n - 1] {
            return (
                self.x[n - 1],
                if t == self.t[n - 1] {
                    self.v[n - 1]
                } else {
                    0.0
                },
            );
        }
        let i = self.t.partition_point(|&ti| ti <= t) - 1;
        let (t0, t1) = (self.t[i], self.t[i + 1]);
        let h = t1 - t0;
        let s = (t - t0) / h;
        let (x0, x1, m0, m1) = (self.x[i], self.x[i + 1], self.v[i] * h, self.v[i + 1] * h);
        let s2 = s * s;
        let s3 = s2 * s;
        let x = (2.0 * s3 - 3.0 * s2 + 1.0) * x0
            + (s3 - 2.0 * s2 + s) * m0
            + (-2.0 * s3 + 3.0 * s2) * x1
            + (s3 - s2) * m1;
        let dx = (6.0 * s2 - 6.0 * s) * x0
            + (3.0 * s2 - 4.0 * s + 1.0) * m0
            + (-6.0 * s2 + 6.0 * s) * x1
            + (3.0 * s2 - 2.0 * s) * m1;
        (x, dx / h)
    }
}

/// The simulated test rig.
#[derive(Debug, Clone)]
pub struct Plant {
    params: PlantParams,
    valve: Valve,
    state: [f64; NX],
    time: f64,
    motion: Motion,
    end_stop_hit: bool,
    /// Effect states (hysteresis sliders, reservoir pressures): see [`Plant::extra_state`].
    extra: ExtraState,
    /// Faults acting on the plant now (see [`Plant::set_fault_effects`]).
    faults: FaultEffects,
    /// The spool lag's decay over the last step length used: `(h, [exp(-h / 2 tau), exp(-h / tau)])`.
    lag_decay: (f64, [f64; 2]),
}

/// The plant's states beyond the six of [`Plant::state`]: those of its effects
/// ([`crate::effects::PlantEffects`]).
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

    /// Advances by `dt` with the spool commands `(s_l, s_r)` held, in RK4 steps no longer than the
    /// integration step. Checks its input first; on error the state is unchanged. Allocation-free.
    pub fn step(&mut self, s_l: f64, s_r: f64, dt: f64) -> Result<()> {
        self.step_with(s_l, s_r, dt, |_, _| {})
    }

    /// [`Plant::step`], calling `on_step(t, state)` after every integration step (the hook the sensor
    /// delays record the plant's history with).
    pub fn step_with(
        &mut self,
        s_l: f64,
        s_r: f64,
        dt: f64,
        mut on_step: impl FnMut(f64, &[f64; NX]),
    ) -> Result<()> {
        check_command("s_l", s_l)?;
        check_command("s_r", s_r)?;
        let dt = positive("dt", dt)?;
        let n = (dt / self.params.integration_step - 1e-9).ceil().max(1.0);
        if n > MAX_SUBSTEPS as f64 {
            return Err(Error::invalid(
                "dt",
                "needs more than 1e7 integration steps",
                dt,
            ));
        }
        let cmd = [s_l, s_r];
        let tau = self.params.valve.time_constant;
        let (t0, before, hit_before, supply_before) =
            (self.time, self.state, self.end_stop_hit, self.extra.supply);
        // The hysteresis state (two element arrays) is copied only when there is one.
        let extra_before = self.extra.hysteresis.is_some().then_some(self.extra);
        if tau <= 0.0 {
            self.state[4] = s_l;
            self.state[5] = s_r;
        }
        // A lagged spool moves monotonically toward its held command and passes through 0 (where the
        // valve switches between supply and exhaust, a kink of the flow) at most once: the interval is cut
        // there, so that no RK4 step integrates across the switch.
        let mut cuts = [dt; 2];
        if tau > 0.0 {
            for (c, (&s0, &u)) in cuts.iter_mut().zip(self.state[4..6].iter().zip(&cmd)) {
                if let Some(t) = zero_crossing(s0, u, tau) {
                    *c = t.min(dt);
                }
            }
            if cuts[1] < cuts[0] {
                cuts.swap(0, 1);
            }
        }
        let h_max = self.params.integration_step;
        let mut t_seg = 0.0;
        for t_cut in [cuts[0], cuts[1], dt] {
            let len = t_cut - t_seg;
            // A piece too short to move the clock (absolute times, as the hook sees them) is merged
            // into the next one.
            if len <= 1e-12 * dt || t0 + t_cut <= t0 + t_seg {
                continue;
            }
            let n = (len / h_max - 1e-9).ceil().max(1.0) as usize;
            let h = len / n as f64;
            // The spool lag, exact for a held command: s(t + h) = u + (s(t) - u) exp(-h / tau); the
            // decay is computed once per step length (every sample has the same steps but at a cut).
            let decay = if tau <= 0.0 {
                [1.0; 2]
            } else if self.lag_decay.0 == h {
                self.lag_decay.1
            } else {
                let half = (-0.5 * h / tau).exp();
                self.lag_decay = (h, [half, half * half]);
                self.lag_decay.1
            };
            for i in 0..n {
                self.rk4(t0 + t_seg + i as f64 * h, h, &cmd, &decay);
                // The last step of a piece ends exactly at its cut.
                let t = if i + 1 == n {
                    t0 + t_cut
                } else {
                    t0 + t_seg + (i + 1) as f64 * h
                };
                if self.extra.hysteresis.is_some() {
                    let x = match &self.motion {
                        Motion::Free => self.state[0],
                        Motion::Held(x) => *x,
                        Motion::Path(p) => p.eval(t).0,
                    };
                    self.update_hysteresis_at(x, false);
                }
                on_step(t, &self.state);
            }
            t_seg = t_cut;
        }
        if !self.state.iter().all(|v| v.is_finite())
            || self.state[2] <= 0.0
            || self.state[3] <= 0.0
            || !self.extra.supply.iter().all(|p| p.is_finite() && *p > 0.0)
        {
            self.state = before;
            self.end_stop_hit = hit_before;
            match extra_before {
                Some(e) => self.extra = e,
                None => self.extra.supply = supply_before,
            }
            return Err(Error::Solver {
                reason: "plant integration diverged (non-finite or non-positive pressure); \
                         try a smaller plant.integration_step",
            });
        }
        self.time = t0 + dt;
        self.apply_motion(self.time);
        Ok(())
    }

    /// One RK4 step of length `h`; `decay` is `[exp(-h / 2 tau), exp(-h / tau)]` of the spool lag.
    fn rk4(&mut self, t: f64, h: f64, cmd: &[f64; 2], decay: &[f64; 2]) {
        if self.params.effects.reservoir.is_none() {
            self.rk4_stages::<false>(t, h, cmd, decay);
        } else {
            self.rk4_stages::<true>(t, h, cmd, decay);
        }
        if let Motion::Free = self.motion {
            let x = self.state[0];
            if !(0.0..=self.params.axis.dl_max).contains(&x) {
                self.end_stop_hit = true;
            }
        }
    }

    /// The four RK4 stages. With `RESERVOIRS` the supply reservoirs' pressures ride along; without,
    /// the supply pressures are constant and are not integrated (the same arithmetic on the states).
    /// The spools are not integrated by RK4: each stage sees the exact lagged spool at its time (`decay`),
    /// and the step ends on it (with no lag the spools are the commands and `decay` is 1).
    #[inline]
    fn rk4_stages<const RESERVOIRS: bool>(
        &mut self,
        t: f64,
        h: f64,
        cmd: &[f64; 2],
        decay: &[f64; 2],
    ) {
        let y = self.state;
        let spool = |e: f64| [cmd[0] + (y[4] - cmd[0]) * e, cmd[1] + (y[5] - cmd[1]) * e];
        let (mid, end) = (spool(decay[0]), spool(decay[1]));
        let r = self.extra.supply;
        let mut k1 = [0.0; NX];
        let mut k2 = [0.0; NX];
        let mut k3 = [0.0; NX];
        let mut k4 = [0.0; NX];
        let mut tmp = [0.0; NX];
        let (mut q1, mut q2, mut q3, mut q4, mut rt) = ([0.0; 2], [0.0; 2], [0.0; 2], [0.0; 2], r);
        self.derivatives_with_supply(t, &y, &r, cmd, &mut k1, &mut q1);
        axpy(&y, 0.5 * h, &k1, &mut tmp);
        [tmp[4], tmp[5]] = mid;
        if RESERVOIRS {
            axpy2(&r, 0.5 * h, &q1, &mut rt);
        }
        self.derivatives_with_supply(t + 0.5 * h, &tmp, &rt, cmd, &mut k2, &mut q2);
        axpy(&y, 0.5 * h, &k2, &mut tmp);
        [tmp[4], tmp[5]] = mid;
        if RESERVOIRS {
            axpy2(&r, 0.5 * h, &q2, &mut rt);
        }
        self.derivatives_with_supply(t + 0.5 * h, &tmp, &rt, cmd, &mut k3, &mut q3);
        axpy(&y, h, &k3, &mut tmp);
        [tmp[4], tmp[5]] = end;
        if RESERVOIRS {
            axpy2(&r, h, &q3, &mut rt);
        }
        self.derivatives_with_supply(t + h, &tmp, &rt, cmd, &mut k4, &mut q4);
        for i in 0..4 {
            self.state[i] = y[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
        [self.state[4], self.state[5]] = end;
        if RESERVOIRS {
            for i in 0..2 {
                self.extra.supply[i] = r[i] + h / 6.0 * (q1[i] + 2.0 * q2[i] + 2.0 * q3[i] + q4[i]);
            }
        }
    }
}

#[inline(always)]
fn axpy2(y: &[f64; 2], a: f64, k: &[f64; 2], out: &mut [f64; 2]) {
    out[0] = y[0] + a * k[0];
    out[1] = y[1] + a * k[1];
}

#[inline(always)]
fn axpy(y: &[f64; NX], a: f64, k: &[f64; NX], out: &mut [f64; NX]) {
    for i in 0..NX {
        out[i] = y[i] + a * k[i];
    }
}

/// The time at which a spool at `s0`, lagging with time constant `tau` behind the held command `u`,
/// passes through 0: `tau ln(1 - s0 / u)`, when `s0` and `u` have opposite signs (None otherwise).
#[inline]
fn zero_crossing(s0: f64, u: f64, tau: f64) -> Option<f64> {
    (s0 * u < 0.0).then(|| tau * (-s0 / u).ln_1p())
}

/// Checks a spool command: finite and within [-1, 1].
pub fn check_command(field: &'static str, s: f64) -> Result<f64> {
    finite(field, s)?;
    if !(-1.0..=1.0).contains(&s) {
        return Err(Error::invalid(field, "must be within [-1, 1]", s));
    }
    Ok(s)
}
