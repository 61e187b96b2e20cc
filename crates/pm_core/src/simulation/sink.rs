//! What a recorded sample of [`super::simulate_with`] hands to its sink: the measurement as the
//! controller received it, the command in effect, the reference, the controller's diagnostics (desired
//! pressures, observer, the NMPC's last sample), the supervisor and the truth plant's state.

use crate::cascade::Diagnostics;
use crate::error::Result;
use crate::learning::LearningSample;
use crate::supervisor::Supervisor;
use crate::trajectory::RefSample;

/// One recorded inner sample.
#[derive(Debug, Clone, Copy)]
pub struct Sample<'a> {
    /// Inner sample index.
    pub k: u64,
    /// Time, s.
    pub t: f64,
    /// The measurement `(x_S, v_S, p_l, p_r)` the controller received (faults applied), SI.
    pub measurement: [f64; 4],
    /// The spool commands `(s_l, s_r)` in effect.
    pub command: [f64; 2],
    /// The reference at this sample.
    pub reference: RefSample,
    /// What the controller's last step did.
    pub diagnostics: &'a Diagnostics,
    /// The supervisor, when it runs.
    pub supervisor: Option<&'a Supervisor>,
    /// What learning does, with learning on.
    pub learning: Option<LearningSample>,
    /// The truth plant state `(x, v, p_l, p_r, s_l, s_r)` at this sample, SI.
    pub truth: [f64; 6],
    /// True once the carriage touched an end stop.
    pub end_stop_hit: bool,
}

/// Receives the recorded samples of a run, in order.
pub trait SampleSink {
    /// One recorded sample; an error ends the run.
    fn sample(&mut self, s: &Sample<'_>) -> Result<()>;
}

/// A sink that keeps nothing.
#[derive(Debug, Clone, Copy, Default)]
pub struct NoSink;

impl SampleSink for NoSink {
    fn sample(&mut self, _: &Sample<'_>) -> Result<()> {
        Ok(())
    }
}
