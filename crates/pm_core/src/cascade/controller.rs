//! The embedded-style cascade controller [`AxisController`]: one inner sample per step, the NMPC every
//! t_s (see the module doc of `crate::cascade` for the timing of the reference and the inputs).

use super::config::{CascadeConfig, PressureReference};
use super::hysteresis::HysteresisModel;
use super::measurement::{check_measurement, MAX_PRESSURE, MAX_SPEED, X_MARGIN};
use super::step::{Diagnostics, Inner, Outer, Stage, StepFailure};
use crate::error::{finite, Error, Result};
use crate::flat::desired_pressures;
use crate::learning::{Model, OnlineEstimator};
use crate::model::{Side, FEEDFORWARD_FRICTION_SMOOTHING};
use crate::nmpc::{Initialisation, Nmpc};
use crate::observer::DisturbanceObserver;
use crate::params::{AxisModel, FrictionParams, HysteresisParams};
use crate::pressure::PressureLoops;
use crate::trajectory::{Brake, RefSample, Reference};

mod model_in_use;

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
    nmpc_fault: bool,
    /// The friction of the model in use (the configured one, or the learned one).
    friction: Option<FrictionParams>,
    /// The online estimator (`[controller.learning]` enabled).
    learning: Option<OnlineEstimator>,
    /// The supervisor holds learning for this step (its level 2 and above).
    learning_hold: bool,
    /// The hysteresis model (`[controller.model] hysteresis`, or learned).
    hysteresis: Option<HysteresisModel>,
    /// `F_H,l - F_H,r` of the last step, N.
    f_h: f64,
    /// The pressure sensors' offsets of the start-up calibration, Pa.
    calibration: [f64; 2],
}

impl AxisController {
    /// A controller for `reference` (arrays on the inner grid). All buffers are allocated here.
    pub fn new(cfg: CascadeConfig, reference: Reference) -> Result<Self> {
        cfg.validate()?;
        let ratio = cfg.ratio()?;
        let model = cfg.model.axis;
        let mut nmpc = Nmpc::with_model(cfg.nmpc.clone(), model)?;
        nmpc.set_friction(cfg.model.friction)?;
        let loops = PressureLoops::new(model, cfg.pressure_options())?;
        let mut observer =
            DisturbanceObserver::new(model, cfg.observer_bandwidth, cfg.inner_sample_time)?
                .with_estimate(cfg.observer_estimate);
        observer.set_friction(cfg.model.friction);
        if let Some(dt) = reference.grid_step() {
            if (dt - cfg.inner_sample_time).abs() > 1e-12 * dt {
                return Err(Error::invalid(
                    "reference",
                    "is evaluated on another grid than controller.inner_sample_time",
                    dt,
                ));
            }
        }
        let learning = if cfg.learning.enabled {
            let start = Model {
                axis: model,
                friction: cfg.model.friction,
                hysteresis: cfg.hysteresis,
            };
            Some(OnlineEstimator::new(
                cfg.learning,
                &start,
                cfg.inner_sample_time,
                cfg.nmpc.sample_time,
            )?)
        } else {
            None
        };
        // Learning the slip force without a hysteresis model starts from the plant's defaults at 0 N.
        let hysteresis = cfg
            .hysteresis
            .or_else(|| {
                (cfg.learning.enabled && cfg.learning.hysteresis).then_some(HysteresisParams {
                    force: 0.0,
                    ..HysteresisParams::DEFAULT
                })
            })
            .map(|h| HysteresisModel::new(h, model.dl_max));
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
            nmpc_fault: false,
            friction: cfg.model.friction,
            learning,
            learning_hold: false,
            hysteresis,
            f_h: 0.0,
            calibration: [0.0; 2],
            cfg,
        })
    }

    /// The settings.
    pub fn config(&self) -> &CascadeConfig {
        &self.cfg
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

    /// Fault injection (the fault kind `nmpc_failure`): while `on`, the NMPC is handed a NaN disturbance
    /// input, which it refuses as it would any non-finite input, so that each NMPC sample fails at
    /// [`Stage::Outer`] and the NMPC is due again at the next step. Nothing else of the step changes.
    pub fn set_nmpc_fault(&mut self, on: bool) {
        self.nmpc_fault = on;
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

    /// The rates `d/dt (x_S, v_S, p_l, p_r)` of the controller's model in use at `y` with the spools at
    /// `spool` and the disturbance estimate `f_hat` (the observer's `F_U_hat`): (5) as the observer and
    /// the NMPC take it, `m dv/dt = F - F_R(v) - (F_H,l - F_H,r) - F_U` (the model's friction, if any,
    /// smoothed; its hysteresis held at the last step's; no end stops); (3) with the valve model.
    pub fn rates(&self, y: [f64; 4], spool: [f64; 2], f_hat: f64) -> [f64; 4] {
        let m = &self.model;
        let [x, v, p_l, p_r] = y;
        let valve = self.loops.get(Side::Left).valve();
        [
            v,
            (self.observer.model_force(y) - self.f_h - f_hat) / m.mass,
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

    /// Desired pressures (47) at inner index `k` with disturbance estimate `f_hat`, and with the model's
    /// friction the friction force of the reference velocity (smoothed at zero velocity) beside it:
    /// `m a_d + F_R(v_d) + F_U_hat` in place of `m a_d`.
    #[inline]
    fn flat(&self, k: usize, f_hat: f64) -> [f64; 2] {
        let r = self.reference_at(k);
        let force = match &self.friction {
            None => f_hat,
            Some(f) => f_hat + f.smoothed(r.v, FEEDFORWARD_FRICTION_SMOOTHING),
        };
        desired_pressures(&self.model, r.x, r.a, r.p_mean, force)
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
        self.learning_hold = false;
        if let Some(est) = &mut self.learning {
            est.restart_filters();
        }
        if let Some(h) = &mut self.hysteresis {
            h.relax(meas[0], self.model.dl_max);
        }
        self.f_h = 0.0;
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
        self.check_step(t, meas)?;
        // What the estimator takes: the reading less the start-up calibration (it learns what is left).
        let [c_l, c_r] = self.calibration;
        let calibrated = [meas[0], meas[1], meas[2] - c_l, meas[3] - c_r];
        let meas = self.corrected(meas);
        let [x, v, _, _] = meas;
        let k = self.next as usize;
        // The one fallible part that depends on the measurement beyond its range check: the scheduled
        // pressure laws. Done before anything changes, so that an error leaves the controller as it was.
        let loops = self.prepare_loops(inner, meas)?;
        let (h_unit, f_h) = self.hysteresis_at(meas);
        let obs = self.observer.peek(meas, -f_h).map_err(StepFailure::from)?;
        let f_obs = obs.f_hat;
        let f_hat = if self.cfg.observer { f_obs } else { 0.0 };
        // Not again if it already ran at this index (a retry after a pressure-loop failure).
        let fresh = self.nmpc_fresh;
        let due = !fresh && (k % self.ratio == 0 || self.nmpc_due);
        let nmpc_ran = due && outer == Outer::Nmpc;
        // What the model adds to the estimate: the hysteresis force, held over the NMPC's horizon (only
        // where the NMPC or the flat inputs (47) use it).
        let f_dist = if nmpc_ran || outer == Outer::Flat {
            f_hat + self.hysteresis_ahead(k, meas)
        } else {
            f_hat
        };
        if nmpc_ran {
            if let Err(e) = self.run_nmpc(k, x, v, f_dist) {
                self.fill_inverse_model(k, f_dist);
                let _ = self.nmpc.reset(&self.u_init);
                self.nmpc_due = true;
                return Err(StepFailure::new(Stage::Outer, e));
            }
            self.nmpc_due = false;
            self.nmpc_fresh = true;
        } else if due {
            self.nmpc_due = true;
        }
        let (p_d, dp_d) = self.pressure_targets(outer, k, f_dist);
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
        let e_x = self.reference_at(k).x - x;
        let learned = self.propose_model(calibrated, meas, f_h, h_unit, e_x)?;
        self.observer.commit(obs);
        self.nmpc_fresh = false;
        if let Some(h) = &mut self.hysteresis {
            h.update(x, self.model.dl_max);
        }
        self.f_h = f_h;
        self.accept_model(learned, meas)?;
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

    /// The checks of a step that come before anything runs: `reset` called, `t` the next inner sample,
    /// the measurement within its range.
    #[inline]
    fn check_step(&self, t: f64, meas: [f64; 4]) -> std::result::Result<(), StepFailure> {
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
        Ok(())
    }

    /// Schedules the pressure laws at the measurement (with `Inner::Loops`; true if they run), naming the
    /// measurement that made them fail.
    #[inline]
    fn prepare_loops(
        &mut self,
        inner: Inner,
        meas: [f64; 4],
    ) -> std::result::Result<bool, StepFailure> {
        let [x, v, _, _] = meas;
        match inner {
            Inner::Feedforward => Ok(false),
            Inner::Loops => self.loops.prepare(meas).map(|()| true).map_err(|e| {
                let named = match e {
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
                };
                StepFailure::new(Stage::Inner, named)
            }),
        }
    }

    /// The desired pressures of the inner loops and their rates at inner index `k`: ramped (or held)
    /// from the NMPC's inputs, the flat inputs (47) clamped to the limits, or held fixed.
    #[inline]
    fn pressure_targets(&self, outer: Outer, k: usize, f_hat: f64) -> ([f64; 2], [f64; 2]) {
        let (dt, ts) = (self.cfg.inner_sample_time, self.cfg.nmpc.sample_time);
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
        (p_d, dp_d)
    }

    /// One NMPC sample at inner index `k` with the disturbance `f_dist` held over its horizon (the
    /// observer's estimate and the model's hysteresis force at the measurement); an error or a non-finite
    /// result is an error and changes neither the applied inputs nor the diagnostics.
    fn run_nmpc(&mut self, k: usize, x: f64, v: f64, f_dist: f64) -> Result<()> {
        let m = self.cfg.nmpc.horizon;
        for (j, &i) in self.points.iter().enumerate() {
            let r = self.reference_at(k + i * self.ratio);
            self.targets[j] = [r.x, r.v];
        }
        let u_append = self.flat(k + m * self.ratio, f_dist);
        let f_dist = if self.nmpc_fault { f64::NAN } else { f_dist };
        let info = if self.cfg.nmpc.initialisation == Initialisation::InverseModel {
            self.fill_inverse_model(k, f_dist);
            self.nmpc
                .step([x, v], &self.targets, u_append, f_dist, Some(&self.u_init))?
        } else {
            self.nmpc
                .step([x, v], &self.targets, u_append, f_dist, None)?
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
