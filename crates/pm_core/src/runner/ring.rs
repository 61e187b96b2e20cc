//! The recording ring of the real-time loop: a preallocated, bounded, lock-free single-producer
//! single-consumer queue of [`LoopSample`]s. The loop thread pushes one sample per cycle and nothing else
//! (atomic stores into preallocated slots: no allocation, no lock, no system call); a writer thread
//! outside the loop pops them. A push into a full ring drops the sample and counts it.
//!
//! Each slot is `FIELDS` atomic words (the sample's numbers as f64 bits); `head` counts the samples
//! pushed, `tail` those popped. The producer writes a slot, then publishes it with a release store of
//! `head`; the consumer reads `head` with acquire, copies the slot, then frees it with a release store of
//! `tail`, which the producer reads with acquire before reusing the slot.

use std::sync::atomic::{AtomicU64, Ordering};

/// One cycle of the loop as recorded.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LoopSample {
    /// The deadline's index.
    pub k: u64,
    /// The deadline served, s from the start.
    pub t: f64,
    /// The measurement `(x_S, v_S, p_l, p_r)` as the controller received it.
    pub measurement: [f64; 4],
    /// The commands `(s_l, s_r)` written.
    pub command: [f64; 2],
    /// The controller's level.
    pub level: u8,
    /// Read, compute and write times, ns.
    pub times_ns: [u64; 3],
    /// Wake-up minus deadline, s (NaN when not paced).
    pub lateness: f64,
}

const FIELDS: usize = 13;

impl LoopSample {
    fn words(&self) -> [u64; FIELDS] {
        let m = self.measurement;
        [
            self.k,
            self.t.to_bits(),
            m[0].to_bits(),
            m[1].to_bits(),
            m[2].to_bits(),
            m[3].to_bits(),
            self.command[0].to_bits(),
            self.command[1].to_bits(),
            u64::from(self.level),
            self.times_ns[0],
            self.times_ns[1],
            self.times_ns[2],
            self.lateness.to_bits(),
        ]
    }

    fn of(w: &[u64; FIELDS]) -> Self {
        let f = |i: usize| f64::from_bits(w[i]);
        LoopSample {
            k: w[0],
            t: f(1),
            measurement: [f(2), f(3), f(4), f(5)],
            command: [f(6), f(7)],
            level: w[8] as u8,
            times_ns: [w[9], w[10], w[11]],
            lateness: f(12),
        }
    }
}

/// The ring (see the module doc). Share it between the two threads (e.g. in an `Arc`).
#[derive(Debug)]
pub struct SampleRing {
    slots: Box<[AtomicU64]>,
    capacity: u64,
    head: AtomicU64,
    tail: AtomicU64,
    dropped: AtomicU64,
}

impl SampleRing {
    /// A ring of `capacity` samples (at least 1), allocated here once.
    pub fn new(capacity: usize) -> Self {
        let capacity = capacity.max(1);
        SampleRing {
            slots: (0..capacity * FIELDS).map(|_| AtomicU64::new(0)).collect(),
            capacity: capacity as u64,
            head: AtomicU64::new(0),
            tail: AtomicU64::new(0),
            dropped: AtomicU64::new(0),
        }
    }

    /// Its capacity, samples.
    pub fn capacity(&self) -> usize {
        self.capacity as usize
    }

    /// Producer side: queues `s`; false (and the drop counted) if the ring is full.
    #[inline]
    pub fn push(&self, s: &LoopSample) -> bool {
        let head = self.head.load(Ordering::Relaxed);
        if head - self.tail.load(Ordering::Acquire) >= self.capacity {
            self.dropped.fetch_add(1, Ordering::Relaxed);
            return false;
        }
        let at = (head % self.capacity) as usize * FIELDS;
        for (slot, w) in self.slots[at..at + FIELDS].iter().zip(s.words()) {
            slot.store(w, Ordering::Relaxed);
        }
        self.head.store(head + 1, Ordering::Release);
        true
    }

    /// Consumer side: the oldest queued sample, if any.
    #[inline]
    pub fn pop(&self) -> Option<LoopSample> {
        let tail = self.tail.load(Ordering::Relaxed);
        if tail == self.head.load(Ordering::Acquire) {
            return None;
        }
        let at = (tail % self.capacity) as usize * FIELDS;
        let mut w = [0u64; FIELDS];
        for (o, slot) in w.iter_mut().zip(&self.slots[at..at + FIELDS]) {
            *o = slot.load(Ordering::Relaxed);
        }
        self.tail.store(tail + 1, Ordering::Release);
        Some(LoopSample::of(&w))
    }

    /// Samples dropped because the ring was full.
    pub fn dropped(&self) -> u64 {
        self.dropped.load(Ordering::Relaxed)
    }

    /// Samples pushed so far.
    pub fn pushed(&self) -> u64 {
        self.head.load(Ordering::Acquire)
    }
}
