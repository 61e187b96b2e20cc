//! Recursive least squares of fixed size in information form, with forgetting toward the prior, a
//! Cholesky factor, an estimate kept inside its bounds, an information gate and a residual gate.
//!
//! In the normalised coordinates of the estimator (prior `theta_0`, prior covariance the identity) the
//! information matrix `R = P^-1` and vector `b = R theta_hat` take each sample `(phi, y)` as
//!
//! `R <- D R D + (I - D^2) + phi phi^T`,  `b <- D R D theta_hat + (I - D^2) theta_0 + phi y`,
//!
//! with `D = diag(sqrt(lambda_i))` the forgetting factors of each parameter: old samples are forgotten
//! toward the prior instead of toward nothing (stabilised forgetting), each parameter at its own rate
//! (a parameter that drifts, such as a sensor's offset, is forgotten faster, so that a change is
//! learned by it and not by the slow ones). Since `D R D >= D^2` when `R >= I`, by induction `R >= I`
//! at every update: every direction's variance `v^T P v` stays at or below the prior's,
//! whatever the samples (no wind-up in directions they do not excite), and `R` is positive definite, so
//! its Cholesky factor `R = L L^T` always exists; it is recomputed at each update (no rank-one downdate
//! that rounding can make indefinite). The unconstrained estimate `theta_hat = R^-1 b` is kept implicit
//! in `(R, b)`; the estimate is its projection into the box `[lo, hi]` in the metric of `R`,
//! `argmin (theta - theta_hat)^T R (theta - theta_hat)` over the box, by a fixed number of coordinate-
//! descent sweeps warm-started at the previous estimate (bounded work; each sweep does not increase the
//! objective, and every iterate is inside the box). Projecting in `R`'s metric moves correlated members
//! together, where clamping them one by one left a force map at its bounds.
//!
//! A sample is taken only if it carries information, `phi^T P phi >= min_information` (the fraction of
//! the posterior variance along `phi` that one unit-noise sample removes), and if its prediction error
//! passes the residual gate `|e| <= gate sigma sqrt(1 + phi^T P phi)`, with `sigma^2` the running mean of
//! the (gate-clipped) squared normalised errors: a single outlier is refused, while a lasting change of
//! the residual raises `sigma` within a few samples and is learned.

// Dense matrix code: rows and columns are indexed together.
#![allow(clippy::needless_range_loop)]

/// Most parameters learned at once.
pub const N_MAX: usize = 12;
/// Coordinate-descent sweeps of the projection per update.
const SWEEPS: usize = 6;
/// Weight of a new normalised squared error in the running noise variance.
const NOISE_WEIGHT: f64 = 0.02;

/// The estimator's state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rls {
    n: usize,
    theta: [f64; N_MAX],
    theta0: [f64; N_MAX],
    lo: [f64; N_MAX],
    hi: [f64; N_MAX],
    r: [[f64; N_MAX]; N_MAX],
    b: [f64; N_MAX],
    /// `sqrt(lambda_i)`.
    d: [f64; N_MAX],
    l: [[f64; N_MAX]; N_MAX],
    noise: f64,
}

/// What an update did.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Update {
    /// Taken.
    Taken,
    /// Refused: a non-finite or degenerate sample or result; nothing changed.
    Rejected,
    /// Refused by the residual gate: an outlier; only the noise level moved.
    Outlier,
    /// Skipped: the sample carries less information than `min_information`; nothing changed.
    Uninformative,
}

/// The gates of an update.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Gates {
    /// Least `phi^T P phi` of a sample that is taken.
    pub min_information: f64,
    /// Largest prediction error in standard deviations (`f64::INFINITY`: no gate).
    pub residual_gate: f64,
}

impl Rls {
    /// `n` (at most [`N_MAX`]) parameters starting at `theta0` with covariance the identity, the
    /// estimate kept within `[lo, hi]` (each containing `theta0`), forgetting factors `lambda` in (0, 1]
    /// (a factor outside is taken as 1).
    pub fn new(n: usize, theta0: &[f64], lo: &[f64], hi: &[f64], lambda: &[f64]) -> Self {
        let n = n.min(N_MAX);
        let mut rls = Rls {
            n,
            theta: [0.0; N_MAX],
            theta0: [0.0; N_MAX],
            lo: [f64::NEG_INFINITY; N_MAX],
            hi: [f64::INFINITY; N_MAX],
            r: [[0.0; N_MAX]; N_MAX],
            b: [0.0; N_MAX],
            d: [1.0; N_MAX],
            l: [[0.0; N_MAX]; N_MAX],
            noise: 1.0,
        };
        rls.lo[..n].copy_from_slice(&lo[..n]);
        for (d, &lam) in rls.d.iter_mut().zip(&lambda[..n]) {
            *d = if lam > 0.0 && lam <= 1.0 {
                lam.sqrt()
            } else {
                1.0
            };
        }
        rls.hi[..n].copy_from_slice(&hi[..n]);
        rls.restart(theta0);
        rls
    }

    /// Starts again at `theta` (clamped into the bounds), now the prior's mean, with the prior's
    /// covariance, the identity.
    pub fn restart(&mut self, theta: &[f64]) {
        let n = self.n;
        for i in 0..n {
            self.theta[i] = theta[i].clamp(self.lo[i], self.hi[i]);
            self.theta0[i] = self.theta[i];
            self.b[i] = self.theta[i];
            for j in 0..n {
                let d = if i == j { 1.0 } else { 0.0 };
                self.r[i][j] = d;
                self.l[i][j] = d;
            }
        }
        self.noise = 1.0;
    }

    /// The number of parameters.
    pub fn len(&self) -> usize {
        self.n
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.n == 0
    }

    /// The estimate (inside the bounds).
    pub fn theta(&self) -> &[f64] {
        &self.theta[..self.n]
    }

    /// The running variance of the normalised prediction errors.
    pub fn noise(&self) -> f64 {
        self.noise
    }

    /// `phi^T P phi`, the posterior variance along `phi`.
    pub fn information(&self, phi: &[f64; N_MAX]) -> f64 {
        let w = forward(&self.l, phi, self.n);
        w[..self.n].iter().map(|v| v * v).sum()
    }

    /// The covariance's diagonal entry `i`, `(R^-1)_ii`.
    pub fn variance(&self, i: usize) -> f64 {
        let mut e = [0.0; N_MAX];
        if i >= self.n {
            return 0.0;
        }
        e[i] = 1.0;
        self.information(&e)
    }

    /// The covariance `P = R^-1` (leading `n x n` block), for checks and reports.
    pub fn covariance(&self) -> [[f64; N_MAX]; N_MAX] {
        let mut p = [[0.0; N_MAX]; N_MAX];
        for (j, col) in (0..self.n).map(|j| (j, self.solve_unit(j))) {
            for i in 0..self.n {
                p[i][j] = col[i];
            }
        }
        p
    }

    fn solve_unit(&self, j: usize) -> [f64; N_MAX] {
        let mut e = [0.0; N_MAX];
        e[j] = 1.0;
        backward(&self.l, &forward(&self.l, &e, self.n), self.n)
    }

    /// One sample `y = phi^T theta + e` through the gates. A non-finite sample or result is rejected and
    /// changes nothing.
    pub fn update(&mut self, phi: &[f64; N_MAX], y: f64, gates: Gates) -> Update {
        let n = self.n;
        if !y.is_finite() || phi[..n].iter().any(|v| !v.is_finite()) {
            return Update::Rejected;
        }
        let quad = self.information(phi);
        if !quad.is_finite() {
            return Update::Rejected;
        }
        if quad < gates.min_information {
            return Update::Uninformative;
        }
        let err = y - (0..n).map(|i| phi[i] * self.theta[i]).sum::<f64>();
        let z2 = err * err / (1.0 + quad);
        if !z2.is_finite() {
            return Update::Rejected;
        }
        let limit = gates.residual_gate * gates.residual_gate * self.noise;
        self.noise += NOISE_WEIGHT * (z2.min(limit) - self.noise);
        if z2 > limit {
            return Update::Outlier;
        }
        // The forgotten information D R D around the free estimate, and the prior's (I - D^2).
        let hat = backward(&self.l, &forward(&self.l, &self.b, n), n);
        let d = &self.d;
        let mut r = [[0.0; N_MAX]; N_MAX];
        let mut b = [0.0; N_MAX];
        for i in 0..n {
            let mut rdh = 0.0;
            for j in 0..n {
                let rij = d[i] * self.r[i][j] * d[j];
                rdh += rij * hat[j];
                let prior = if i == j { 1.0 - d[i] * d[i] } else { 0.0 };
                r[i][j] = rij + prior + phi[i] * phi[j];
            }
            b[i] = rdh + (1.0 - d[i] * d[i]) * self.theta0[i] + phi[i] * y;
        }
        let Some(l) = cholesky(&r, n) else {
            return Update::Rejected;
        };
        let free = backward(&l, &forward(&l, &b, n), n);
        let mut theta = self.theta;
        project(&r, &free, &self.lo, &self.hi, n, &mut theta);
        if !theta[..n].iter().all(|v| v.is_finite()) {
            return Update::Rejected;
        }
        self.r = r;
        self.b = b;
        self.l = l;
        self.theta = theta;
        Update::Taken
    }
}

/// The Cholesky factor `L` of the leading `n x n` block of `r` (None unless positive definite).
fn cholesky(r: &[[f64; N_MAX]; N_MAX], n: usize) -> Option<[[f64; N_MAX]; N_MAX]> {
    let mut l = [[0.0; N_MAX]; N_MAX];
    for i in 0..n {
        for j in 0..=i {
            let s: f64 = (0..j).map(|k| l[i][k] * l[j][k]).sum();
            let v = r[i][j] - s;
            if i == j {
                if !(v > 0.0 && v.is_finite()) {
                    return None;
                }
                l[i][i] = v.sqrt();
            } else {
                l[i][j] = v / l[j][j];
            }
        }
    }
    Some(l)
}

/// `L^-1 v`.
fn forward(l: &[[f64; N_MAX]; N_MAX], v: &[f64; N_MAX], n: usize) -> [f64; N_MAX] {
    let mut w = [0.0; N_MAX];
    for i in 0..n {
        let s: f64 = (0..i).map(|k| l[i][k] * w[k]).sum();
        w[i] = (v[i] - s) / l[i][i];
    }
    w
}

/// `L^-T w`.
fn backward(l: &[[f64; N_MAX]; N_MAX], w: &[f64; N_MAX], n: usize) -> [f64; N_MAX] {
    let mut x = [0.0; N_MAX];
    for i in (0..n).rev() {
        let s: f64 = (i + 1..n).map(|k| l[k][i] * x[k]).sum();
        x[i] = (w[i] - s) / l[i][i];
    }
    x
}

/// Coordinate descent on `(theta - free)^T R (theta - free)` over the box, from `theta` (clamped first).
fn project(
    r: &[[f64; N_MAX]; N_MAX],
    free: &[f64; N_MAX],
    lo: &[f64; N_MAX],
    hi: &[f64; N_MAX],
    n: usize,
    theta: &mut [f64; N_MAX],
) {
    if (0..n).all(|i| free[i] >= lo[i] && free[i] <= hi[i]) {
        theta[..n].copy_from_slice(&free[..n]);
        return;
    }
    for i in 0..n {
        theta[i] = theta[i].clamp(lo[i], hi[i]);
    }
    for _ in 0..SWEEPS {
        for i in 0..n {
            let g: f64 = (0..n).map(|j| r[i][j] * (theta[j] - free[j])).sum();
            theta[i] = (theta[i] - g / r[i][i]).clamp(lo[i], hi[i]);
        }
    }
}
