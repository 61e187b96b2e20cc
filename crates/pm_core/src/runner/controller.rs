//! What the runner needs of a controller, implemented by the plain cascade ([`AxisController`]); the
//! supervisor implements it too, with its own safe state.

use super::ring::{LoopSample, NmpcSample, SupervisorSample};
use crate::cascade::AxisController;
use crate::error::Result;
use crate::learning::OnlineEstimator;

/// A controller the runner can drive: stepped once per period, and able to say what is safe.
pub trait Controller: Send {
    /// Restarts at t = 0 with the first reading.
    fn reset(&mut self, measurement: [f64; 4]) -> Result<()>;
    /// One period at time `t` (the deadline served, s from the start): the spool commands.
    fn step(&mut self, t: f64, measurement: [f64; 4]) -> Result<[f64; 2]>;
    /// The period the controller is designed for, s.
    fn inner_sample_time(&self) -> f64;
    /// Periods per NMPC sample.
    fn nmpc_ratio(&self) -> u64;
    /// Asks for the safe state. Returns true if there is nothing more to run (the loop then closes the
    /// valves at once); false if the controller needs further steps to get there.
    fn enter_safe(&mut self) -> bool;
    /// True once the safe state asked for by [`Controller::enter_safe`] is reached.
    fn in_safe_state(&self) -> bool;
    /// The controller's level for the status (0 for the plain cascade).
    fn level(&self) -> u8 {
        0
    }
    /// Fills in what the last step did for the recording: the step's index and time, the reference,
    /// the desired pressures, the observer, the NMPC's diagnostics and the supervisor's safe state
    /// (copies only: no allocation).
    fn record(&self, s: &mut LoopSample);
    /// The cascade (the supervisor's own), for what a run learned.
    fn cascade(&self) -> &AxisController;
}

/// The plain cascade: its safe state is both valves closed, reached at once. It expects every inner
/// sample in order, so it takes its own next sample time rather than the deadline's (`t` is ignored).
impl Controller for AxisController {
    fn cascade(&self) -> &AxisController {
        self
    }

    fn reset(&mut self, measurement: [f64; 4]) -> Result<()> {
        AxisController::reset(self, measurement)
    }

    fn step(&mut self, _t: f64, measurement: [f64; 4]) -> Result<[f64; 2]> {
        let t = self.next_index() as f64 * self.config().inner_sample_time;
        AxisController::step(self, t, measurement)
    }

    fn inner_sample_time(&self) -> f64 {
        self.config().inner_sample_time
    }

    fn nmpc_ratio(&self) -> u64 {
        self.ratio() as u64
    }

    fn enter_safe(&mut self) -> bool {
        true
    }

    fn in_safe_state(&self) -> bool {
        true
    }

    fn record(&self, s: &mut LoopSample) {
        let d = self.diagnostics();
        let r = self.reference().at(d.index as usize);
        s.k = d.index;
        s.t = d.index as f64 * self.config().inner_sample_time;
        s.reference = [r.x, r.v, r.a, r.p_mean];
        s.p_desired = d.p_desired;
        s.f_hat = [d.f_hat, d.f_hat_observer];
        s.nmpc = NmpcSample::of_step(d);
        s.learning = self.learning().map(OnlineEstimator::sample);
    }
}

/// The supervisor: it takes the deadline's time (its watchdog sees overruns and catches up by its
/// rule), and its safe state is the ladder's level 3 with the action that what still works allows.
impl Controller for crate::supervisor::Supervisor {
    fn cascade(&self) -> &AxisController {
        self.controller()
    }

    fn reset(&mut self, measurement: [f64; 4]) -> Result<()> {
        crate::supervisor::Supervisor::reset(self, measurement)
    }

    fn step(&mut self, t: f64, measurement: [f64; 4]) -> Result<[f64; 2]> {
        crate::supervisor::Supervisor::step(self, t, measurement)
    }

    fn inner_sample_time(&self) -> f64 {
        self.controller().config().inner_sample_time
    }

    fn nmpc_ratio(&self) -> u64 {
        self.controller().ratio() as u64
    }

    fn enter_safe(&mut self) -> bool {
        self.request_safe()
    }

    fn in_safe_state(&self) -> bool {
        self.safe_reached()
    }

    fn level(&self) -> u8 {
        crate::supervisor::Supervisor::level(self)
    }

    fn record(&self, s: &mut LoopSample) {
        let (k, t) = (s.k, s.t);
        self.controller().record(s);
        // The deadline's index and time: the supervisor serves deadlines, not the cascade's count.
        (s.k, s.t) = (k, t);
        s.supervisor = Some(SupervisorSample::of(&self.status()));
    }
}
