//! The controller's reference on the inner grid `t = k Dt`: evaluated from the trajectory's moves at each
//! sample, or read from arrays sampled beforehand.

use super::moves::{Channel, Moves};
use crate::error::{finite, positive, Error, Result};

/// The reference of the controller on the inner grid `t = k Dt`: evaluated from the trajectory's moves
/// at each sample (memory independent of the run's length), or read from arrays sampled beforehand
/// (past their end the last position and mean pressure hold with `v = a = 0`).
#[derive(Debug, Clone, PartialEq)]
pub struct Reference {
    source: Source,
}

#[derive(Debug, Clone, PartialEq)]
enum Source {
    Samples {
        x: Vec<f64>,
        v: Vec<f64>,
        a: Vec<f64>,
        p_mean: Vec<f64>,
    },
    Moves {
        moves: Moves,
        dt: f64,
    },
}

/// One sample of the reference.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RefSample {
    /// Position, m.
    pub x: f64,
    /// Velocity, m/s.
    pub v: f64,
    /// Acceleration, m/s^2.
    pub a: f64,
    /// Mean pressure, Pa.
    pub p_mean: f64,
}

impl Reference {
    /// Checks lengths (equal, at least 1) and finiteness.
    pub fn new(x: Vec<f64>, v: Vec<f64>, a: Vec<f64>, p_mean: Vec<f64>) -> Result<Self> {
        let n = x.len();
        if n == 0 {
            return Err(Error::invalid("reference.x", "must not be empty", 0.0));
        }
        for (name, s) in [
            ("reference.v", &v),
            ("reference.a", &a),
            ("reference.p_mean", &p_mean),
        ] {
            if s.len() != n {
                return Err(Error::invalid(
                    name,
                    "must have the length of reference.x",
                    s.len() as f64,
                ));
            }
        }
        for (name, s) in [
            ("reference.x", &x),
            ("reference.v", &v),
            ("reference.a", &a),
            ("reference.p_mean", &p_mean),
        ] {
            for &e in s.iter() {
                finite(name, e)?;
            }
        }
        Ok(Reference {
            source: Source::Samples { x, v, a, p_mean },
        })
    }

    /// The reference of `moves` on the grid `t = k dt`, evaluated at each sample.
    pub fn from_moves(moves: Moves, dt: f64) -> Result<Self> {
        positive("controller.inner_sample_time", dt)?;
        Ok(Reference {
            source: Source::Moves { moves, dt },
        })
    }

    /// Number of samples of sampled arrays; None for a reference evaluated from moves (it has no end).
    pub fn samples(&self) -> Option<usize> {
        match &self.source {
            Source::Samples { x, .. } => Some(x.len()),
            Source::Moves { .. } => None,
        }
    }

    /// The grid step of a reference evaluated from moves (None for sampled arrays).
    pub fn grid_step(&self) -> Option<f64> {
        match &self.source {
            Source::Moves { dt, .. } => Some(*dt),
            Source::Samples { .. } => None,
        }
    }

    /// The sample at inner index `k` (held past the end of sampled arrays with v = a = 0).
    #[inline]
    pub fn at(&self, k: usize) -> RefSample {
        match &self.source {
            Source::Samples { x, v, a, p_mean } => {
                let n = x.len();
                if k < n {
                    RefSample {
                        x: x[k],
                        v: v[k],
                        a: a[k],
                        p_mean: p_mean[k],
                    }
                } else {
                    RefSample {
                        x: x[n - 1],
                        v: 0.0,
                        a: 0.0,
                        p_mean: p_mean[n - 1],
                    }
                }
            }
            Source::Moves { moves, dt } => {
                let t = k as f64 * dt;
                let [x, v, a, _] = moves.at(Channel::Position, t);
                RefSample {
                    x,
                    v,
                    a,
                    p_mean: moves.at(Channel::MeanPressure, t)[0],
                }
            }
        }
    }
}

impl Moves {
    /// The controller's reference arrays on the grid `t = k dt`, `k = 0..n`.
    pub fn reference(&self, dt: f64, n: usize) -> Result<Reference> {
        positive("dt", dt)?;
        let (mut x, mut v, mut a, mut p) = (
            Vec::with_capacity(n),
            Vec::with_capacity(n),
            Vec::with_capacity(n),
            Vec::with_capacity(n),
        );
        for k in 0..n {
            let t = k as f64 * dt;
            let [xx, vv, aa, _] = self.at(Channel::Position, t);
            x.push(xx);
            v.push(vv);
            a.push(aa);
            p.push(self.at(Channel::MeanPressure, t)[0]);
        }
        Reference::new(x, v, a, p)
    }
}
