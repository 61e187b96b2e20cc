//! The supervisor's settings (`[supervisor]`): hold time, stop margin, tracking bound, deadline and
//! watchdog.

use crate::error::{Error, Result};
use crate::limits::check;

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

/// The default `hold_time`, s (the fault matrix's short and long sensor faults are made of it).
pub const DEFAULT_HOLD_TIME: f64 = 0.1;

impl Default for SupervisorConfig {
    fn default() -> Self {
        SupervisorConfig {
            enabled: false,
            hold_time: DEFAULT_HOLD_TIME,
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
