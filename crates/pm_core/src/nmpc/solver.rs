//! One Gauss-Newton / minimum-norm iteration on preallocated buffers: error rows (20), (38)-(40) and the
//! mean-pressure row, the Jacobian by the chain rule (34)-(37), `S = J J^T`, the regularisation (28),
//! the Cholesky solve, the minimum-norm step (29)-(30) and the Armijo step width.
//!
//! Row layout of the error vector `e` and of `J` (row-major, `2M` columns, stage `i` in columns
//! `2i, 2i+1` = `p_l, p_r`): two rows per error point (position, velocity; intermediate points first, M
//! last), then the penalty rows `z_l, z_r` (39) if on, then the mean-pressure row if on.

use super::rollout::{mul2, Stage, M2};
use nalgebra::{Cholesky, DMatrix, DVector, Matrix2, Vector2};

/// Armijo constant c of the step-width control.
pub const ARMIJO_C: f64 = 1e-4;
/// Halvings of the step width before the last width is taken.
pub const ARMIJO_HALVINGS: usize = 5;

/// The fixed structure of the error rows.
#[derive(Debug, Clone)]
pub(crate) struct Layout {
    /// Horizon M.
    pub m: usize,
    /// Error point indices in `1..=M`, strictly increasing, M last.
    pub points: Vec<usize>,
    /// Penalty weight w (38).
    pub penalty: Option<f64>,
    /// `[p_min, p_max]`.
    pub limits: [f64; 2],
    /// Mean-pressure row weight (0: no row).
    pub mean_w: f64,
    /// Number of rows.
    pub rows: usize,
    /// Half-open column range `[lo, hi)` holding the nonzeros of each row.
    pub ranges: Vec<(usize, usize)>,
    /// `Some(t_s)` for Euler: `A = [[1, t_s], [*, *]]`, `B = [[0, 0], [*, *]]` are exploited.
    pub euler_ts: Option<f64>,
}

impl Layout {
    pub fn new(
        m: usize,
        intermediate: &[usize],
        penalty: Option<f64>,
        limits: [f64; 2],
        mean_w: f64,
        euler_ts: Option<f64>,
    ) -> Self {
        let mut points = Vec::with_capacity(intermediate.len() + 1);
        points.extend_from_slice(intermediate);
        points.push(m);
        let mut ranges = Vec::new();
        for &k in &points {
            ranges.push((0, 2 * k));
            ranges.push((0, 2 * k));
        }
        if penalty.is_some() {
            ranges.push((0, 2 * m));
            ranges.push((0, 2 * m));
        }
        if mean_w > 0.0 {
            ranges.push((2 * m - 2, 2 * m));
        }
        Layout {
            m,
            rows: ranges.len(),
            points,
            penalty,
            limits,
            mean_w,
            ranges,
            euler_ts,
        }
    }

    /// Penalty g (38) of one input.
    #[inline(always)]
    fn g(&self, w: f64, u: f64) -> f64 {
        let [lo, hi] = self.limits;
        if u > hi {
            w * (u - hi) * (u - hi)
        } else if u < lo {
            w * (lo - u) * (lo - u)
        } else {
            0.0
        }
    }

    /// Derivative of g.
    #[inline(always)]
    fn dg(&self, w: f64, u: f64) -> f64 {
        let [lo, hi] = self.limits;
        if u > hi {
            2.0 * w * (u - hi)
        } else if u < lo {
            2.0 * w * (u - lo)
        } else {
            0.0
        }
    }

    /// Error rows for the states `xs` of the input vector `v`; returns `1/2 |e|^2`.
    #[inline]
    pub fn errors(
        &self,
        xs: &[[f64; 2]],
        v: &[f64],
        targets: &[[f64; 2]],
        pm_target: f64,
        e: &mut [f64],
    ) -> f64 {
        let mut r = 0;
        for (&k, t) in self.points.iter().zip(targets) {
            if let (Some(x), Some(pair)) = (xs.get(k), e.get_mut(r..r + 2)) {
                pair[0] = x[0] - t[0];
                pair[1] = x[1] - t[1];
            }
            r += 2;
        }
        if let Some(w) = self.penalty {
            let (mut zl, mut zr) = (0.0, 0.0);
            for p in v.chunks_exact(2) {
                zl += self.g(w, p[0]);
                zr += self.g(w, p[1]);
            }
            if let Some(pair) = e.get_mut(r..r + 2) {
                pair[0] = zl;
                pair[1] = zr;
            }
            r += 2;
        }
        if self.mean_w > 0.0 {
            if let (Some(slot), Some(last)) = (e.get_mut(r), v.get(2 * self.m - 2..2 * self.m)) {
                *slot = self.mean_w * (0.5 * (last[0] + last[1]) - pm_target);
            }
        }
        0.5 * e.iter().map(|x| x * x).sum::<f64>()
    }

    /// Jacobian (37) of the error rows at `v` from the stage matrices, written into the nonzero pattern of
    /// `jac` (row-major, `rows x 2M`; entries outside the pattern are left untouched, i.e. zero).
    #[inline]
    pub fn jacobian(&self, stages: &[Stage], v: &[f64], jac: &mut [f64]) {
        let n2 = 2 * self.m;
        let mut rows = jac.chunks_exact_mut(n2);
        for &k in &self.points {
            let (Some(r0), Some(r1)) = (rows.next(), rows.next()) else {
                return;
            };
            let mut p: M2 = [1.0, 0.0, 0.0, 1.0];
            let k = k.min(stages.len());
            // Backward chain rule: column block i is A_{k-1} ... A_{i+1} B_i.
            let blocks = stages[..k]
                .iter()
                .zip(r0[..2 * k].chunks_exact_mut(2))
                .zip(r1[..2 * k].chunks_exact_mut(2))
                .rev();
            if let Some(ts) = self.euler_ts {
                // B = [[0, 0], [b2, b3]], A = [[1, t_s], [a2, a3]] (a3 = 1 without friction in the
                // model: p * 1.0 is p exactly, so the frictionless result is unchanged bit for bit).
                for ((st, c0), c1) in blocks {
                    let (a2, a3, b2, b3) = (st.a[2], st.a[3], st.b[2], st.b[3]);
                    c0[0] = p[1] * b2;
                    c0[1] = p[1] * b3;
                    c1[0] = p[3] * b2;
                    c1[1] = p[3] * b3;
                    p = [
                        p[0] + p[1] * a2,
                        p[0] * ts + p[1] * a3,
                        p[2] + p[3] * a2,
                        p[2] * ts + p[3] * a3,
                    ];
                }
            } else {
                for ((st, c0), c1) in blocks {
                    let c = mul2(&p, &st.b);
                    c0[0] = c[0];
                    c0[1] = c[1];
                    c1[0] = c[2];
                    c1[1] = c[3];
                    p = mul2(&p, &st.a);
                }
            }
        }
        if let Some(w) = self.penalty {
            let (Some(rl), Some(rr)) = (rows.next(), rows.next()) else {
                return;
            };
            for ((p, cl), cr) in v
                .chunks_exact(2)
                .zip(rl.chunks_exact_mut(2))
                .zip(rr.chunks_exact_mut(2))
            {
                cl[0] = self.dg(w, p[0]);
                cr[1] = self.dg(w, p[1]);
            }
        }
        if self.mean_w > 0.0 {
            if let Some(rm) = rows.next() {
                rm[n2 - 2] = 0.5 * self.mean_w;
                rm[n2 - 1] = 0.5 * self.mean_w;
            }
        }
    }
}

/// The regularisation mu = max(mu_relative trace S, mu_min) of (28) and the solve with it: if rounding
/// makes S + mu I indefinite (only possible with rows of very different scales and a tiny mu),
/// `solve(mu)` reports failure, and mu is raised and the solve tried again (at most MU_RETRIES times).
/// Returns mu (when every try failed, raised once more: the step then fails on its non-finite lambda).
#[inline]
pub(super) fn regularised(
    trace: f64,
    mu_relative: f64,
    mu_min: f64,
    mut solve: impl FnMut(f64) -> bool,
) -> f64 {
    let mut mu = (mu_relative * trace).max(mu_min);
    for _ in 0..=MU_RETRIES {
        if solve(mu) {
            break;
        }
        mu = (mu * 1e4).max(1e-12 * trace);
    }
    mu
}

/// Dot product with four independent accumulators (breaks the add latency chain).
#[inline(always)]
pub(crate) fn dot(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len().min(b.len());
    let (a, b) = (&a[..n], &b[..n]);
    let mut acc = [0.0; 4];
    let (ca, cb) = (a.chunks_exact(4), b.chunks_exact(4));
    let (ra, rb) = (ca.remainder(), cb.remainder());
    for (x, y) in ca.zip(cb) {
        acc[0] += x[0] * y[0];
        acc[1] += x[1] * y[1];
        acc[2] += x[2] * y[2];
        acc[3] += x[3] * y[3];
    }
    let mut tail = 0.0;
    for (x, y) in ra.iter().zip(rb) {
        tail += x * y;
    }
    (acc[0] + acc[1]) + (acc[2] + acc[3]) + tail
}

/// Work buffers of the linear algebra, allocated once.
#[derive(Debug, Clone)]
pub(crate) struct Linear {
    /// `S = J J^T`, row-major `rows x rows` (both triangles).
    sm: Vec<f64>,
    /// `S + mu I`, then its Cholesky factor (lower triangle); used for more than two rows.
    s: DMatrix<f64>,
    /// Right-hand side `e`, then `lambda` (28).
    lam: DVector<f64>,
}

/// Increases of mu after a failed factorisation (each x1e4).
pub(crate) const MU_RETRIES: usize = 4;

impl Linear {
    /// `lambda = (S + mu I)^{-1} e` by Cholesky; false if the result is not finite.
    fn solve(&mut self, e: &[f64], mu: f64) -> bool {
        let rows = self.lam.len();
        if rows == 2 {
            // Fixed-size Cholesky on the stack.
            let sm = &self.sm;
            let mat = Matrix2::new(sm[0] + mu, sm[1], sm[2], sm[3] + mu);
            let mut rhs = Vector2::new(e[0], e[1]);
            Cholesky::new_unchecked(mat).solve_mut(&mut rhs);
            self.lam[0] = rhs[0];
            self.lam[1] = rhs[1];
        } else {
            for (a, &ea) in e.iter().enumerate().take(rows) {
                for b in 0..=a {
                    self.s[(a, b)] = self.sm[a * rows + b];
                }
                self.s[(a, a)] += mu;
                self.lam[a] = ea;
            }
            // Cholesky in place: the buffer goes into the factorisation and comes back, no allocation.
            let mat = std::mem::replace(&mut self.s, DMatrix::zeros(0, 0));
            let chol = Cholesky::new_unchecked(mat);
            chol.solve_mut(&mut self.lam);
            self.s = chol.unpack_dirty();
        }
        self.lam.iter().all(|l| l.is_finite())
    }

    pub fn new(rows: usize) -> Self {
        Linear {
            sm: vec![0.0; rows * rows],
            s: DMatrix::zeros(rows, rows),
            lam: DVector::zeros(rows),
        }
    }

    /// Minimum-norm step (29) with (28): `du = -J^T (S + mu I)^{-1} e`. Returns `(mu, d)`, `d` the
    /// directional derivative `e^T J du = -e^T S lambda` of the merit `1/2 |e|^2`.
    pub fn min_norm_step(
        &mut self,
        lay: &Layout,
        jac: &[f64],
        e: &[f64],
        mu_relative: f64,
        mu_min: f64,
        du: &mut [f64],
    ) -> (f64, f64) {
        let n2 = 2 * lay.m;
        let rows = lay.rows;
        let row = |a: usize| {
            let (lo, hi) = lay.ranges[a];
            (lo, &jac[a * n2 + lo..a * n2 + hi])
        };
        // S = J J^T over the intersections of the nonzero ranges.
        let mut trace = 0.0;
        for a in 0..rows {
            let (la, ja) = row(a);
            let ha = la + ja.len();
            for b in 0..=a {
                let (lb, jb) = row(b);
                let hb = lb + jb.len();
                let (lo, hi) = (la.max(lb), ha.min(hb));
                let v = if lo < hi {
                    dot(&ja[lo - la..hi - la], &jb[lo - lb..hi - lb])
                } else {
                    0.0
                };
                self.sm[a * rows + b] = v;
                self.sm[b * rows + a] = v;
            }
            trace += self.sm[a * rows + a];
        }
        let mu = regularised(trace, mu_relative, mu_min, |mu| self.solve(e, mu));
        // du = -J^T lambda.
        du.fill(0.0);
        for a in 0..rows {
            let (lo, ja) = row(a);
            let l = self.lam[a];
            for (d, j) in du[lo..lo + ja.len()].iter_mut().zip(ja) {
                *d -= l * j;
            }
        }
        // d = -e^T S lambda.
        let mut dd = 0.0;
        for (a, &ea) in e.iter().enumerate().take(rows) {
            let srow = &self.sm[a * rows..(a + 1) * rows];
            dd -= ea * dot(srow, self.lam.as_slice());
        }
        (mu, dd)
    }
}
