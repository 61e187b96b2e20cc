//! The runner's recording (`Runner(..., record=path)`, `pmx_runner` with a recording path): the path is checked when the runner is made
//! (nothing is created or changed until its run starts); the run creates the file and starts the writer
//! thread (`pm_record::RingWriter`) that drains the loop's ring;
//! the run's end drains the rest and writes the loop's counters and the summary. One recording holds one
//! run. The same writer thread feeds the run's live view (`live=`, [`crate::live`]), with or without a
//! recording. What went wrong with the recording (a write error, dropped samples) is a warning at the end of
//! the run, never a reason to stop the axis.

use crate::json::{object, Value};
use crate::live::LiveServer;
use crate::{check, create, Recorder, RingWriter, RunInfo};
use pm_core::runner::SampleRing;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::{SystemTime, UNIX_EPOCH};

/// Samples the ring holds: 8.192 s at 1 kHz, far more than the writer thread ever falls behind.
pub const RING_CAPACITY: usize = 8192;

/// A runner's recording and live view: its checked path until its run starts, then the writer thread.
pub struct RunnerRecording {
    /// The file and whether it may be replaced (None: a live view only).
    file: Option<(PathBuf, bool)>,
    /// True once the file was created (it holds one run).
    used: bool,
    info: RunInfo,
    live: Option<Arc<LiveServer>>,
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
    /// Checks the path (its folder must exist; an existing file only with `force`); `path` None: the
    /// `live` view only.
    pub fn new(
        path: Option<&Path>,
        force: bool,
        info: RunInfo,
        live: Option<Arc<LiveServer>>,
    ) -> Result<Self, String> {
        if let Some(p) = path {
            check(p, force).map_err(|e| e.to_string())?;
        }
        Ok(RunnerRecording {
            file: path.map(|p| (p.to_path_buf(), force)),
            used: false,
            info,
            live,
            writer: None,
            ring: Arc::new(SampleRing::new(RING_CAPACITY)),
        })
    }

    /// The live view, if the run has one.
    pub fn live(&self) -> Option<&LiveServer> {
        self.live.as_deref()
    }

    /// Creates the file and starts the writer thread of the run about to start (its start time now).
    pub fn start(&mut self) -> Result<(), String> {
        if self.used {
            return Err(
                "runner: its recording holds one run (make a new runner with another recording file)"
                    .into(),
            );
        }
        self.info.start_ns = SystemTime::now()
            .duration_since(UNIX_EPOCH)
            .map_or(0, |d| d.as_nanos() as u64);
        let rec = match &self.file {
            Some((path, force)) => {
                // On an error nothing was written: the run may be started again once the path is fixed.
                let file = create(path, *force).map_err(|e| e.to_string())?;
                self.used = true;
                Some(Recorder::new(file, &self.info).map_err(|e| e.to_string())?)
            }
            None => None,
        };
        let w = RingWriter::spawn(
            self.ring.clone(),
            rec,
            self.live.clone(),
            self.info.start_ns,
        );
        self.writer = Some(w.map_err(|e| e.0)?);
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
        if let Some(l) = &self.live {
            for v in l.viewers().iter().filter(|v| v.dropped > 0) {
                warnings.push(format!(
                    "live: the viewer at {} read too slowly: {} of its messages were dropped for it ({} sent; the loop and the recording do not wait for viewers)",
                    v.peer, v.dropped, v.sent
                ));
            }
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
