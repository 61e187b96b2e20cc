//! The cascade controller of the paper (§3-§5): NMPC of position and mean pressure (17)-(47) every
//! t_s, the Lukes pressure loops (13)-(16) with the inverse valve characteristic and the disturbance
//! observer (§5.2) every inner sample Dt, the reference evaluated from the trajectory's moves at each
//! sample (or read from arrays sampled on the inner grid). Every part takes its model from the
//! controller's model (`[controller.model]`, default the datasheet model).
//!
//! Between two NMPC samples the desired pressures are interpolated from the applied input `u_1` toward the
//! next one `u_2` of the improved horizon: `p_d(t) = u_1 + (t - t_k)(u_2 - u_1)/t_s`.
//! Horizon stage `i` (1-based) of the sample at `t_k` belongs to the reference at `t_k + (i-1) t_s`; the
//! appended input (31) is (47) at `t_k + M t_s`, the error points are the reference states at
//! `t_k + i_j t_s`. The optional mean-pressure row targets the mean of the appended input, p_Md at
//! `t_k + M t_s`, one sample after the stage it weights (no extra argument; one sample of a smooth
//! reference). A step allocates nothing, never panics and does bounded work.

use crate::error::{finite, Error, Result};
use crate::flat::desired_pressures;
use crate::model::Side;
use crate::nmpc::{Initialisation, Nmpc, NmpcConfig, StepInfo};
use crate::observer::{DisturbanceObserver, ObserverEstimate};
use crate::params::{AxisModel, ModelParams};
use crate::pressure::{PressureLoops, PressureOptions};
use crate::schema::Section;
use crate::supervisor::Brake;
use crate::trajectory::{Channel, Moves};

/// The reference of the controller on the inner grid `t = k Dt`: evaluated from the trajectory's moves
/// at each sample (memory independent of the run's length), or read from arrays sampled beforehand
/// (past their end the last position and mean pressure hold with `v = a = 0`).
#[derive(Debug, Clone, PartialEq)]
pub struct Reference {
    source: Source,
}

#[derive(Debug, Clone, PartialEq)]
enum Source {
    Samples {
        x: Vec<f64>,
        v: Vec<f64>,
        a: Vec<f64>,
        p_mean: Vec<f64>,
    },
    Moves {
        moves: Moves,
        dt: f64,
    },
}

/// One sample of the reference.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RefSample {
    /// Position, m.
    pub x: f64,
    /// Velocity, m/s.
    pub v: f64,
    /// Acceleration, m/s^2.
    pub a: f64,
    /// Mean pressure, Pa.
    pub p_mean: f64,
}

impl Reference {
    /// Checks lengths (equal, at least 1) and finiteness.
    pub fn new(x: Vec<f64>, v: Vec<f64>, a: Vec<f64>, p_mean: Vec<f64>) -> Result<Self> {
        let n = x.len();
        if n == 0 {
            return Err(Error::invalid("reference.x", "must not be empty", 0.0));
        }
        for (name, s) in [
            ("reference.v", &v),
            ("reference.a", &a),
            ("reference.p_mean", &p_mean),
        ] {
            if s.len() != n {
                return Err(Error::invalid(
                    name,
                    "must have the length of reference.x",
                    s.len() as f64,
                ));
            }
        }
        for (name, s) in [
            ("reference.x", &x),
            ("reference.v", &v),
            ("reference.a", &a),
            ("reference.p_mean", &p_mean),
        ] {
            for &e in s.iter() {
                finite(name, e)?;
            }
        }
        Ok(Reference {
            source: Source::Samples { x, v, a, p_mean },
        })
    }

    /// The reference of `moves` on the grid `t = k dt`, evaluated at each sample.
    pub fn from_moves(moves: Moves, dt: f64) -> Result<Self> {
        crate::error::positive("controller.inner_sample_time", dt)?;
        Ok(Reference {
            source: Source::Moves { moves, dt },
        })
    }

    /// Number of samples of sampled arrays; None for a reference evaluated from moves (it has no end).
    pub fn samples(&self) -> Option<usize> {
        match &self.source {
            Source::Samples { x, .. } => Some(x.len()),
            Source::Moves { .. } => None,
        }
    }

    /// The grid step of a reference evaluated from moves (None for sampled arrays).
    pub fn grid_step(&self) -> Option<f64> {
        match &self.source {
            Source::Moves { dt, .. } => Some(*dt),
            Source::Samples { .. } => None,
        }
    }

    /// The sample at inner index `k` (held past the end of sampled arrays with v = a = 0).
    #[inline]
    pub fn at(&self, k: usize) -> RefSample {
        match &self.source {
            Source::Samples { x, v, a, p_mean } => {
                let n = x.len();
                if k < n {
                    RefSample {
                        x: x[k],
                        v: v[k],
                        a: a[k],
                        p_mean: p_mean[k],
                    }
                } else {
                    RefSample {
                        x: x[n - 1],
                        v: 0.0,
                        a: 0.0,
                        p_mean: p_mean[n - 1],
                    }
                }
            }
            Source::Moves { moves, dt } => {
                let t = k as f64 * dt;
                let [x, v, a, _] = moves.at(Channel::Position, t);
                RefSample {
                    x,
                    v,
                    a,
                    p_mean: moves.at(Channel::MeanPressure, t)[0],
                }
            }
        }
    }
}

/// How the desired pressures of the inner loops are formed between two NMPC samples.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum PressureReference {
    /// The default: from the applied input `u_1` toward the next one `u_2` of the improved horizon,
    /// `p_d(t) = u_1 + (t - t_k)(u_2 - u_1)/t_s`, with the rate `(u_2 - u_1)/t_s` in the feedforward (16).
    #[default]
    Ramp,
    /// The applied input held over the sample, `p_d = u_1`, `dp_d/dt = 0`: exactly what the NMPC model's
    /// zero-order hold assumes (an option of pm-axis; better for long samples).
    Hold,
}

impl PressureReference {
    /// The scenario name.
    pub fn name(self) -> &'static str {
        match self {
            PressureReference::Ramp => "ramp",
            PressureReference::Hold => "hold",
        }
    }

    /// From the scenario name (`"ramp"` | `"hold"`).
    pub fn from_name(name: &str) -> Result<Self> {
        match name {
            "ramp" => Ok(PressureReference::Ramp),
            "hold" => Ok(PressureReference::Hold),
            _ => Err(Error::invalid(
                "controller.pressure_reference",
                "must be \"ramp\" or \"hold\"",
                f64::NAN,
            )),
        }
    }
}

/// Settings of the whole cascade.
#[derive(Debug, Clone, PartialEq)]
pub struct CascadeConfig {
    /// The outer loop.
    pub nmpc: NmpcConfig,
    /// Inner sample time Dt, s (`controller.inner_sample_time`); t_s is a whole multiple of it.
    pub inner_sample_time: f64,
    /// The pressure loops.
    pub pressure: PressureOptions,
    /// Disturbance compensation on (`controller.observer`).
    pub observer: bool,
    /// Observer bandwidth lambda, 1/s (`controller.observer_bandwidth`).
    pub observer_bandwidth: f64,
    /// Desired pressures between NMPC samples (`controller.pressure_reference`).
    pub pressure_reference: PressureReference,
    /// Which Euler form of the observer a sample uses (`controller.observer_estimate`).
    pub observer_estimate: ObserverEstimate,
    /// The controller's model of the axis, valves and supply (`[controller.model]`; its friction and
    /// valve time constant are not used).
    pub model: ModelParams,
}

impl Default for CascadeConfig {
    fn default() -> Self {
        CascadeConfig {
            nmpc: NmpcConfig::default(),
            inner_sample_time: 1e-3,
            pressure: PressureOptions::default(),
            observer: true,
            observer_bandwidth: 60.0,
            pressure_reference: PressureReference::Ramp,
            observer_estimate: ObserverEstimate::AfterUpdate,
            model: ModelParams::NOMINAL,
        }
    }
}

impl CascadeConfig {
    /// Number of inner samples per NMPC sample, after checking that t_s is a whole multiple of Dt.
    pub fn ratio(&self) -> Result<usize> {
        let dt = crate::error::positive("controller.inner_sample_time", self.inner_sample_time)?;
        let ts = crate::error::positive("controller.sample_time", self.nmpc.sample_time)?;
        let r = ts / dt;
        if r < 1.0 - 1e-9 || (r - r.round()).abs() > 1e-6 {
            return Err(Error::invalid(
                "controller.sample_time",
                "must be a whole multiple of controller.inner_sample_time",
                ts,
            ));
        }
        Ok(r.round() as usize)
    }

    /// The pressure-loop options with the controller model's valve and supply.
    pub fn pressure_options(&self) -> PressureOptions {
        PressureOptions {
            valve: self.model.valve,
            supply_pressure: self.model.supply_pressure,
            ..self.pressure
        }
    }

    /// Checks every setting by building the parts once.
    pub fn validate(&self) -> Result<()> {
        self.ratio()?;
        self.model.validate(Section::ControllerModel)?;
        crate::schema::check_horizon(self.nmpc.horizon, self.nmpc.sample_time)?;
        self.nmpc.validate()?;
        self.pressure_options().validate()?;
        DisturbanceObserver::new(
            self.model.axis,
            self.observer_bandwidth,
            self.inner_sample_time,
        )?;
        Ok(())
    }
}

/// What one controller step did (for logging and plots).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Diagnostics {
    /// Inner sample index of the step.
    pub index: u64,
    /// Disturbance estimate used (0 with the observer off), N.
    pub f_hat: f64,
    /// Observer estimate even when compensation is off, N.
    pub f_hat_observer: f64,
    /// True if the NMPC ran in this step.
    pub nmpc_ran: bool,
    /// Diagnostics of the last NMPC sample (None before the first).
    pub nmpc: Option<StepInfo>,
    /// Desired pressures handed to the pressure loops, Pa.
    pub p_desired: [f64; 2],
    /// Their rates, Pa/s.
    pub dp_desired: [f64; 2],
    /// True where a valve could not deliver the demanded flow.
    pub capped: [bool; 2],
    /// The spool commands returned.
    pub spool: [f64; 2],
}

/// What forms the desired pressures of a step ([`AxisController::step_with`], the hooks of the
/// supervisor's ladder).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Outer {
    /// The NMPC every t_s, the desired pressures ramped between its samples (the normal path).
    Nmpc,
    /// The flat inputs (47) of the reference with the observer's compensation, without the NMPC.
    Flat,
    /// Fixed desired pressures with zero rate.
    Hold([f64; 2]),
}

/// What forms the spool commands of a step.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Inner {
    /// The Lukes pressure loops (13)-(16) (the normal path).
    Loops,
    /// The flatness feedforward (16) alone through the inverse valve characteristic.
    Feedforward,
}

/// Which part of a step failed (for the supervisor).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Stage {
    /// None: the step succeeded, or its input was refused before anything ran.
    #[default]
    None,
    /// The NMPC (an error or a non-finite result).
    Outer,
    /// The pressure loops.
    Inner,
}

/// A failed [`AxisController::step_with`]: the error and the part that failed.
#[derive(Debug, Clone, PartialEq)]
pub struct StepFailure {
    /// Which part failed ([`Stage::None`]: the input was refused before anything ran).
    pub stage: Stage,
    /// The error.
    pub error: Error,
}

impl StepFailure {
    fn new(stage: Stage, error: Error) -> Self {
        StepFailure { stage, error }
    }
}

impl From<Error> for StepFailure {
    fn from(error: Error) -> Self {
        StepFailure::new(Stage::None, error)
    }
}

/// How far outside the stroke a measured position may lie, m.
const X_MARGIN: f64 = 0.1;
/// Largest |v_S| accepted as a measurement, m/s (gross range check).
pub const MAX_SPEED: f64 = 20.0;
/// Largest pressure accepted as a measurement, Pa.
pub const MAX_PRESSURE: f64 = 2e6;

/// The embedded-style cascade controller: call [`AxisController::reset`] once, then
/// [`AxisController::step`] every inner sample with the measurement `(x_S, v_S, p_l, p_r)`.
#[derive(Debug, Clone)]
pub struct AxisController {
    cfg: CascadeConfig,
    model: AxisModel,
    ratio: usize,
    reference: Reference,
    nmpc: Nmpc,
    loops: PressureLoops,
    observer: DisturbanceObserver,
    targets: Vec<[f64; 2]>,
    u_init: Vec<f64>,
    points: Vec<usize>,
    next: u64,
    started: bool,
    u1: [f64; 2],
    u2: [f64; 2],
    k_nmpc: u64,
    diag: Diagnostics,
    nmpc_due: bool,
    nmpc_fresh: bool,
    brake: Option<Brake>,
}

impl AxisController {
    /// A controller for `reference` (arrays on the inner grid). All buffers are allocated here.
    pub fn new(cfg: CascadeConfig, reference: Reference) -> Result<Self> {
        cfg.validate()?;
        let ratio = cfg.ratio()?;
        let model = cfg.model.axis;
        let nmpc = Nmpc::with_model(cfg.nmpc.clone(), model)?;
        let loops = PressureLoops::new(model, cfg.pressure_options())?;
        let observer =
            DisturbanceObserver::new(model, cfg.observer_bandwidth, cfg.inner_sample_time)?
                .with_estimate(cfg.observer_estimate);
        if let Some(dt) = reference.grid_step() {
            if (dt - cfg.inner_sample_time).abs() > 1e-12 * dt {
                return Err(Error::invalid(
                    "reference",
                    "is evaluated on another grid than controller.inner_sample_time",
                    dt,
                ));
            }
        }
        let m = cfg.nmpc.horizon;
        let mut points = cfg.nmpc.intermediate_points.clone();
        points.push(m);
        Ok(AxisController {
            targets: vec![[0.0; 2]; points.len()],
            u_init: vec![0.0; 2 * m],
            points,
            ratio,
            model,
            reference,
            nmpc,
            loops,
            observer,
            next: 0,
            started: false,
            u1: [0.0; 2],
            u2: [0.0; 2],
            k_nmpc: 0,
            diag: Diagnostics::default(),
            nmpc_due: false,
            nmpc_fresh: false,
            brake: None,
            cfg,
        })
    }

    /// The settings.
    pub fn config(&self) -> &CascadeConfig {
        &self.cfg
    }

    /// The controller's axis model (`[controller.model]`).
    pub fn model(&self) -> &AxisModel {
        &self.model
    }

    /// The reference arrays.
    pub fn reference(&self) -> &Reference {
        &self.reference
    }

    /// Inner samples per NMPC sample.
    pub fn ratio(&self) -> usize {
        self.ratio
    }

    /// What the last step did.
    pub fn diagnostics(&self) -> &Diagnostics {
        &self.diag
    }

    /// The inner sample index the next step expects.
    pub fn next_index(&self) -> u64 {
        self.next
    }

    /// The start-up state of the plant for this controller's reference and model (see
    /// [`start_state_of`]).
    pub fn start_state(&self) -> [f64; 6] {
        start_state_of(&self.model, &self.reference)
    }

    /// The reference the controller follows at inner index `k`: the trajectory's, or from the start of
    /// a braking profile ([`AxisController::set_brake`]) that profile.
    #[inline]
    pub fn reference_at(&self, k: usize) -> RefSample {
        match &self.brake {
            Some(b) if k as u64 >= b.start_index() => b.at(k as u64),
            _ => self.reference.at(k),
        }
    }

    /// Replaces the reference from the profile's start on by a braking profile (None: the trajectory
    /// again).
    pub fn set_brake(&mut self, brake: Option<Brake>) {
        self.brake = brake;
    }

    /// The catch-up rule after an overrun: the next step is at inner index `k` (skipped samples are not
    /// replayed; if an NMPC sample was skipped, the NMPC runs at `k`, then again on its grid). An index
    /// not after the expected one changes nothing.
    pub fn skip_to(&mut self, k: u64) {
        if k <= self.next {
            return;
        }
        let r = self.ratio as u64;
        // A multiple of the ratio in [next, k): an NMPC sample was skipped.
        if self.next.div_ceil(r) * r < k {
            self.nmpc_due = true;
        }
        self.next = k;
    }

    /// The rates `d/dt (x_S, v_S, p_l, p_r)` of the controller's model at `y` with the spools at `spool`
    /// and the disturbance estimate `f_hat`: (5) without friction and end stops, (3) with the valve
    /// model.
    pub fn rates(&self, y: [f64; 4], spool: [f64; 2], f_hat: f64) -> [f64; 4] {
        let m = &self.model;
        let [x, v, p_l, p_r] = y;
        let valve = self.loops.get(Side::Left).valve();
        [
            v,
            (m.net_force(x, p_l, p_r) + f_hat) / m.mass,
            m.pressure_rate(Side::Left, x, v, p_l, valve.mass_flow(spool[0], p_l)),
            m.pressure_rate(Side::Right, x, v, p_r, valve.mass_flow(spool[1], p_r)),
        ]
    }

    /// The model's prediction of the measurement `elapsed` s after `y`, the spools held at `spool`
    /// ([`AxisController::rates`], Euler in steps of at most Dt/4, at most 64 of them), kept within the
    /// range a measurement may take (positions 0.1 m beyond the stroke, pressures (0, 2e6] Pa).
    pub fn predict(&self, y: [f64; 4], spool: [f64; 2], f_hat: f64, elapsed: f64) -> [f64; 4] {
        let dt = self.cfg.inner_sample_time;
        let n = (elapsed / (0.25 * dt)).ceil().clamp(1.0, 64.0);
        let h = (elapsed / n).clamp(0.0, 0.25 * dt);
        let mut z = y;
        for _ in 0..n as usize {
            let r = self.rates(z, spool, f_hat);
            for i in 0..4 {
                z[i] += h * r[i];
            }
            if !z.iter().all(|e| e.is_finite()) {
                return y;
            }
        }
        let dl = self.model.dl_max;
        // Inside the accepted range (a prediction must pass the measurement check).
        let m = 0.99 * X_MARGIN;
        z[0] = z[0].clamp(-m, dl + m);
        z[1] = z[1].clamp(-MAX_SPEED, MAX_SPEED);
        z[2] = z[2].clamp(1e3, MAX_PRESSURE);
        z[3] = z[3].clamp(1e3, MAX_PRESSURE);
        z
    }

    /// Desired pressures (47) at inner index `k` with disturbance estimate `f_hat`.
    #[inline]
    fn flat(&self, k: usize, f_hat: f64) -> [f64; 2] {
        let r = self.reference_at(k);
        desired_pressures(&self.model, r.x, r.a, r.p_mean, f_hat)
    }

    /// Fills `u_init` with (47) over the horizon of the NMPC sample at inner index `k`.
    fn fill_inverse_model(&mut self, k: usize, f_hat: f64) {
        for i in 0..self.cfg.nmpc.horizon {
            let u = self.flat(k + i * self.ratio, f_hat);
            self.u_init[2 * i] = u[0];
            self.u_init[2 * i + 1] = u[1];
        }
    }

    /// Restarts at time 0 with the measurement `meas`: observer estimate 0, NMPC horizon from (47), the
    /// next step expected at t = 0. On error nothing changes.
    pub fn reset(&mut self, meas: [f64; 4]) -> Result<()> {
        check_measurement(&meas, self.model.dl_max)?;
        self.fill_inverse_model(0, 0.0);
        self.nmpc.reset(&self.u_init)?;
        self.observer.reset();
        self.next = 0;
        self.started = true;
        self.u1 = [self.u_init[0], self.u_init[1]];
        self.u2 = self.u1;
        self.k_nmpc = 0;
        self.diag = Diagnostics::default();
        self.nmpc_due = false;
        self.nmpc_fresh = false;
        self.brake = None;
        Ok(())
    }

    /// One inner sample at time `t` (s, `t = k Dt` for the expected next `k`) with the measurement
    /// `(x_S, v_S, p_l, p_r)`; returns the spool commands `(s_l, s_r)` in [-1, 1].
    ///
    /// A non-finite or grossly out-of-range measurement, a time that is not the next inner sample (out of
    /// order, repeated or skipped), or a step before `reset` is `InvalidInput`, and the controller is left
    /// as it was.
    pub fn step(&mut self, t: f64, meas: [f64; 4]) -> Result<[f64; 2]> {
        self.step_with(t, meas, Outer::Nmpc, Inner::Loops)
            .map_err(|f| f.error)
    }

    /// [`AxisController::step`] with the desired pressures from `outer` and the spool commands from
    /// `inner` (the supervisor's fallbacks). On error the failure names the part that failed; after an NMPC failure its horizon is re-seeded from (47) and the NMPC runs again at the
    /// next step (the sample is due).
    pub fn step_with(
        &mut self,
        t: f64,
        meas: [f64; 4],
        outer: Outer,
        inner: Inner,
    ) -> std::result::Result<[f64; 2], StepFailure> {
        if !self.started {
            return Err(Error::invalid(
                "reset",
                "call reset(measurement) before the first step",
                f64::NAN,
            )
            .into());
        }
        finite("t", t).map_err(StepFailure::from)?;
        let dt = self.cfg.inner_sample_time;
        let expected = self.next as f64 * dt;
        if (t - expected).abs() > 1e-6 * dt.max(1e-12) + 1e-9 * expected.abs() {
            return Err(Error::invalid(
                "t",
                "is not the next inner sample (steps must come every inner_sample_time, in order, none skipped)",
                t,
            )
            .into());
        }
        check_measurement(&meas, self.model.dl_max).map_err(StepFailure::from)?;
        let [x, v, _, _] = meas;
        let k = self.next as usize;
        // The one fallible part that depends on the measurement beyond its range check: the scheduled
        // pressure laws (a bandwidth below the scheduled drift at extreme speeds). Done before anything
        // changes, so that an error leaves the controller as it was.
        let loops = match inner {
            Inner::Feedforward => false,
            Inner::Loops => match self.loops.prepare(meas) {
                Ok(()) => true,
                Err(e) => {
                    return Err(StepFailure::new(Stage::Inner, match e {
                        Error::InvalidInput {
                            field: "controller.pressure_bandwidth",
                            ..
                        } => Error::invalid(
                            "measurement.v_S",
                            "is too fast for the pressure loops: the scheduled drift exceeds pressure_bandwidth",
                            v,
                        ),
                        Error::InvalidInput { field: "x_S", .. } => Error::invalid(
                            "measurement.x_S",
                            "is outside the volume map's range",
                            x,
                        ),
                        other => other,
                    }));
                }
            },
        };

        let obs = self.observer.peek(meas).map_err(StepFailure::from)?;
        let f_obs = obs.f_hat;
        let f_hat = if self.cfg.observer { f_obs } else { 0.0 };

        // Not again if it already ran at this index (a retry after a pressure-loop failure).
        let fresh = self.nmpc_fresh;
        let due = !fresh && (k % self.ratio == 0 || self.nmpc_due);
        let nmpc_ran = due && outer == Outer::Nmpc;
        if nmpc_ran {
            if let Err(e) = self.run_nmpc(k, x, v, f_hat) {
                self.fill_inverse_model(k, f_hat);
                let _ = self.nmpc.reset(&self.u_init);
                self.nmpc_due = true;
                return Err(StepFailure::new(Stage::Outer, e));
            }
            self.nmpc_due = false;
            self.nmpc_fresh = true;
        } else if due {
            self.nmpc_due = true;
        }
        let ts = self.cfg.nmpc.sample_time;
        let mut p_d = [0.0; 2];
        let mut dp_d = [0.0; 2];
        match outer {
            Outer::Nmpc => {
                let tau = ((self.next - self.k_nmpc) as f64 * dt).min(ts);
                let ramp = self.cfg.pressure_reference == PressureReference::Ramp;
                for i in 0..2 {
                    dp_d[i] = if ramp {
                        (self.u2[i] - self.u1[i]) / ts
                    } else {
                        0.0
                    };
                    p_d[i] = self.u1[i] + tau * dp_d[i];
                }
            }
            Outer::Flat => {
                let [lo, hi] = self.cfg.nmpc.pressure_limits;
                let (now, next) = (self.flat(k, f_hat), self.flat(k + 1, f_hat));
                for i in 0..2 {
                    p_d[i] = now[i].clamp(lo, hi);
                    dp_d[i] = (next[i].clamp(lo, hi) - p_d[i]) / dt;
                }
            }
            Outer::Hold(p) => p_d = p,
        }
        let (spool, capped) = if loops {
            match self.loops.step_prepared(meas, p_d, dp_d) {
                Ok(out) => ([out[0].spool, out[1].spool], [out[0].capped, out[1].capped]),
                Err(e) => return Err(StepFailure::new(Stage::Inner, e)),
            }
        } else {
            self.feedforward(meas, p_d, dp_d)
        };
        if !(spool[0].is_finite() && spool[1].is_finite()) {
            return Err(StepFailure::new(
                Stage::Inner,
                Error::Solver {
                    reason: "the pressure loops gave a non-finite spool command",
                },
            ));
        }
        self.observer.commit(obs);
        self.nmpc_fresh = false;
        self.diag = Diagnostics {
            index: self.next,
            f_hat,
            f_hat_observer: f_obs,
            nmpc_ran: nmpc_ran || fresh,
            nmpc: self.diag.nmpc,
            p_desired: p_d,
            dp_desired: dp_d,
            capped,
            spool,
        };
        self.next += 1;
        Ok(spool)
    }

    /// One NMPC sample at inner index `k`; an error or a non-finite result is an error and changes
    /// neither the applied inputs nor the diagnostics.
    fn run_nmpc(&mut self, k: usize, x: f64, v: f64, f_hat: f64) -> Result<()> {
        let m = self.cfg.nmpc.horizon;
        for (j, &i) in self.points.iter().enumerate() {
            let r = self.reference_at(k + i * self.ratio);
            self.targets[j] = [r.x, r.v];
        }
        let u_append = self.flat(k + m * self.ratio, f_hat);
        let info = if self.cfg.nmpc.initialisation == Initialisation::InverseModel {
            self.fill_inverse_model(k, f_hat);
            self.nmpc
                .step([x, v], &self.targets, u_append, f_hat, Some(&self.u_init))?
        } else {
            self.nmpc
                .step([x, v], &self.targets, u_append, f_hat, None)?
        };
        if !info
            .u_apply
            .iter()
            .chain(&info.u_next)
            .all(|u| u.is_finite())
        {
            return Err(Error::Solver {
                reason: "the NMPC gave a non-finite input",
            });
        }
        // u_2 is the next input of the improved horizon; with M = 1 it is the appended (47) input,
        // which the NMPC does not clamp: the inner loops only ever see pressures within the limits.
        let [lo, hi] = self.cfg.nmpc.pressure_limits;
        self.u1 = info.u_apply;
        self.u2 = [info.u_next[0].clamp(lo, hi), info.u_next[1].clamp(lo, hi)];
        self.k_nmpc = self.next;
        self.diag.nmpc = Some(info);
        Ok(())
    }

    /// The flatness feedforward (16) alone: the mass flows that follow `p_d`, `dp_d` at the measured
    /// state, through the inverse valve characteristic. Returns the spools and where they are capped.
    fn feedforward(&self, meas: [f64; 4], p_d: [f64; 2], dp_d: [f64; 2]) -> ([f64; 2], [bool; 2]) {
        let [x, v, p_l, p_r] = meas;
        let mut spool = [0.0; 2];
        let mut capped = [false; 2];
        for (i, (side, p)) in [(Side::Left, p_l), (Side::Right, p_r)]
            .into_iter()
            .enumerate()
        {
            let c = self.loops.get(side);
            let v = if c.options().motion_terms { v } else { 0.0 };
            let mdot = c.flat_input(x, v, p_d[i], dp_d[i]) / self.model.rt0;
            let (s, cap) = c.valve().inverse(mdot, p);
            spool[i] = if s.is_finite() {
                s.clamp(-1.0, 1.0)
            } else {
                0.0
            };
            capped[i] = cap;
        }
        (spool, capped)
    }
}

/// The start-up state of the plant: at rest at the reference's first position, the pressures at the flat
/// equilibrium (47) of the model `model` with F_U = 0, spools closed.
pub fn start_state_of(model: &AxisModel, reference: &Reference) -> [f64; 6] {
    let r = reference.at(0);
    let p = desired_pressures(model, r.x, 0.0, r.p_mean, 0.0);
    [r.x, 0.0, p[0], p[1], 0.0, 0.0]
}

/// [`start_state_of`] on the datasheet model.
pub fn start_state(reference: &Reference) -> [f64; 6] {
    start_state_of(&AxisModel::NOMINAL, reference)
}

/// Finiteness and gross range of a measurement `(x_S, v_S, p_l, p_r)`: noise near the stroke ends is
/// normal, so positions up to 0.1 m beyond them pass.
pub fn check_measurement(meas: &[f64; 4], dl_max: f64) -> Result<()> {
    let [x, v, p_l, p_r] = *meas;
    finite("measurement.x_S", x)?;
    finite("measurement.v_S", v)?;
    finite("measurement.p_l", p_l)?;
    finite("measurement.p_r", p_r)?;
    if !(-X_MARGIN..=dl_max + X_MARGIN).contains(&x) {
        return Err(Error::invalid(
            "measurement.x_S",
            "is outside the stroke by more than 0.1 m",
            x,
        ));
    }
    if v.abs() > MAX_SPEED {
        return Err(Error::invalid("measurement.v_S", "exceeds 20 m/s", v));
    }
    for (name, p) in [("measurement.p_l", p_l), ("measurement.p_r", p_r)] {
        if !(p > 0.0 && p <= MAX_PRESSURE) {
            return Err(Error::invalid(name, "must be within (0, 2e6] Pa", p));
        }
    }
    Ok(())
}
