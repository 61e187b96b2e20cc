//! Transport delays on the integration grid: a signal is recorded at every plant integration step and
//! read `d` seconds in the past by linear interpolation between the two grid points around `t - d`
//! (before the first point it is held at its first value: the rig rests before the run starts). The
//! ring buffer is allocated once, when the delay line is made; recording and reading allocate nothing.
//! Both the line and the command queue can take back what was recorded since a mark ([`DelayLine::mark`],
//! [`CommandQueue::mark`]): the simulated rig's sample is all or nothing.

use crate::error::{Error, Result};

/// A history of `W` channels sampled on a (possibly non-uniform) time grid.
#[derive(Debug, Clone)]
pub struct DelayLine<const W: usize> {
    t: Box<[f64]>,
    y: Box<[[f64; W]]>,
    head: usize,
    len: usize,
    /// The points kept at a mark; the ring has room for `t.len() - keep` more.
    keep: usize,
    /// True once a point was dropped (reads before the oldest point held are then an error).
    dropped: bool,
}

/// What [`DelayLine::rollback`] restores: the ring's place and its last point (which a push at the same
/// time replaces).
#[derive(Debug, Clone, Copy)]
pub struct LineMark<const W: usize> {
    head: usize,
    len: usize,
    dropped: bool,
    last: (f64, [f64; W]),
}

impl<const W: usize> DelayLine<W> {
    /// A line holding `capacity` points (at least 2), starting with `y0` at `t0`.
    pub fn new(capacity: usize, t0: f64, y0: [f64; W]) -> Self {
        Self::with_room(capacity, 0, t0, y0)
    }

    /// A line holding `capacity` points (at least 2) at each [`mark`](Self::mark), with room for `room`
    /// more pushes after it that drop nothing (so that [`rollback`](Self::rollback) is exact).
    pub fn with_room(capacity: usize, room: usize, t0: f64, y0: [f64; W]) -> Self {
        let keep = capacity.max(2);
        let mut line = DelayLine {
            t: vec![0.0; keep + room].into_boxed_slice(),
            y: vec![[0.0; W]; keep + room].into_boxed_slice(),
            head: 0,
            len: 0,
            keep,
            dropped: false,
        };
        line.push(t0, y0);
        line
    }

    /// Drops the points beyond the line's capacity (the oldest) and returns the mark to roll back to:
    /// the pushes after it drop nothing while they fit the room the line was made with.
    pub fn mark(&mut self) -> LineMark<W> {
        if self.len > self.keep {
            self.len = self.keep;
            self.dropped = true;
        }
        let last = self.at(self.len - 1);
        LineMark {
            head: self.head,
            len: self.len,
            dropped: self.dropped,
            last: (self.t[last], self.y[last]),
        }
    }

    /// Takes back every push since `m` (exact while they fit the line's room).
    pub fn rollback(&mut self, m: &LineMark<W>) {
        self.head = m.head;
        self.len = m.len;
        self.dropped = m.dropped;
        let last = self.at(self.len - 1);
        (self.t[last], self.y[last]) = m.last;
    }

    /// Number of points the line holds.
    pub fn capacity(&self) -> usize {
        self.t.len()
    }

    /// Appends the point `(t, y)`; `t` must not be before the last point (a point at the same time
    /// replaces it). The oldest point is dropped when the line is full.
    #[inline]
    pub fn push(&mut self, t: f64, y: [f64; W]) {
        let cap = self.t.len();
        if self.len > 0 {
            let last = (self.head + cap - 1) % cap;
            if t <= self.t[last] {
                self.t[last] = t;
                self.y[last] = y;
                return;
            }
        }
        self.t[self.head] = t;
        self.y[self.head] = y;
        self.head = (self.head + 1) % cap;
        self.dropped |= self.len == cap;
        self.len = (self.len + 1).min(cap);
    }

    #[inline(always)]
    fn at(&self, i: usize) -> usize {
        let cap = self.t.len();
        (self.head + cap - self.len + i) % cap
    }

    /// The signal at time `t` (linear between grid points; the first point before it, the last after
    /// it). `Err` if `t` lies before the oldest point still held while older points were dropped (the
    /// line is too short for the delay).
    #[inline]
    pub fn read(&self, t: f64) -> Result<[f64; W]> {
        let first = self.at(0);
        if t <= self.t[first] {
            if self.dropped && t < self.t[first] {
                return Err(Error::Solver {
                    reason: "delay line too short for the delay (internal sizing error)",
                });
            }
            return Ok(self.y[first]);
        }
        let last = self.at(self.len - 1);
        if t >= self.t[last] {
            return Ok(self.y[last]);
        }
        // Binary search for the last point at or before t.
        let (mut lo, mut hi) = (0, self.len - 1);
        while hi - lo > 1 {
            let mid = (lo + hi) / 2;
            if self.t[self.at(mid)] <= t {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        let (a, b) = (self.at(lo), self.at(hi));
        let s = (t - self.t[a]) / (self.t[b] - self.t[a]);
        let mut out = [0.0; W];
        for (k, o) in out.iter_mut().enumerate() {
            *o = self.y[a][k] + s * (self.y[b][k] - self.y[a][k]);
        }
        Ok(out)
    }
}

/// What [`CommandQueue::rollback`] restores.
#[derive(Debug, Clone, Copy)]
pub struct QueueMark {
    head: usize,
    len: usize,
    applied: [f64; 2],
}

/// A queue of spool commands that take effect `delay` s after they were computed (the rig's computation
/// delay). Allocated once; stepping allocates nothing.
#[derive(Debug, Clone)]
pub struct CommandQueue {
    t: Box<[f64]>,
    cmd: Box<[[f64; 2]]>,
    head: usize,
    len: usize,
    applied: [f64; 2],
    delay: f64,
}

impl CommandQueue {
    /// A queue for commands computed every `dt` s and applied `delay` s later; the spools are closed
    /// until the first command takes effect.
    pub fn new(delay: f64, dt: f64) -> Self {
        let cap = (delay / dt).ceil() as usize + 2;
        CommandQueue {
            t: vec![0.0; cap].into_boxed_slice(),
            cmd: vec![[0.0; 2]; cap].into_boxed_slice(),
            head: 0,
            len: 0,
            applied: [0.0; 2],
            delay,
        }
    }

    /// The delay between a command's computation and its effect, s.
    pub fn delay(&self) -> f64 {
        self.delay
    }

    /// Queues the command `cmd` computed at `t`.
    pub fn push(&mut self, t: f64, cmd: [f64; 2]) -> Result<()> {
        let cap = self.t.len();
        if self.len == cap {
            return Err(Error::Solver {
                reason: "command queue full (internal sizing error)",
            });
        }
        let i = (self.head + self.len) % cap;
        self.t[i] = t + self.delay;
        self.cmd[i] = cmd;
        self.len += 1;
        Ok(())
    }

    /// The command in effect now.
    pub fn applied(&self) -> [f64; 2] {
        self.applied
    }

    /// The queue's place and its command in effect, for [`rollback`](Self::rollback): a push after the mark
    /// writes a free slot and a switch only moves the head, so rolling back is exact.
    pub fn mark(&self) -> QueueMark {
        QueueMark {
            head: self.head,
            len: self.len,
            applied: self.applied,
        }
    }

    /// Takes back every push, switch and apply since `m`.
    pub fn rollback(&mut self, m: &QueueMark) {
        self.head = m.head;
        self.len = m.len;
        self.applied = m.applied;
    }

    /// The next switching time before `t_end` (within `tol`), making its command the applied one
    /// when it is reached: returns `Some(t_switch)` for the caller to integrate up to, or `None` when
    /// no command takes effect before `t_end`.
    pub fn next_switch(&mut self, t_end: f64, tol: f64) -> Option<(f64, [f64; 2])> {
        if self.len == 0 {
            return None;
        }
        let t = self.t[self.head];
        if t <= t_end + tol {
            let c = self.cmd[self.head];
            self.head = (self.head + 1) % self.t.len();
            self.len -= 1;
            Some((t.min(t_end), c))
        } else {
            None
        }
    }

    /// Marks `cmd` as the command in effect.
    pub fn apply(&mut self, cmd: [f64; 2]) {
        self.applied = cmd;
    }
}

#[cfg(test)]
#[allow(clippy::panic, clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;

    #[test]
    fn reads_between_grid_points_and_holds_the_ends() {
        let mut l = DelayLine::<1>::new(4, 0.0, [1.0]);
        l.push(1.0, [3.0]);
        assert_eq!(l.read(-1.0).unwrap(), [1.0]);
        assert_eq!(l.read(0.25).unwrap(), [1.5]);
        assert_eq!(l.read(2.0).unwrap(), [3.0]);
        for k in 2..6 {
            l.push(k as f64, [k as f64]);
        }
        assert_eq!(l.read(4.5).unwrap(), [4.5]);
        assert!(l.read(1.0).is_err());
    }
}
