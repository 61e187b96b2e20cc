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

mod config;
pub mod detect;
mod ladder;
mod status;

pub use config::{SupervisorConfig, DEFAULT_HOLD_TIME};
pub use status::{Event, EventLog, Reason, SafeAction, Status, EVENT_LOG_LEN, N_REASONS};

use crate::cascade::{AxisController, CascadeConfig};
use crate::error::{Error, Result};
use crate::trajectory::Reference;
use detect::{Limits, Monitor};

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

    /// The cascade's start-up calibration of the pressure sensors
    /// ([`AxisController::calibrate_pressure_offsets`]).
    pub fn calibrate_pressure_offsets(&mut self, vented: [f64; 2], ambient: f64) -> Result<()> {
        self.ctrl.calibrate_pressure_offsets(vented, ambient)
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
        // A learned model that may have led to the fault is not kept: the prior goes in use again.
        self.ctrl.revert_learning();
        if self.safe.take().is_some() {
            self.ctrl.set_brake(None);
            self.mon = [Monitor::default(); 4];
            self.lost_since = [None; 2];
            self.in_a_row = 0;
            self.event(self.last_t, 0, Reason::FaultReset, None);
        }
    }

    /// Fault injection: makes the cascade's NMPC fail while `on`
    /// ([`AxisController::set_nmpc_fault`]); the ladder answers with its level-1 fallback.
    pub fn set_nmpc_fault(&mut self, on: bool) {
        self.ctrl.set_nmpc_fault(on);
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
        // A faulty (replaced) measurement or the safe state must not teach the model.
        self.ctrl
            .set_learning_hold(self.safe.is_some() || self.mon.iter().any(|m| m.fault.is_some()));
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
