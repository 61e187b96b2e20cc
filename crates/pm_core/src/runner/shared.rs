//! What the loop thread shares with its owner, lock-free: the status snapshot (a seqlock of plain data
//! held in atomics), the timing histograms (atomic bin counts) and the scheduling outcome. The loop is
//! the only writer; readers never block it and it never waits for them.

use crate::histogram::{bin_of, Histogram, BINS};
use std::sync::atomic::{fence, AtomicI64, AtomicU64, Ordering};

/// A log-binned duration histogram with atomic bins: one relaxed add per sample, read at any time.
#[derive(Debug)]
pub struct AtomicHistogram {
    bins: Box<[AtomicU64]>,
    max: AtomicU64,
}

impl Default for AtomicHistogram {
    fn default() -> Self {
        Self::new()
    }
}

impl AtomicHistogram {
    /// Empty (its bins are allocated here, once).
    pub fn new() -> Self {
        AtomicHistogram {
            bins: (0..BINS).map(|_| AtomicU64::new(0)).collect(),
            max: AtomicU64::new(0),
        }
    }

    /// Adds one duration, ns.
    #[inline]
    pub fn add(&self, ns: u64) {
        self.bins[bin_of(ns)].fetch_add(1, Ordering::Relaxed);
        self.max.fetch_max(ns, Ordering::Relaxed);
    }

    /// Clears every bin (before a run, while no loop writes).
    pub fn clear(&self) {
        for b in self.bins.iter() {
            b.store(0, Ordering::Relaxed);
        }
        self.max.store(0, Ordering::Relaxed);
    }

    /// A plain copy for quantiles.
    pub fn histogram(&self) -> Histogram {
        Histogram::from_counts(
            self.bins.iter().map(|b| b.load(Ordering::Relaxed)),
            self.max.load(Ordering::Relaxed),
        )
    }
}

/// Where the loop is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub enum Phase {
    /// Not started.
    Idle = 0,
    /// Running the controller.
    Running = 1,
    /// Asked to stop: the controller brings the axis to its safe state.
    Stopping = 2,
    /// Ended; the valves were closed.
    Stopped = 3,
    /// Ended by an error of the IO or the controller; the valves were closed.
    Failed = 4,
}

impl Phase {
    /// The name shown by `status()`.
    pub fn name(self) -> &'static str {
        match self {
            Phase::Idle => "idle",
            Phase::Running => "running",
            Phase::Stopping => "stopping",
            Phase::Stopped => "stopped",
            Phase::Failed => "failed",
        }
    }

    fn from_u64(x: u64) -> Phase {
        match x {
            1 => Phase::Running,
            2 => Phase::Stopping,
            3 => Phase::Stopped,
            4 => Phase::Failed,
            _ => Phase::Idle,
        }
    }
}

/// One snapshot of the loop, as published after every cycle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Status {
    /// Where the loop is.
    pub phase: Phase,
    /// Cycles run.
    pub cycles: u64,
    /// Time of the last cycle on the deadline grid, s from the start.
    pub t: f64,
    /// The last measurement `(x_S, v_S, p_l, p_r)`.
    pub measurement: [f64; 4],
    /// The last command written `(s_l, s_r)`.
    pub command: [f64; 2],
    /// The controller's level (0 for a plain cascade; the supervisor's ladder level).
    pub level: u8,
    /// Cycles whose work ended after the next deadline.
    pub overruns: u64,
    /// Deadlines skipped after overruns (not replayed).
    pub missed: u64,
    /// Lateness of the last wake-up, s (NaN when the loop is not paced).
    pub lateness: f64,
}

const FIELDS: usize = 13;

/// The state shared between the loop thread and its owner.
#[derive(Debug)]
pub struct Shared {
    seq: AtomicU64,
    fields: [AtomicU64; FIELDS],
    /// Read time (IO read), ns.
    pub read: AtomicHistogram,
    /// Compute time (the controller's step), ns.
    pub compute: AtomicHistogram,
    /// Write time (IO write), ns.
    pub write: AtomicHistogram,
    /// Wake-up minus deadline, ns.
    pub lateness: AtomicHistogram,
    /// |interval between two wake-ups - period|, ns.
    pub jitter: AtomicHistogram,
    /// Scheduling outcome: -1 not yet known, 0 SCHED_FIFO, 1 not requested, else 100 + errno.
    sched: AtomicI64,
    /// The recording ring the loop pushes each cycle into, when recording.
    recording: Option<std::sync::Arc<super::ring::SampleRing>>,
}

impl Default for Shared {
    fn default() -> Self {
        Self::new()
    }
}

/// The scheduling policy the loop thread got.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Sched {
    /// The thread has not reported yet.
    Pending,
    /// `SCHED_FIFO` at the requested priority.
    Fifo,
    /// Not requested (priority 0, or a loop that is not paced): the default time-sharing policy.
    Normal,
    /// Requested and refused with this OS error number: the default policy.
    Refused(i32),
}

impl Shared {
    /// Idle, empty histograms.
    pub fn new() -> Self {
        Shared {
            seq: AtomicU64::new(0),
            fields: std::array::from_fn(|_| AtomicU64::new(0)),
            read: AtomicHistogram::new(),
            compute: AtomicHistogram::new(),
            write: AtomicHistogram::new(),
            lateness: AtomicHistogram::new(),
            jitter: AtomicHistogram::new(),
            sched: AtomicI64::new(-1),
            recording: None,
        }
    }

    /// Idle, with the recording ring `ring` that the loop pushes every cycle into.
    pub fn with_recording(ring: std::sync::Arc<super::ring::SampleRing>) -> Self {
        Shared {
            recording: Some(ring),
            ..Self::new()
        }
    }

    /// The recording ring, if any.
    #[inline]
    pub fn recording(&self) -> Option<&super::ring::SampleRing> {
        self.recording.as_deref()
    }

    /// Clears the histograms and the snapshot before a run (no loop running).
    pub fn clear(&self) {
        for h in self.histograms() {
            h.clear();
        }
        self.sched.store(-1, Ordering::Relaxed);
        self.publish(&Status {
            phase: Phase::Idle,
            cycles: 0,
            t: 0.0,
            measurement: [f64::NAN; 4],
            command: [0.0; 2],
            level: 0,
            overruns: 0,
            missed: 0,
            lateness: f64::NAN,
        });
    }

    /// The five histograms: read, compute, write, lateness, jitter.
    pub fn histograms(&self) -> [&AtomicHistogram; 5] {
        [
            &self.read,
            &self.compute,
            &self.write,
            &self.lateness,
            &self.jitter,
        ]
    }

    /// Records the scheduling outcome of the loop thread.
    pub fn set_sched(&self, s: Sched) {
        let code = match s {
            Sched::Pending => -1,
            Sched::Fifo => 0,
            Sched::Normal => 1,
            Sched::Refused(e) => 100 + e as i64,
        };
        self.sched.store(code, Ordering::Release);
    }

    /// The scheduling outcome of the loop thread.
    pub fn sched(&self) -> Sched {
        match self.sched.load(Ordering::Acquire) {
            -1 => Sched::Pending,
            0 => Sched::Fifo,
            1 => Sched::Normal,
            c => Sched::Refused((c - 100) as i32),
        }
    }

    /// Publishes a snapshot (the loop is the only writer): the sequence number is odd while the fields
    /// change, so a reader that sees the same even number before and after its reads has a whole one.
    pub fn publish(&self, s: &Status) {
        let v = [
            s.phase as u64,
            s.cycles,
            s.t.to_bits(),
            s.measurement[0].to_bits(),
            s.measurement[1].to_bits(),
            s.measurement[2].to_bits(),
            s.measurement[3].to_bits(),
            s.command[0].to_bits(),
            s.command[1].to_bits(),
            s.level as u64,
            s.overruns,
            s.missed,
            s.lateness.to_bits(),
        ];
        let seq = self.seq.load(Ordering::Relaxed);
        self.seq.store(seq.wrapping_add(1), Ordering::Relaxed);
        fence(Ordering::Release);
        for (f, x) in self.fields.iter().zip(v) {
            f.store(x, Ordering::Relaxed);
        }
        self.seq.store(seq.wrapping_add(2), Ordering::Release);
    }

    /// The latest whole snapshot (retries while the loop is writing one; never blocks the loop).
    pub fn status(&self) -> Status {
        let mut v = [0u64; FIELDS];
        for _ in 0..10_000 {
            let s1 = self.seq.load(Ordering::Acquire);
            if s1 % 2 == 1 {
                std::hint::spin_loop();
                continue;
            }
            for (x, f) in v.iter_mut().zip(self.fields.iter()) {
                *x = f.load(Ordering::Relaxed);
            }
            fence(Ordering::Acquire);
            if self.seq.load(Ordering::Relaxed) == s1 {
                break;
            }
        }
        let f = f64::from_bits;
        Status {
            phase: Phase::from_u64(v[0]),
            cycles: v[1],
            t: f(v[2]),
            measurement: [f(v[3]), f(v[4]), f(v[5]), f(v[6])],
            command: [f(v[7]), f(v[8])],
            level: v[9] as u8,
            overruns: v[10],
            missed: v[11],
            lateness: f(v[12]),
        }
    }
}
