//! The recording ring of the real-time loop: a preallocated, bounded, lock-free single-producer
//! single-consumer queue of [`LoopSample`]s. The loop thread pushes one sample per cycle and nothing else
//! (atomic stores into preallocated slots: no allocation, no lock, no system call); a writer thread
//! outside the loop pops them. A push into a full ring drops the sample and counts it; a loop that is
//! not real time (unpaced) waits for room instead ([`SampleRing::push_waiting`]).
//!
//! Each slot is `FIELDS` atomic words (the sample's numbers as f64 bits, its flags and codes packed in
//! one word); `head` counts the samples pushed, `tail` those popped. The producer writes a slot, then
//! publishes it with a release store of `head`; the consumer reads `head` with acquire, copies the slot,
//! then frees it with a release store of `tail`, which the producer reads with acquire before reusing
//! the slot.

use crate::cascade::Diagnostics;
use crate::learning::{InUse, LearningSample, Reason as LearningReason, State};
use crate::nmpc::StepInfo;
use crate::supervisor::{Reason, SafeAction, Status};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};

/// What the NMPC did at a cycle it ran.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct NmpcSample {
    /// |e| at the initial input vector.
    pub error_norm_before: f64,
    /// |e| at the improved vector (NaN with Armijo off).
    pub error_norm_after: f64,
    /// Iterations done.
    pub iterations: u64,
    /// The applied input u_k, Pa.
    pub u_apply: [f64; 2],
    /// Step width of the last iteration.
    pub step_width: f64,
    /// Regularisation of the last iteration.
    pub mu: f64,
}

impl NmpcSample {
    /// The recorded part of an NMPC step's diagnostics.
    pub fn of(i: &StepInfo) -> Self {
        NmpcSample {
            error_norm_before: i.error_norm_before,
            error_norm_after: i.error_norm_after,
            iterations: i.iterations as u64,
            u_apply: i.u_apply,
            step_width: i.step_width,
            mu: i.mu,
        }
    }

    /// What the NMPC did in the step `d` describes, if it ran in it.
    pub fn of_step(d: &Diagnostics) -> Option<Self> {
        d.nmpc.filter(|_| d.nmpc_ran).as_ref().map(Self::of)
    }
}

impl SupervisorSample {
    /// The recorded part of the supervisor's status.
    pub fn of(st: &Status) -> Self {
        SupervisorSample {
            safe: st.safe,
            reason: st.safe_reason,
            action: st.action,
        }
    }
}

/// The supervisor's safe state at a cycle (its level is [`LoopSample::level`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct SupervisorSample {
    /// True while the safe state is latched.
    pub safe: bool,
    /// The reason of the safe state.
    pub reason: Option<Reason>,
    /// The safe action.
    pub action: Option<SafeAction>,
}

/// One cycle of the loop as recorded.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LoopSample {
    /// The inner sample index of the step (the deadline's index for the supervisor, the cascade's
    /// own count for a plain cascade, which serves every sample in order).
    pub k: u64,
    /// Its time, s from the start.
    pub t: f64,
    /// The measurement `(x_S, v_S, p_l, p_r)` as the controller received it.
    pub measurement: [f64; 4],
    /// The commands `(s_l, s_r)` written.
    pub command: [f64; 2],
    /// The controller's level.
    pub level: u8,
    /// The reference `(x, v, a, p_mean)` at the step.
    pub reference: [f64; 4],
    /// The desired pressures handed to the pressure loops, Pa.
    pub p_desired: [f64; 2],
    /// The disturbance estimate used and the observer's estimate, N.
    pub f_hat: [f64; 2],
    /// The NMPC's diagnostics, at a cycle it ran.
    pub nmpc: Option<NmpcSample>,
    /// The supervisor's safe state, when it runs.
    pub supervisor: Option<SupervisorSample>,
    /// What learning does, with learning on.
    pub learning: Option<LearningSample>,
    /// Read, compute and write times, ns.
    pub times_ns: [u64; 3],
    /// Wake-up minus deadline, s (NaN when not paced).
    pub lateness: f64,
}

const FIELDS: usize = 29;
const NMPC_BIT: u64 = 1 << 8;
const SUPERVISOR_BIT: u64 = 1 << 9;
const SAFE_BIT: u64 = 1 << 10;
const LEARNING_BIT: u64 = 1 << 11;

/// `code + 1` of an optional code (0: none), and back.
fn code_of(c: Option<u8>) -> u64 {
    c.map_or(0, |c| u64::from(c) + 1)
}

fn of_code<T: Copy>(w: u64, all: &[T]) -> Option<T> {
    (w as usize)
        .checked_sub(1)
        .and_then(|i| all.get(i).copied())
}

impl LoopSample {
    fn words(&self) -> [u64; FIELDS] {
        let (m, r) = (self.measurement, self.reference);
        let n = self.nmpc.unwrap_or_default();
        let mut flags = u64::from(self.level);
        if self.nmpc.is_some() {
            flags |= NMPC_BIT;
        }
        if let Some(s) = self.supervisor {
            flags |= SUPERVISOR_BIT;
            if s.safe {
                flags |= SAFE_BIT;
            }
            flags |= code_of(s.reason.map(Reason::code)) << 16;
            flags |= code_of(s.action.map(|a| a as u8)) << 24;
        }
        let l = self.learning.unwrap_or_default();
        if self.learning.is_some() {
            flags |= LEARNING_BIT;
            flags |= code_of(l.in_use.map(InUse::code)) << 32;
            flags |= code_of(l.state.map(State::code)) << 40;
            flags |= code_of(l.reason.map(|r| r.code() - 1)) << 48;
            flags |= u64::from(l.reverts.min(255)) << 56;
        }
        let b = f64::to_bits;
        [
            self.k,
            b(self.t),
            b(m[0]),
            b(m[1]),
            b(m[2]),
            b(m[3]),
            b(self.command[0]),
            b(self.command[1]),
            flags,
            b(r[0]),
            b(r[1]),
            b(r[2]),
            b(r[3]),
            b(self.p_desired[0]),
            b(self.p_desired[1]),
            b(self.f_hat[0]),
            b(self.f_hat[1]),
            b(n.error_norm_before),
            b(n.error_norm_after),
            n.iterations,
            b(n.u_apply[0]),
            b(n.u_apply[1]),
            b(n.step_width),
            b(n.mu),
            self.times_ns[0],
            self.times_ns[1],
            self.times_ns[2],
            b(self.lateness),
            b(l.pressure_offset),
        ]
    }

    fn of(w: &[u64; FIELDS]) -> Self {
        let f = |i: usize| f64::from_bits(w[i]);
        let flags = w[8];
        LoopSample {
            k: w[0],
            t: f(1),
            measurement: [f(2), f(3), f(4), f(5)],
            command: [f(6), f(7)],
            level: (flags & 0xff) as u8,
            reference: [f(9), f(10), f(11), f(12)],
            p_desired: [f(13), f(14)],
            f_hat: [f(15), f(16)],
            nmpc: (flags & NMPC_BIT != 0).then(|| NmpcSample {
                error_norm_before: f(17),
                error_norm_after: f(18),
                iterations: w[19],
                u_apply: [f(20), f(21)],
                step_width: f(22),
                mu: f(23),
            }),
            supervisor: (flags & SUPERVISOR_BIT != 0).then(|| SupervisorSample {
                safe: flags & SAFE_BIT != 0,
                reason: of_code((flags >> 16) & 0xff, &Reason::ALL),
                action: of_code((flags >> 24) & 0xff, &SafeAction::ALL),
            }),
            learning: (flags & LEARNING_BIT != 0).then(|| LearningSample {
                in_use: of_code((flags >> 32) & 0xff, &InUse::ALL),
                state: of_code((flags >> 40) & 0xff, &State::ALL),
                reason: of_code((flags >> 48) & 0xff, &LearningReason::ALL),
                reverts: ((flags >> 56) & 0xff) as u32,
                pressure_offset: f(28),
            }),
            times_ns: [w[24], w[25], w[26]],
            lateness: f(27),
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
    closed: AtomicBool,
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
            closed: AtomicBool::new(false),
        }
    }

    /// Producer side: no slot is free with `head` samples pushed.
    #[inline]
    fn full(&self, head: u64) -> bool {
        head - self.tail.load(Ordering::Acquire) >= self.capacity
    }

    /// Its capacity, samples.
    pub fn capacity(&self) -> usize {
        self.capacity as usize
    }

    /// Producer side: queues `s`; false (and the drop counted) if the ring is full, or closed (its writer
    /// stopped: nothing would take the sample).
    #[inline]
    pub fn push(&self, s: &LoopSample) -> bool {
        let head = self.head.load(Ordering::Relaxed);
        if self.full(head) || self.closed.load(Ordering::Acquire) {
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

    /// Producer side, for a loop that is not real time (unpaced): waits (yielding the CPU) while the
    /// ring is full, so that every sample reaches the consumer, unless the consumer has closed the ring
    /// ([`SampleRing::close`]: the sample is then dropped and counted).
    pub fn push_waiting(&self, s: &LoopSample) -> bool {
        while self.full(self.head.load(Ordering::Relaxed)) && !self.closed.load(Ordering::Acquire) {
            std::thread::yield_now();
        }
        self.push(s)
    }

    /// Consumer side: no more samples will be taken (the writer stopped); a waiting push drops.
    pub fn close(&self) {
        self.closed.store(true, Ordering::Release);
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

    /// Consumer side, after a failed writer: takes every queued sample out and counts it as dropped, and
    /// counts `lost` more (samples the writer took but could not put in the file); returns the samples
    /// taken out.
    pub fn discard(&self, lost: u64) -> u64 {
        let mut n = 0;
        while self.pop().is_some() {
            n += 1;
        }
        self.dropped.fetch_add(n + lost, Ordering::Relaxed);
        n
    }

    /// Samples dropped: the ring was full or closed, or a failed writer lost them.
    pub fn dropped(&self) -> u64 {
        self.dropped.load(Ordering::Relaxed)
    }

    /// Samples pushed so far.
    pub fn pushed(&self) -> u64 {
        self.head.load(Ordering::Acquire)
    }
}
