//! Recursive least squares of fixed size with exponential forgetting, a bounded covariance and
//! projection into bounds: `theta` minimises `sum_k lambda^(n-k) (y_k - phi_k^T theta)^2` plus the prior
//! `(theta - theta_0)^T P_0^-1 (theta - theta_0)`, one sample at a time, without allocation.
//!
//! Forgetting divides the covariance by `lambda` at each update; in directions the samples do not excite
//! it would grow without end (wind-up). It is skipped whenever it would take the covariance's trace above
//! the prior's, which bounds P.
//!
//! The projection clamps each member into its bounds; an update whose clamped estimate fits its own
//! sample worse than the estimate before it is refused (clamped one by one, correlated members can leave
//! a model far from every sample).

/// Most parameters learned at once.
pub const N_MAX: usize = 10;

/// The estimator's state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rls {
    n: usize,
    theta: [f64; N_MAX],
    p: [[f64; N_MAX]; N_MAX],
    trace_max: f64,
}

/// What an update did.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Update {
    /// Taken.
    Taken,
    /// Refused: a non-finite or degenerate result, or a projection into the bounds that fits the sample
    /// worse than no update; nothing changed.
    Rejected,
}

impl Rls {
    /// `n` (at most [`N_MAX`]) parameters starting at `theta0` with covariance the identity.
    pub fn new(n: usize, theta0: &[f64]) -> Self {
        let n = n.min(N_MAX);
        let mut theta = [0.0; N_MAX];
        theta[..n].copy_from_slice(&theta0[..n]);
        let mut p = [[0.0; N_MAX]; N_MAX];
        for (i, row) in p.iter_mut().enumerate().take(n) {
            row[i] = 1.0;
        }
        Rls {
            n,
            theta,
            p,
            trace_max: n as f64,
        }
    }

    /// The estimate.
    pub fn theta(&self) -> &[f64] {
        &self.theta[..self.n]
    }

    /// The covariance's diagonal entry `i`.
    pub fn variance(&self, i: usize) -> f64 {
        self.p[i][i]
    }

    /// One sample `y = phi^T theta + e` with forgetting factor `lambda` in (0, 1], the result clamped into
    /// `[lo, hi]`. A non-finite sample or result is rejected and changes nothing.
    pub fn update(
        &mut self,
        phi: &[f64; N_MAX],
        y: f64,
        lambda: f64,
        lo: &[f64; N_MAX],
        hi: &[f64; N_MAX],
    ) -> Update {
        let n = self.n;
        if !y.is_finite() || phi[..n].iter().any(|v| !v.is_finite()) {
            return Update::Rejected;
        }
        let mut pphi = [0.0; N_MAX];
        for (i, out) in pphi.iter_mut().enumerate().take(n) {
            *out = (0..n).map(|j| self.p[i][j] * phi[j]).sum();
        }
        let quad: f64 = (0..n).map(|i| phi[i] * pphi[i]).sum();
        let err = y - (0..n).map(|i| phi[i] * self.theta[i]).sum::<f64>();
        // Without forgetting first: the trace after the update decides whether to forget.
        let den = 1.0 + quad;
        if !(den.is_finite() && den > 0.0 && err.is_finite()) {
            return Update::Rejected;
        }
        let mut p = self.p;
        let mut trace = 0.0;
        for i in 0..n {
            for j in 0..n {
                p[i][j] = self.p[i][j] - pphi[i] * pphi[j] / den;
            }
            trace += p[i][i];
        }
        let forget = lambda < 1.0 && trace / lambda <= self.trace_max;
        let scale = if forget { 1.0 / lambda } else { 1.0 };
        // The gain of the forgetting update `P phi / (lambda + phi^T P phi)` equals `P phi / (1 + ...)`
        // scaled: with forgetting the old information weighs lambda, so the sample counts 1/lambda more.
        let den_f = if forget { lambda + quad } else { den };
        let mut theta = self.theta;
        let mut clamped = false;
        for i in 0..n {
            let free = self.theta[i] + pphi[i] * err / den_f;
            theta[i] = free.clamp(lo[i], hi[i]);
            clamped |= theta[i] != free;
        }
        // The unclamped update always fits the sample better than the estimate before it. Clamping the
        // members of correlated parameters one by one can leave a model far from the data (on `rig`, a
        // payload of +10 kg during a move drove the force map to its bounds and the observer's estimate
        // to 1000 N): such a projection is refused.
        if clamped && (y - (0..n).map(|i| phi[i] * theta[i]).sum::<f64>()).abs() > err.abs() {
            return Update::Rejected;
        }
        if forget {
            for i in 0..n {
                for j in 0..n {
                    p[i][j] = (self.p[i][j] - pphi[i] * pphi[j] / den_f) * scale;
                }
            }
        }
        // Symmetric by construction up to rounding; keep it exactly so.
        symmetrise(&mut p, n);
        let finite = theta[..n].iter().all(|v| v.is_finite())
            && p[..n].iter().all(|r| r[..n].iter().all(|v| v.is_finite()))
            && (0..n).all(|i| p[i][i] >= 0.0);
        if !finite {
            return Update::Rejected;
        }
        self.theta = theta;
        self.p = p;
        Update::Taken
    }
}

/// Makes the leading `n x n` block of `p` exactly symmetric (the mean of it and its transpose).
fn symmetrise(p: &mut [[f64; N_MAX]; N_MAX], n: usize) {
    for i in 1..n {
        let (upper, lower) = p.split_at_mut(i);
        for (j, row) in upper.iter_mut().enumerate() {
            let s = 0.5 * (row[i] + lower[0][j]);
            row[i] = s;
            lower[0][j] = s;
        }
    }
}
