//! The supervisor's ladder inside a step: the watchdog, the detection of faulty readings (replaced by
//! the model's prediction), the triggers of the safe state, the safe actions and the cascade call with
//! the level's fallback. Methods of [`Supervisor`], called from its `step`.

use super::detect::{PRESSURE_LOST, STUCK_TIME, STUCK_TOLERANCE};
use super::status::{Reason, SafeAction};
use super::Supervisor;
use crate::cascade::{Inner, Outer, Stage};
use crate::flat::desired_pressures;
use crate::trajectory::Brake;

impl Supervisor {
    /// Counts overruns; `max_overruns` in a row enter the safe state.
    pub(super) fn watchdog(&mut self, t: f64, k: u64, expected: u64) {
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
    pub(super) fn detect(&mut self, t: f64, meas: [f64; 4], elapsed: f64) -> [f64; 4] {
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
        let window = STUCK_TIME;
        for c in 0..4 {
            if verdict[c].is_none()
                && self.mon[c].frozen(&self.lim)
                && rates[c].abs() * window > STUCK_TOLERANCE[c]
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
    pub(super) fn triggers(&mut self, t: f64, k: u64, y: [f64; 4]) {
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
    pub(super) fn action_now(&self, reason: Reason) -> SafeAction {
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

    /// Latches the safe state (a second trigger while latched may only escalate the action).
    pub(super) fn enter_safe(&mut self, t: f64, k: u64, reason: Reason) {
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

    pub(super) fn start_action(&mut self, k: u64, action: SafeAction) {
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
    pub(super) fn command(&mut self, t: f64, k: u64, y: [f64; 4]) -> [f64; 2] {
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
    pub(super) fn cascade(
        &mut self,
        t: f64,
        k: u64,
        y: [f64; 4],
        outer: Outer,
    ) -> Option<[f64; 2]> {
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

    pub(super) fn level_one(&mut self, t: f64, reason: Reason) {
        self.fallback = true;
        self.event(t, 1, reason, None);
    }
}
