//! The supervisor around the cascade (`[supervisor]`): a fallback ladder, a watchdog and a safe state,
//! so that a step always gives a finite command within [-1, 1] whatever the measurement.
//!
//! The ladder (the level of a step is the highest that applies):
//! - **0** normal: the cascade of (13)-(47) as [`AxisController::step`].
//! - **1** a part of the cascade failed for this sample: an NMPC error or non-finite result gives the
//!   flat inputs (47) with the observer's compensation instead of the NMPC's; a pressure-loop failure
//!   gives the feedforward (16) alone. The NMPC's horizon is re-seeded from (47) and it runs again at the
//!   next step.
//! - **2** a measurement fault (see [`detect`]): the faulty channel is replaced by the model's prediction
//!   from the last used measurement and command ((5) and (3), [`AxisController::predict`]) for at most
//!   `hold_time`. The prediction is computed only on this path.
//! - **3** the safe state, latched until [`Supervisor::reset_fault`] (or `reset`): a fault longer than
//!   `hold_time`; a sound position within `stop_margin` of an end stop; |e_x| above
//!   `max_tracking_error`; a sound pressure outside the limits, or a pressure loop at full opening more
//!   than 1 bar from its desired pressure for `hold_time`; the watchdog (`max_overruns` overruns in a
//!   row); no fallback giving a finite command; a step before `reset`.
//!
//! The safe action follows what still works, and only ever moves down this list while latched:
//! - sensors sound: the reference is frozen and replaced by a rest-to-rest braking profile from the
//!   measured state ([`Brake`]), the cascade still running: the carriage is brought to rest under closed-
//!   loop control, short of the end stop ahead;
//! - position or velocity sensor lost: the pressure loops hold the rest pressures (47) of the frozen
//!   reference (a = 0): the muscles then act as two springs whose equilibrium is that reference position,
//!   inside the stroke; the pressure loops keep the air masses from drifting, friction damps;
//! - pressure sensors lost, or the controller failing: both valves close. The enclosed air makes an air
//!   spring with little damping: the carriage swings about the equilibrium of the enclosed masses and
//!   comes to rest by friction. Compressing a closed muscle raises its pressure (polytropic, (3) with
//!   no flow), which pushes back: a closed muscle cannot be driven into its end stop by the other one
//!   without the pressure rising against it. Nothing is filled from the supply any more.
//!
//! Timing: `t` must be finite and no earlier than the previous step's (else `InvalidInput`, the only
//! error of [`Supervisor::step`]). The inner sample of a step is `floor(t / Dt)`. A step in the same
//! sample as the previous one returns the previous command. A step later than `deadline` after the
//! previous one, or one that skips inner samples, is an overrun; the cascade then catches up: skipped
//! samples are not replayed, and if an NMPC sample was skipped the NMPC runs at this step, then on its
//! grid again. `max_overruns` overruns in a row expire the watchdog. Inside `simulate` the times are
//! simulated, so runs stay deterministic. A step allocates nothing.

mod brake;
pub mod detect;
mod status;

pub use brake::{Brake, BRAKE_DECELERATION, MIN_BRAKE_TIME, STOP_CLEARANCE};
pub use status::{Event, EventLog, Reason, SafeAction, Status, EVENT_LOG_LEN, N_REASONS};

use crate::cascade::{AxisController, CascadeConfig, Inner, Outer, Reference, Stage};
use crate::error::{Error, Result};
use crate::flat::desired_pressures;
use detect::{Limits, Monitor, PRESSURE_LOST};

/// The settings of `[supervisor]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SupervisorConfig {
    /// Run the supervisor in `simulate` (`supervisor.enabled`).
    pub enabled: bool,
    /// Longest a channel is replaced by the model's prediction, s.
    pub hold_time: f64,
    /// The safe state is entered when the position comes this close to an end stop, m.
    pub stop_margin: f64,
    /// The safe state is entered when |e_x| exceeds this, m.
    pub max_tracking_error: f64,
    /// A step later than this after the previous one is an overrun, s (at least the inner sample time).
    pub deadline: f64,
    /// This many overruns in a row expire the watchdog.
    pub max_overruns: u32,
}

impl Default for SupervisorConfig {
    fn default() -> Self {
        SupervisorConfig {
            enabled: false,
            hold_time: 0.1,
            stop_margin: 0.01,
            max_tracking_error: 0.005,
            deadline: 1.5e-3,
            max_overruns: 5,
        }
    }
}

impl SupervisorConfig {
    /// Checks every setting (ranges of the schema) and `deadline >= inner_sample_time`.
    pub fn validate(&self, inner_sample_time: f64) -> Result<()> {
        use crate::schema::check;
        check("supervisor.hold_time", self.hold_time)?;
        check("supervisor.stop_margin", self.stop_margin)?;
        check("supervisor.max_tracking_error", self.max_tracking_error)?;
        check("supervisor.deadline", self.deadline)?;
        check("supervisor.max_overruns", self.max_overruns as f64)?;
        if self.deadline < inner_sample_time * (1.0 - 1e-9) {
            return Err(Error::invalid(
                "supervisor.deadline",
                "must be at least controller.inner_sample_time",
                self.deadline,
            ));
        }
        Ok(())
    }
}

/// The supervised cascade: [`Supervisor::reset`] once, then [`Supervisor::step`] every inner sample.
#[derive(Debug, Clone)]
pub struct Supervisor {
    cfg: SupervisorConfig,
    ctrl: AxisController,
    dt: f64,
    lim: Limits,
    mon: [Monitor; 4],
    used: [f64; 4],
    last_raw: [f64; 4],
    last_cmd: [f64; 2],
    last_t: f64,
    last_k: u64,
    stepped: bool,
    started: bool,
    level: u8,
    level_max: u8,
    safe: Option<(SafeAction, Reason)>,
    hold: [f64; 2],
    lost_since: [Option<f64>; 2],
    fallback: bool,
    log: EventLog,
    counts: [u64; N_REASONS],
    overruns: u64,
    in_a_row: u32,
    skipped: u64,
}

impl Supervisor {
    /// A supervisor of a new cascade for `reference`.
    pub fn new(
        cfg: SupervisorConfig,
        cascade: CascadeConfig,
        reference: Reference,
    ) -> Result<Self> {
        Self::with_controller(cfg, AxisController::new(cascade, reference)?)
    }

    /// A supervisor of the cascade `ctrl`.
    pub fn with_controller(cfg: SupervisorConfig, ctrl: AxisController) -> Result<Self> {
        let dt = ctrl.config().inner_sample_time;
        cfg.validate(dt)?;
        let lim = Limits::of(&ctrl);
        Ok(Supervisor {
            cfg,
            dt,
            lim,
            ctrl,
            mon: [Monitor::default(); 4],
            used: [0.0; 4],
            last_raw: [0.0; 4],
            last_cmd: [0.0; 2],
            last_t: 0.0,
            last_k: 0,
            stepped: false,
            started: false,
            level: 0,
            level_max: 0,
            safe: None,
            hold: [0.0; 2],
            lost_since: [None; 2],
            fallback: false,
            log: EventLog::default(),
            counts: [0; N_REASONS],
            overruns: 0,
            in_a_row: 0,
            skipped: 0,
        })
    }

    /// The settings.
    pub fn config(&self) -> &SupervisorConfig {
        &self.cfg
    }

    /// The supervised cascade.
    pub fn controller(&self) -> &AxisController {
        &self.ctrl
    }

    /// The detectors' thresholds.
    pub fn limits(&self) -> &Limits {
        &self.lim
    }

    /// The event log.
    pub fn events(&self) -> &EventLog {
        &self.log
    }

    /// The measurement used at the last step (faulty channels replaced by the prediction).
    pub fn used_measurement(&self) -> [f64; 4] {
        self.used
    }

    /// The level of the last step.
    pub fn level(&self) -> u8 {
        self.level
    }

    /// Restarts at t = 0 with the measurement `meas` (it must be valid, as for
    /// [`AxisController::reset`]; on error nothing changes): clears the safe state, the faults, the
    /// counts and the log.
    pub fn reset(&mut self, meas: [f64; 4]) -> Result<()> {
        self.ctrl.reset(meas)?;
        self.mon = [Monitor::default(); 4];
        self.used = meas;
        self.last_raw = meas;
        self.last_cmd = [0.0; 2];
        self.last_t = 0.0;
        self.last_k = 0;
        self.stepped = false;
        self.started = true;
        self.level = 0;
        self.level_max = 0;
        self.safe = None;
        self.lost_since = [None; 2];
        self.fallback = false;
        self.log.clear();
        self.counts = [0; N_REASONS];
        self.overruns = 0;
        self.in_a_row = 0;
        self.skipped = 0;
        Ok(())
    }

    /// Leaves the safe state: the faults are cleared (and detected afresh), the reference is the
    /// trajectory's again from the current time. Call it with the carriage at rest near the reference,
    /// or call `reset` to restart from t = 0.
    pub fn reset_fault(&mut self) {
        if self.safe.take().is_some() {
            self.ctrl.set_brake(None);
            self.mon = [Monitor::default(); 4];
            self.lost_since = [None; 2];
            self.in_a_row = 0;
            self.event(self.last_t, 0, Reason::FaultReset, None);
        }
    }

    /// The status snapshot.
    pub fn status(&self) -> Status {
        Status {
            level: self.level,
            level_max: self.level_max,
            safe: self.safe.is_some(),
            action: self.safe.map(|s| s.0),
            safe_reason: self.safe.map(|s| s.1),
            active: [
                self.mon[0].fault,
                self.mon[1].fault,
                self.mon[2].fault,
                self.mon[3].fault,
            ],
            counts: self.counts,
            last_event: self.log.last(),
            overruns: self.overruns,
            overruns_in_a_row: self.in_a_row,
            skipped_samples: self.skipped,
        }
    }

    fn event(&mut self, t: f64, level: u8, reason: Reason, channel: Option<u8>) {
        self.counts[reason as usize] += 1;
        self.log.push(Event {
            t,
            level,
            reason,
            channel,
        });
    }

    /// One step at time `t` (s) with the measurement `(x_S, v_S, p_l, p_r)`, whatever its values: returns
    /// finite spool commands within [-1, 1]. The only error: `t` not finite, earlier than the previous
    /// step's (or than 0 after `reset`), or beyond the sample grid (`InvalidInput` naming `t`).
    pub fn step(&mut self, t: f64, meas: [f64; 4]) -> Result<[f64; 2]> {
        if !t.is_finite() {
            return Err(Error::invalid("t", "must be finite", t));
        }
        if t < self.last_t {
            return Err(Error::invalid(
                "t",
                "is earlier than the previous step (or than 0 after reset)",
                t,
            ));
        }
        let kf = t / self.dt;
        if kf > 1e15 {
            return Err(Error::invalid(
                "t",
                "is too large for the inner sample grid",
                t,
            ));
        }
        if !self.started {
            self.enter_safe(t, 0, Reason::NotReset);
            return Ok([0.0; 2]);
        }
        let k = (kf + 1e-6).floor() as u64;
        if self.stepped && k <= self.last_k {
            return Ok(self.last_cmd);
        }
        let prev_k = if self.stepped { self.last_k } else { 0 };
        let expected = self.ctrl.next_index();
        self.watchdog(t, k, expected);
        if k > expected {
            self.skipped += k - expected;
            self.ctrl.skip_to(k);
        }
        let elapsed = (k - prev_k) as f64 * self.dt;
        let y = self.detect(t, meas, elapsed);
        if self.safe.is_none() {
            self.triggers(t, k, y);
        }
        self.fallback = false;
        let cmd = self.command(t, k, y);
        let cmd = [sanitise(cmd[0]), sanitise(cmd[1])];
        self.level = if self.safe.is_some() {
            3
        } else if self.mon.iter().any(|m| m.fault.is_some()) {
            2
        } else {
            u8::from(self.fallback)
        };
        self.level_max = self.level_max.max(self.level);
        self.used = y;
        self.last_raw = meas;
        self.last_cmd = cmd;
        self.last_t = t;
        self.last_k = k;
        self.stepped = true;
        Ok(cmd)
    }

    /// Counts overruns; `max_overruns` in a row enter the safe state.
    fn watchdog(&mut self, t: f64, k: u64, expected: u64) {
        if !self.stepped && k <= expected {
            return;
        }
        if k > expected || t - self.last_t > self.cfg.deadline {
            self.overruns += 1;
            self.in_a_row += 1;
            self.event(t, self.level, Reason::Overrun, None);
            if self.in_a_row >= self.cfg.max_overruns {
                self.enter_safe(t, k, Reason::Watchdog);
            }
        } else {
            self.in_a_row = 0;
        }
    }

    /// The measurement to use: each channel checked, faulty ones replaced by the prediction.
    fn detect(&mut self, t: f64, meas: [f64; 4], elapsed: f64) -> [f64; 4] {
        let mut verdict = [None; 4];
        let mut need_model = false;
        for c in 0..4 {
            verdict[c] = self.mon[c].check(
                &self.lim,
                c,
                meas[c],
                self.last_raw[c],
                self.used[c],
                elapsed,
            );
            need_model |= verdict[c].is_some() || self.mon[c].frozen(&self.lim);
        }
        if !need_model {
            for c in 0..4 {
                if let Some(_r) = self.mon[c].fault.take() {
                    self.event(t, 0, Reason::Recovered, Some(c as u8));
                }
            }
            return meas;
        }
        // The fault path: the model's rates and prediction from the last used measurement and command.
        let f_hat = self.ctrl.diagnostics().f_hat_observer;
        let rates = self.ctrl.rates(self.used, self.last_cmd, f_hat);
        let window = crate::supervisor::detect::STUCK_TIME;
        for c in 0..4 {
            if verdict[c].is_none()
                && self.mon[c].frozen(&self.lim)
                && rates[c].abs() * window > detect::STUCK_TOLERANCE[c]
            {
                verdict[c] = Some(Reason::Stuck);
            }
        }
        let pred = self
            .ctrl
            .predict(self.used, self.last_cmd, f_hat, elapsed.max(self.dt));
        let mut y = meas;
        for c in 0..4 {
            match verdict[c] {
                Some(r) => {
                    if self.mon[c].fault.is_none() {
                        self.mon[c].since = t;
                        self.event(t, 2, r, Some(c as u8));
                    }
                    self.mon[c].fault = Some(r);
                    y[c] = pred[c];
                }
                None => {
                    if self.mon[c].fault.take().is_some() {
                        self.event(t, 0, Reason::Recovered, Some(c as u8));
                    }
                }
            }
        }
        let hold = self.cfg.hold_time;
        if self
            .mon
            .iter()
            .any(|m| m.fault.is_some() && t - m.since > hold)
        {
            self.enter_safe(t, self.ctrl.next_index(), Reason::FaultTimeout);
        }
        y
    }

    /// The level-3 triggers on the measurement used (sound channels only for the limits).
    fn triggers(&mut self, t: f64, k: u64, y: [f64; 4]) {
        let x = y[0];
        let margin = self.cfg.stop_margin;
        if self.mon[0].fault.is_none() && (x <= margin || x >= self.lim.dl_max - margin) {
            self.enter_safe(t, k, Reason::EndStop);
            return;
        }
        let r = self.ctrl.reference_at(k as usize);
        if (x - r.x).abs() > self.cfg.max_tracking_error {
            self.enter_safe(t, k, Reason::TrackingError);
            return;
        }
        let d = *self.ctrl.diagnostics();
        for i in 0..2 {
            if self.mon[2 + i].fault.is_some() {
                self.lost_since[i] = None;
                continue;
            }
            let p = y[2 + i];
            if self.lim.pressure_out_of_limits(p) {
                self.enter_safe(t, k, Reason::PressureLimit);
                return;
            }
            if d.capped[i] && (p - d.p_desired[i]).abs() > PRESSURE_LOST {
                let since = *self.lost_since[i].get_or_insert(t);
                if t - since > self.cfg.hold_time {
                    self.enter_safe(t, k, Reason::PressureLost);
                    return;
                }
            } else {
                self.lost_since[i] = None;
            }
        }
    }

    /// The safe action that what still works allows now.
    fn action_now(&self, reason: Reason) -> SafeAction {
        let failing = matches!(
            reason,
            Reason::Watchdog | Reason::ControllerFailure | Reason::NotReset
        );
        if failing || self.mon[2].fault.is_some() || self.mon[3].fault.is_some() {
            SafeAction::CloseValves
        } else if self.mon[0].fault.is_some() || self.mon[1].fault.is_some() {
            SafeAction::HoldPressures
        } else {
            SafeAction::Brake
        }
    }

    /// Enters the safe state on request (reason `stopped`: the loop running the supervisor stops),
    /// with the action that what still works allows. True if that action is closing the valves, so
    /// nothing more needs to run; false while the cascade still brakes or holds pressures.
    pub fn request_safe(&mut self) -> bool {
        self.enter_safe(self.last_t, self.ctrl.next_index(), Reason::Stopped);
        matches!(self.safe, Some((SafeAction::CloseValves, _)))
    }

    /// True once the safe state is latched and reached: the valves closed, or the carriage at rest
    /// (measured speed below 5 mm/s) while braking or holding pressures.
    pub fn safe_reached(&self) -> bool {
        match self.safe {
            Some((SafeAction::CloseValves, _)) => true,
            Some(_) => self.used[1].abs() < 5e-3,
            None => false,
        }
    }

    /// Latches the safe state (a second trigger while latched may only escalate the action).
    fn enter_safe(&mut self, t: f64, k: u64, reason: Reason) {
        // Latched now: the level reads 3 at once, also when no further step runs (the safe state may be
        // reached already).
        self.level = 3;
        self.level_max = 3;
        let action = self.action_now(reason);
        match self.safe {
            None => {
                self.event(t, 3, reason, None);
                self.safe = Some((action, reason));
                self.start_action(k, action);
            }
            Some((old, first)) if action > old => {
                self.safe = Some((action, first));
                self.start_action(k, action);
            }
            Some(_) => {}
        }
    }

    fn start_action(&mut self, k: u64, action: SafeAction) {
        let y = self.used;
        match action {
            SafeAction::Brake => {
                let p_mean = self.ctrl.reference_at(k as usize).p_mean;
                let b = Brake::new(k, self.dt, y[0], y[1], self.lim.dl_max, p_mean);
                self.ctrl.set_brake(Some(b));
            }
            SafeAction::HoldPressures => {
                let r = self.ctrl.reference_at(k as usize);
                let f_hat = self.ctrl.diagnostics().f_hat;
                let [lo, hi] = self.ctrl.config().nmpc.pressure_limits;
                let p = desired_pressures(self.ctrl.model(), r.x, 0.0, r.p_mean, f_hat);
                let ok = p.iter().all(|e| e.is_finite());
                self.hold = if ok {
                    [p[0].clamp(lo, hi), p[1].clamp(lo, hi)]
                } else {
                    [r.p_mean.clamp(lo, hi); 2]
                };
            }
            SafeAction::CloseValves => {}
        }
    }

    /// The command of this step by the level.
    fn command(&mut self, t: f64, k: u64, y: [f64; 4]) -> [f64; 2] {
        let outer = match self.safe {
            None | Some((SafeAction::Brake, _)) => Outer::Nmpc,
            Some((SafeAction::HoldPressures, _)) => Outer::Hold(self.hold),
            Some((SafeAction::CloseValves, _)) => {
                self.ctrl.skip_to(k + 1);
                return [0.0; 2];
            }
        };
        match self.cascade(t, k, y, outer) {
            Some(c) => c,
            None => {
                self.enter_safe(t, k, Reason::ControllerFailure);
                self.ctrl.skip_to(k + 1);
                [0.0; 2]
            }
        }
    }

    /// The cascade with the level-1 fallbacks; None if none gives a command.
    fn cascade(&mut self, t: f64, k: u64, y: [f64; 4], outer: Outer) -> Option<[f64; 2]> {
        let t_k = k as f64 * self.dt;
        let stage = match self.ctrl.step_with(t_k, y, outer, Inner::Loops) {
            Ok(c) => return Some(c),
            Err(f) => f.stage,
        };
        let (reason, retry) = match stage {
            Stage::Outer => (Reason::NmpcFailure, (Outer::Flat, Inner::Loops)),
            Stage::Inner => (Reason::PressureLoopFailure, (outer, Inner::Feedforward)),
            Stage::None => return None,
        };
        self.level_one(t, reason);
        match self.ctrl.step_with(t_k, y, retry.0, retry.1) {
            Ok(c) => Some(c),
            Err(f) if f.stage == Stage::Inner => {
                self.level_one(t, Reason::PressureLoopFailure);
                self.ctrl
                    .step_with(t_k, y, retry.0, Inner::Feedforward)
                    .ok()
            }
            Err(_) => None,
        }
    }

    fn level_one(&mut self, t: f64, reason: Reason) {
        self.fallback = true;
        self.event(t, 1, reason, None);
    }
}

/// A command made finite and within [-1, 1] (NaN closes the valve).
#[inline]
fn sanitise(s: f64) -> f64 {
    if s.is_finite() {
        s.clamp(-1.0, 1.0)
    } else {
        0.0
    }
}
