//! How the carriage moves: free (the carriage equation (5)), held at a position, or along a prescribed
//! path (a test bench for the pressure side).

use crate::error::{finite, Error, Result};

/// How the carriage moves.
#[derive(Debug, Clone, PartialEq)]
pub enum Motion {
    /// Newton's law (5) with friction and end stops.
    Free,
    /// Held at a position (velocity zero).
    Held(f64),
    /// Moved along a path: samples `t`, `x`, `v`, cubic Hermite between them (held past the end).
    Path(Path),
}

/// A prescribed carriage path, C1 (cubic Hermite on position and velocity samples).
#[derive(Debug, Clone, PartialEq)]
pub struct Path {
    t: Vec<f64>,
    x: Vec<f64>,
    v: Vec<f64>,
}

impl Path {
    /// A path through the samples `(t, x, v)`; `t` strictly increasing, at least two samples.
    pub fn new(t: Vec<f64>, x: Vec<f64>, v: Vec<f64>) -> Result<Self> {
        if t.len() < 2 {
            return Err(Error::invalid(
                "t",
                "a path needs at least two samples",
                t.len() as f64,
            ));
        }
        if x.len() != t.len() {
            return Err(Error::invalid(
                "x",
                "must have the length of t",
                x.len() as f64,
            ));
        }
        if v.len() != t.len() {
            return Err(Error::invalid(
                "v",
                "must have the length of t",
                v.len() as f64,
            ));
        }
        for &ti in &t {
            finite("t", ti)?;
        }
        for w in t.windows(2) {
            if w[1] <= w[0] {
                return Err(Error::invalid("t", "must be strictly increasing", w[1]));
            }
        }
        for (&xi, &vi) in x.iter().zip(&v) {
            finite("x", xi)?;
            finite("v", vi)?;
        }
        Ok(Path { t, x, v })
    }

    /// Position and velocity at time `t` (end samples held outside, velocity zero there).
    pub fn eval(&self, t: f64) -> (f64, f64) {
        let n = self.t.len();
        if t <= self.t[0] {
            return (self.x[0], if t == self.t[0] { self.v[0] } else { 0.0 });
        }
        if t >= self.t[n - 1] {
            return (
                self.x[n - 1],
                if t == self.t[n - 1] {
                    self.v[n - 1]
                } else {
                    0.0
                },
            );
        }
        let i = self.t.partition_point(|&ti| ti <= t) - 1;
        let (t0, t1) = (self.t[i], self.t[i + 1]);
        let h = t1 - t0;
        let s = (t - t0) / h;
        let (x0, x1, m0, m1) = (self.x[i], self.x[i + 1], self.v[i] * h, self.v[i + 1] * h);
        let s2 = s * s;
        let s3 = s2 * s;
        let x = (2.0 * s3 - 3.0 * s2 + 1.0) * x0
            + (s3 - 2.0 * s2 + s) * m0
            + (-2.0 * s3 + 3.0 * s2) * x1
            + (s3 - s2) * m1;
        let dx = (6.0 * s2 - 6.0 * s) * x0
            + (3.0 * s2 - 4.0 * s + 1.0) * m0
            + (-6.0 * s2 + 6.0 * s) * x1
            + (3.0 * s2 - 2.0 * s) * m1;
        (x, dx / h)
    }
}
