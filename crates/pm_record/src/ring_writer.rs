//! The runner's recording thread: drains the loop's [`SampleRing`] into a [`Recorder`], outside the
//! real-time loop (which only pushes into the ring). It encodes and compresses, closes a chunk at least
//! once a second (of log time, and of wall time while the loop is stalled) and syncs it to the disk,
//! so a run killed at any moment leaves a file readable up to its last second; [`RingWriter::finish`]
//! drains what is left and writes the summary and index.

use crate::file::RecordError;
use crate::recorder::Recorder;
use pm_core::runner::SampleRing;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// How long the writer sleeps when the ring is empty.
const POLL: Duration = Duration::from_millis(2);
/// An open chunk is closed after this much wall time without one.
const CHUNK_WALL: Duration = Duration::from_secs(1);

type Outcome = (Recorder, Result<(), RecordError>);

/// The writer thread of one recording.
pub struct RingWriter {
    stop: Arc<AtomicBool>,
    thread: JoinHandle<Outcome>,
}

fn drain(ring: &SampleRing, rec: &mut Recorder) -> Result<u64, RecordError> {
    let mut n = 0;
    while let Some(s) = ring.pop() {
        rec.write_cycle(&s)
            .map_err(|e| RecordError(format!("record: writing failed: {e}")))?;
        n += 1;
    }
    Ok(n)
}

fn run(ring: &SampleRing, rec: &mut Recorder, stop: &AtomicBool) -> Result<(), RecordError> {
    let mut closed = Instant::now();
    loop {
        let stopping = stop.load(Ordering::Acquire);
        let n = drain(ring, rec)?;
        if stopping {
            return Ok(());
        }
        if closed.elapsed() >= CHUNK_WALL {
            rec.close_chunk()
                .map_err(|e| RecordError(format!("record: writing failed: {e}")))?;
            closed = Instant::now();
        }
        if n == 0 {
            std::thread::sleep(POLL);
        }
    }
}

impl RingWriter {
    /// Starts the thread writing `ring`'s samples into `rec` (real-time chunks: a second each, synced).
    pub fn spawn(ring: Arc<SampleRing>, mut rec: Recorder) -> Result<Self, RecordError> {
        rec.real_time();
        let stop = Arc::new(AtomicBool::new(false));
        let flag = stop.clone();
        let thread = std::thread::Builder::new()
            .name("pm-axis-recorder".into())
            .spawn(move || {
                let r = run(&ring, &mut rec, &flag);
                if r.is_err() {
                    // A loop waiting for room must not wait for a writer that has stopped.
                    ring.close();
                }
                (rec, r)
            })
            .map_err(|e| RecordError(format!("record: cannot start the writer thread: {e}")))?;
        Ok(RingWriter { stop, thread })
    }

    /// True while the thread runs (false once a write failed).
    pub fn running(&self) -> bool {
        !self.thread.is_finished()
    }

    /// Once the loop has ended: drains the ring, writes each `(name, JSON object)` as Metadata and the
    /// summary; returns the samples written. On a write error every sample that is not in the file
    /// counts as dropped (those still queued, and those the writer took since its last closed chunk), so
    /// that the ring's `dropped` is the loop's cycles less the samples in the file.
    pub fn finish(self, ring: &SampleRing, metadata: &[(&str, &str)]) -> Result<u64, RecordError> {
        self.stop.store(true, Ordering::Release);
        let Ok((mut rec, r)) = self.thread.join() else {
            ring.close();
            ring.discard(0);
            return Err(RecordError("record: the writer thread failed".into()));
        };
        let drained = r.and_then(|()| drain(ring, &mut rec).map(|_| ()));
        let (n, in_file) = (rec.samples(), rec.samples_in_file());
        let done = drained.and_then(|()| rec.finish_with(metadata));
        if let Err(e) = done {
            ring.close();
            ring.discard(n - in_file);
            return Err(e);
        }
        Ok(n)
    }
}
