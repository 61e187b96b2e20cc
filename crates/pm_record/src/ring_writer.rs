//! The runner's recording thread: drains the loop's [`SampleRing`] into a [`Recorder`], outside the
//! real-time loop (which only pushes into the ring). It encodes and compresses, closes a chunk at least
//! once a second (of log time, and of wall time while the loop is stalled) and syncs it to the disk,
//! so a run killed at any moment leaves a file readable up to its last second; [`RingWriter::finish`]
//! drains what is left and writes the summary and index. With a live view, the thread also hands the
//! messages of every `every`-th cycle to the [`LiveServer`] (never waiting for a viewer); a run may have
//! a live view without a recording.

use crate::file::RecordError;
use crate::live::{Batch, LiveServer, BATCH_CYCLES};
use crate::recorder::Recorder;
use crate::rows::{self, Extra};
use pm_core::runner::SampleRing;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// How long the writer sleeps when the ring is empty.
const POLL: Duration = Duration::from_millis(2);
/// An open chunk is closed after this much wall time without one.
const CHUNK_WALL: Duration = Duration::from_secs(1);

/// The recording (None: a live view only), how its writing ended, the samples drained.
type Outcome = (Option<Recorder>, Result<(), RecordError>, u64);

/// What the writer thread feeds.
struct Outputs {
    rec: Option<Recorder>,
    live: Option<Arc<LiveServer>>,
    /// The run's start, ns since the Unix epoch (the live view's log times without a recording).
    start_ns: u64,
    buf: String,
    drained: u64,
    /// The live messages of the cycles since the last hand-over, and how many cycles.
    pending: (Batch, u32),
}

/// The writer thread of one recording.
pub struct RingWriter {
    stop: Arc<AtomicBool>,
    thread: JoinHandle<Outcome>,
}

fn write_err(e: std::io::Error) -> RecordError {
    RecordError(format!("record: writing failed: {e}"))
}

impl Outputs {
    fn drain(&mut self, ring: &SampleRing) -> Result<u64, RecordError> {
        let mut n = 0;
        while let Some(s) = ring.pop() {
            let live = self.live.as_deref().filter(|l| s.k % l.every() == 0);
            let pending = &mut self.pending;
            let mut publish = |topic: usize, log: u64, json: &str| pending.0.push(topic, log, json);
            match self.rec.as_mut() {
                Some(r) if live.is_some() => r.write_cycle_tap(&s, &mut publish),
                Some(r) => r.write_cycle(&s),
                None if live.is_some() => rows::encode(
                    &s,
                    Extra::Timing,
                    self.start_ns,
                    &mut self.buf,
                    &mut |t, l, j| {
                        publish(t, l, j);
                        Ok(())
                    },
                ),
                None => Ok(()),
            }
            .map_err(write_err)?;
            if let Some(l) = live {
                // The viewers get [`BATCH_CYCLES`] live cycles at a time (20 ms at 1 kHz).
                self.pending.1 += 1;
                if self.pending.1 >= BATCH_CYCLES {
                    l.publish_batch(std::mem::take(&mut self.pending.0));
                    self.pending.1 = 0;
                }
            }
            n += 1;
            self.drained += 1;
        }
        Ok(n)
    }

    fn run(&mut self, ring: &SampleRing, stop: &AtomicBool) -> Result<(), RecordError> {
        // A chunk closes after a second of log time (the recorder), or after a second of wall time since
        // its first sample while the loop is stalled (here): `open` is when the open chunk got its first
        // sample and how many chunks were closed then.
        let mut open: Option<(Instant, u64)> = None;
        loop {
            let stopping = stop.load(Ordering::Acquire);
            let n = self.drain(ring)?;
            if stopping {
                // What the viewers have not had yet.
                if let Some(l) = self.live.as_deref().filter(|_| !self.pending.0.is_empty()) {
                    l.publish_batch(std::mem::take(&mut self.pending.0));
                }
                return Ok(());
            }
            if let Some(r) = self.rec.as_mut() {
                let has_samples = r.samples() > r.samples_in_file();
                match open {
                    Some((_, c)) if c != r.chunks_closed() || !has_samples => open = None,
                    Some((since, _)) if since.elapsed() >= CHUNK_WALL => {
                        r.close_chunk().map_err(write_err)?;
                        open = None;
                    }
                    _ => {}
                }
                if open.is_none() && r.samples() > r.samples_in_file() {
                    open = Some((Instant::now(), r.chunks_closed()));
                }
            }
            if n == 0 {
                std::thread::sleep(POLL);
            }
        }
    }
}

impl RingWriter {
    /// Starts the thread writing `ring`'s samples into `rec` (real-time chunks: a second each, synced)
    /// and handing them to `live`; `start_ns` is the run's start (the recording's, when there is one).
    pub fn spawn(
        ring: Arc<SampleRing>,
        mut rec: Option<Recorder>,
        live: Option<Arc<LiveServer>>,
        start_ns: u64,
    ) -> Result<Self, RecordError> {
        if let Some(r) = rec.as_mut() {
            r.real_time();
        }
        let stop = Arc::new(AtomicBool::new(false));
        let flag = stop.clone();
        let thread = std::thread::Builder::new()
            .name("pm-axis-recorder".into())
            .spawn(move || {
                let mut out = Outputs {
                    rec,
                    live,
                    start_ns,
                    buf: String::with_capacity(512),
                    drained: 0,
                    pending: (Batch::default(), 0),
                };
                let r = out.run(&ring, &flag);
                if r.is_err() {
                    // A loop waiting for room must not wait for a writer that has stopped.
                    ring.close();
                }
                (out.rec, r, out.drained)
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
        let Ok((rec, r, drained)) = self.thread.join() else {
            ring.close();
            ring.discard(0);
            return Err(RecordError("record: the writer thread failed".into()));
        };
        let Some(mut rec) = rec else {
            // A live view only: what is left goes nowhere (the viewers have had their share).
            let mut rest = 0;
            while ring.pop().is_some() {
                rest += 1;
            }
            return Ok(drained + rest);
        };
        let drained = r.and_then(|()| {
            while let Some(s) = ring.pop() {
                rec.write_cycle(&s).map_err(write_err)?;
            }
            Ok(())
        });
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
