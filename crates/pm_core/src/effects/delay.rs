//! Transport delays on the integration grid: a signal is recorded at every plant integration step and
//! read `d` seconds in the past by linear interpolation between the two grid points around `t - d`
//! (before the first point it is held at its first value: the rig rests before the run starts). The
//! ring buffer is allocated once, when the delay line is made; recording and reading allocate nothing.

use crate::error::{Error, Result};

/// A history of `W` channels sampled on a (possibly non-uniform) time grid.
#[derive(Debug, Clone)]
pub struct DelayLine<const W: usize> {
    t: Box<[f64]>,
    y: Box<[[f64; W]]>,
    head: usize,
    len: usize,
}

impl<const W: usize> DelayLine<W> {
    /// A line holding `capacity` points (at least 2), starting with `y0` at `t0`.
    pub fn new(capacity: usize, t0: f64, y0: [f64; W]) -> Self {
        let capacity = capacity.max(2);
        let mut line = DelayLine {
            t: vec![0.0; capacity].into_boxed_slice(),
            y: vec![[0.0; W]; capacity].into_boxed_slice(),
            head: 0,
            len: 0,
        };
        line.push(t0, y0);
        line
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
            if self.len == self.t.len() && t < self.t[first] {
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
