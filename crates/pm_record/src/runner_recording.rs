//! The runner's recording (`Runner(..., record=path)`, `pmx_runner` with a recording path): the path is checked when the runner is made
//! (nothing is created or changed until its run starts); the run creates the file and starts the writer
//! thread (`pm_record::RingWriter`) that drains the loop's ring;
//! the run's end drains the rest and writes the loop's counters and the summary. One recording holds one
//! run. What went wrong with the recording (a write error, dropped samples) is a warning at the end of
//! the run, never a reason to stop the axis.

use crate::json::{object, Value};
use crate::{check, create, Recorder, RingWriter, RunInfo};
use pm_core::runner::SampleRing;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::{SystemTime, UNIX_EPOCH};

/// Samples the ring holds: 8.192 s at 1 kHz, far more than the writer thread ever falls behind.
pub const RING_CAPACITY: usize = 8192;

/// A runner's recording: its checked path until its run starts, then the writer thread.
pub struct RunnerRecording {
    pending: Option<(PathBuf, bool, RunInfo)>,
    writer: Option<RingWriter>,
    /// The ring the loop pushes into.
    pub ring: Arc<SampleRing>,
}

/// The loop's counters at the end of a run, as written into the recording.
pub struct Counters {
    /// Cycles served.
    pub cycles: u64,
    /// Overruns.
    pub overruns: u64,
    /// Missed deadlines.
    pub missed: u64,
    /// The period, microseconds.
    pub period_us: f64,
    /// True if the loop kept to the wall clock.
    pub paced: bool,
}

impl RunnerRecording {
    /// Checks the path (its folder must exist; an existing file only with `force`).
    pub fn new(path: &Path, force: bool, info: RunInfo) -> Result<Self, String> {
        check(path, force).map_err(|e| e.to_string())?;
        Ok(RunnerRecording {
            pending: Some((path.to_path_buf(), force, info)),
            writer: None,
            ring: Arc::new(SampleRing::new(RING_CAPACITY)),
        })
    }

    /// Creates the file and starts the writer thread of the run about to start (its start time now).
    pub fn start(&mut self) -> Result<(), String> {
        let Some((path, force, mut info)) = self.pending.take() else {
            return Err(
                "runner: its recording holds one run (make a new runner with another recording file)"
                    .into(),
            );
        };
        info.start_ns = SystemTime::now()
            .duration_since(UNIX_EPOCH)
            .map_or(0, |d| d.as_nanos() as u64);
        let file = match create(&path, force) {
            Ok(f) => f,
            Err(e) => {
                // Nothing was written: the run may be started again once the path is fixed.
                self.pending = Some((path, force, info));
                return Err(e.to_string());
            }
        };
        let rec = Recorder::new(file, &info).map_err(|e| e.to_string())?;
        self.writer = Some(RingWriter::spawn(self.ring.clone(), rec).map_err(|e| e.0)?);
        Ok(())
    }

    /// After the loop ended: the rest of the ring, the counters and the summary. Returns the warnings
    /// (a write error; samples dropped).
    pub fn finish(&mut self, c: &Counters) -> Vec<String> {
        let Some(w) = self.writer.take() else {
            return Vec::new();
        };
        // Written into the summary: the drops so far (a write error adds those it loses, see below).
        let dropped = self.ring.dropped();
        let mut json = String::new();
        object(
            &mut json,
            [
                "cycles",
                "overruns",
                "missed_deadlines",
                "recording_dropped",
                "period_us",
                "paced",
            ]
            .into_iter(),
            &[
                Value::Int(c.cycles),
                Value::Int(c.overruns),
                Value::Int(c.missed),
                Value::Int(dropped),
                Value::Num(c.period_us),
                Value::Bool(c.paced),
            ],
        );
        let mut warnings = Vec::new();
        if let Err(e) = w.finish(&self.ring, &[("pm_axis.runner", &json)]) {
            warnings.push(format!(
                "{e}; the recording ends at its last complete chunk"
            ));
        }
        let dropped = self.ring.dropped();
        if dropped > 0 {
            warnings.push(format!(
                "record: {dropped} samples were dropped (the recording's writer could not keep up); the recording counts them"
            ));
        }
        warnings
    }
}
