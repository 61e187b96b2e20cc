//! Lukes' (1969) / Al'brekht's power-series solution of the HJB equation (9)-(12) for a scalar,
//! input-affine system, as used for the inner pressure loops (paper §3, eqs. (13)-(15)).
//!
//! System `dx/dt = f(x) + g(x) u` with `f(x) = f_1 x + f_2 x^2 + ...` (`f(0) = 0`) and
//! `g(x) = g_0 + g_1 x + ...` (`g(0) != 0`), cost `1/2 int (q x^2 + r u^2) dt` (`l = 0`, `N = 0`).
//! With `p(x) = J_x(x) = p_1 x + p_2 x^2 + ...` the stationarity condition (12) gives
//! `u(x) = -g(x) p(x) / r` and the HJB equation (11) becomes
//!
//! `p(x) f(x) - (g(x) p(x))^2 / (2 r) + q x^2 / 2 = 0`.
//!
//! Degree 2 of this identity is the Riccati equation `g_0^2 p_1^2 - 2 r f_1 p_1 - q r = 0` (positive,
//! stabilising root). Degree `m + 1` is linear in `p_m`, with the closed-loop pole
//! `lambda = f_1 - g_0^2 p_1 / r = -sqrt(f_1^2 + q g_0^2 / r)` as its coefficient:
//!
//! `lambda p_m = -sum_{i=1}^{m-1} p_i f_{m+1-i} + (2 w_1 w'_m + sum_{a=2}^{m-1} w_a w_{m+1-a}) / (2 r)`,
//!
//! where `w = g p` (`w_k = sum_{i+j=k} g_j p_i`) and `w'_m = w_m - g_0 p_m` holds only known terms. The
//! feedback coefficients are `u_k = -w_k / r`. Everything lives in fixed-size stack arrays: no heap.

use crate::error::{Error, Result};

/// Largest supported degree K of the feedback law (and of the value-function gradient).
pub const MAX_DEGREE: usize = 12;

/// Length of the coefficient arrays: indices `0..=MAX_DEGREE`.
pub const N_COEFF: usize = MAX_DEGREE + 1;

/// A solved scalar law of degree K: gradient coefficients `p_0..p_K` (`p_0 = 0`) and feedback
/// coefficients `u_0..u_K` (`u_0 = 0`). Entries above the degree are zero.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScalarLaw {
    degree: usize,
    grad: [f64; N_COEFF],
    u: [f64; N_COEFF],
}

/// Coefficient `k` of a power series given by its leading coefficients (missing ones are 0).
#[inline(always)]
fn coeff(s: &[f64], k: usize) -> f64 {
    s.get(k).copied().unwrap_or(0.0)
}

impl ScalarLaw {
    /// Solves the law of degree `degree` for `dx/dt = f(x) + g(x) u`, cost `1/2 int (q x^2 + r u^2)`.
    ///
    /// `f`, `g` are the power-series coefficients `f[0], f[1], ...` and `g[0], g[1], ...`; missing higher
    /// coefficients are 0, coefficients beyond what degree `K` needs (`f_1..f_K`, `g_0..g_{K-1}`) are
    /// ignored but must still be finite. Errors ([`Error::InvalidInput`], naming the argument): `degree`
    /// outside `1..=MAX_DEGREE`; non-finite coefficients; `f[0] != 0`; `g` empty or `g[0] = 0`; `q < 0`
    /// or non-finite; `r <= 0` or non-finite; `q = 0` together with `f_1 = 0` (no stabilising solution:
    /// the recursion would divide by zero).
    pub fn solve(f: &[f64], g: &[f64], q: f64, r: f64, degree: usize) -> Result<Self> {
        let mut law = Self::ZERO;
        law.solve_into(f, g, q, r, degree, &NAMES_PLAIN)?;
        Ok(law)
    }

    /// Zero coefficients, degree 0 (a slot [`ScalarLaw::solve_into`] writes).
    pub(crate) const ZERO: ScalarLaw = ScalarLaw {
        degree: 0,
        grad: [0.0; N_COEFF],
        u: [0.0; N_COEFF],
    };

    /// [`ScalarLaw::solve`] written into `self` (no copy of the result; the per-sample path), with the
    /// field names reported in errors given by `names` (`[f, g, q, r, degree]`). On error `self` may be
    /// partly written.
    pub(crate) fn solve_into(
        &mut self,
        f: &[f64],
        g: &[f64],
        q: f64,
        r: f64,
        degree: usize,
        names: &Names,
    ) -> Result<()> {
        let [nf, ng, nq, nr, nd] = *names;
        check_degree(degree, nd)?;
        let g0 = check_series(f, g, nf, ng)?;
        let f1 = check_weights(f, q, r, nq, nr)?;

        // The series f_1..f_K, g_0..g_{K-1}: read in place when given in full (the per-sample path),
        // else padded with zeros.
        let pads: [[f64; N_COEFF]; 2];
        let (fs, gs): (&[f64], &[f64]) = if f.len() > degree && g.len() >= degree {
            (f, g)
        } else {
            pads = padded_series(f, g, degree);
            (&pads[0], &pads[1])
        };
        let lin = riccati(f1, g0, q, r, nq)?;

        // p and u are written into self (the slot): on error it is partly written.
        self.grad = [0.0; N_COEFF];
        self.u = [0.0; N_COEFF];
        let mut w = [0.0; N_COEFF];
        gradient_series(&mut self.grad, &mut w, fs, gs, &lin, degree);
        feedback_series(&mut self.u, &w, r, degree);
        // Entries above the degree are 0.
        if !(crate::error::all_finite(&self.grad[..=degree])
            && crate::error::all_finite(&self.u[..=degree]))
        {
            return Err(Error::Solver {
                reason: "Lukes recursion overflowed: rescale the series",
            });
        }
        self.degree = degree;
        Ok(())
    }

    /// The degree K.
    pub fn degree(&self) -> usize {
        self.degree
    }

    /// Feedback coefficients `u_0..u_K` (`u_0 = 0`, `u_1` the LQR gain).
    pub fn feedback(&self) -> &[f64] {
        &self.u[..=self.degree]
    }

    /// Value-function gradient coefficients `p_0..p_K` of `J_x(x) = sum p_k x^k` (`p_0 = 0`, `p_1` the
    /// Riccati solution).
    pub fn gradient(&self) -> &[f64] {
        &self.grad[..=self.degree]
    }

    /// The feedback `u(x) = sum_{k=1}^K u_k x^k` (Horner).
    #[inline]
    pub fn eval(&self, x: f64) -> f64 {
        horner(self.feedback(), x)
    }

    /// The part of `u(x)` of degree 2 and above (the nonlinear terms).
    #[inline]
    pub fn eval_nonlinear(&self, x: f64) -> f64 {
        self.eval(x) - self.u[1] * x
    }
}

/// Input check of the degree K: `1..=MAX_DEGREE`.
#[inline(always)]
fn check_degree(degree: usize, nd: &'static str) -> Result<()> {
    if degree < 1 {
        return Err(Error::invalid(nd, "must be >= 1", degree as f64));
    }
    if degree <= MAX_DEGREE {
        return Ok(());
    }
    Err(Error::invalid(
        nd,
        "must be <= MAX_DEGREE (12)",
        degree as f64,
    ))
}

/// Input check of the series `f`, `g`: finite, `f(0) = 0`, `g(0) != 0`; returns `g_0`.
#[inline(always)]
fn check_series(f: &[f64], g: &[f64], nf: &'static str, ng: &'static str) -> Result<f64> {
    for (name, c) in [(nf, f), (ng, g)] {
        if !crate::error::all_finite(c) {
            let bad = c
                .iter()
                .copied()
                .find(|c| !c.is_finite())
                .unwrap_or(f64::NAN);
            return Err(Error::invalid(name, "coefficients must be finite", bad));
        }
    }
    if coeff(f, 0) != 0.0 {
        return Err(Error::invalid(nf, "f[0] must be 0 (f(0) = 0)", coeff(f, 0)));
    }
    let g0 = coeff(g, 0);
    if g0 == 0.0 {
        return Err(Error::invalid(
            ng,
            "g[0] must be nonzero (the input must act at x = 0)",
            g0,
        ));
    }
    Ok(g0)
}

/// Input check of the weights: `q >= 0`, `r > 0`, both finite, not `q = 0` with `f_1 = 0`; returns `f_1`.
#[inline(always)]
fn check_weights(f: &[f64], q: f64, r: f64, nq: &'static str, nr: &'static str) -> Result<f64> {
    if !q.is_finite() {
        return Err(Error::invalid(nq, "must be finite", q));
    }
    if q < 0.0 {
        return Err(Error::invalid(nq, "must be >= 0", q));
    }
    if !r.is_finite() {
        return Err(Error::invalid(nr, "must be finite", r));
    }
    if r <= 0.0 {
        return Err(Error::invalid(nr, "must be > 0", r));
    }
    let f1 = coeff(f, 1);
    if q == 0.0 && f1 == 0.0 {
        return Err(Error::invalid(
            nq,
            "q = 0 together with f[1] = 0 has no stabilising solution",
            q,
        ));
    }
    Ok(f1)
}

/// The series `f_1..f_K` and `g_0..g_{K-1}` copied into zero-padded stack arrays `[f, g]`.
#[inline(always)]
fn padded_series(f: &[f64], g: &[f64], degree: usize) -> [[f64; N_COEFF]; 2] {
    let mut fp = [0.0; N_COEFF];
    let mut gp = [0.0; N_COEFF];
    for k in 1..degree + 1 {
        fp[k] = coeff(f, k);
        gp[k - 1] = coeff(g, k - 1);
    }
    [fp, gp]
}

/// The degree-1 solution: `g_0`, `r`, the Riccati root `p_1` and the closed-loop pole `lambda`.
struct Linear {
    g0: f64,
    r: f64,
    p1: f64,
    lambda: f64,
}

/// Degree 2 of the HJB identity, the Riccati equation: its stabilising root `p_1` and the pole `lambda`.
#[inline(always)]
fn riccati(f1: f64, g0: f64, q: f64, r: f64, nq: &'static str) -> Result<Linear> {
    // p_1 = (r f_1 + sqrt(r^2 f_1^2 + q r g_0^2)) / g_0^2, written without cancellation for f_1 < 0:
    // p_1 = q r / (sqrt(...) - r f_1).
    let disc = (r * r * f1 * f1 + q * r * g0 * g0).sqrt();
    let p1 = if f1 >= 0.0 {
        (r * f1 + disc) / (g0 * g0)
    } else {
        q * r / (disc - r * f1)
    };
    // Closed-loop pole f_1 - g_0^2 p_1 / r = -sqrt(f_1^2 + q g_0^2 / r).
    let lambda = -disc / r;
    if lambda.is_nan() || lambda >= 0.0 || !p1.is_finite() {
        return Err(Error::invalid(
            nq,
            "no stabilising Riccati solution for these weights",
            q,
        ));
    }
    Ok(Linear { g0, r, p1, lambda })
}

/// The recursion over degrees `m + 1` (module docs): `p_1..p_K` and `w = g p` written into `p`, `w`
/// (zeroed).
#[inline(always)]
fn gradient_series(
    p: &mut [f64; N_COEFF],
    w: &mut [f64; N_COEFF],
    fs: &[f64],
    gs: &[f64],
    lin: &Linear,
    degree: usize,
) {
    let Linear { g0, r, p1, lambda } = *lin;
    p[1] = p1;
    w[1] = g0 * p1;
    for m in 2..degree + 1 {
        // Known part of w_m = sum_{i=1}^{m-1} g_{m-i} p_i (i = m would be g_0 p_m); the sums run
        // over i (and a) upward, as written.
        let w_known = p[1..m]
            .iter()
            .zip(gs[1..m].iter().rev())
            .fold(0.0, |s, (pi, gk)| s + gk * pi);
        // sum_{i=1}^{m-1} p_i f_{m+1-i}
        let pf = p[1..m]
            .iter()
            .zip(fs[2..m + 1].iter().rev())
            .fold(0.0, |s, (pi, fk)| s + pi * fk);
        // sum_{a=2}^{m-1} w_a w_{m+1-a}
        let ww = w[2..m]
            .iter()
            .zip(w[2..m].iter().rev())
            .fold(0.0, |s, (a, b)| s + a * b);
        let pm = (-pf + (2.0 * w[1] * w_known + ww) / (2.0 * r)) / lambda;
        p[m] = pm;
        w[m] = w_known + g0 * pm;
    }
}

/// The feedback coefficients `u_k = -w_k / r`, `k = 1..=K`, written into `u` (zeroed).
#[inline(always)]
fn feedback_series(u: &mut [f64; N_COEFF], w: &[f64; N_COEFF], r: f64, degree: usize) {
    for k in 1..degree + 1 {
        u[k] = -w[k] / r;
    }
}

/// Value of the polynomial with coefficients `c[0], c[1], ...` at `x` (Horner).
#[inline]
pub fn horner(c: &[f64], x: f64) -> f64 {
    c.iter().rev().fold(0.0, |acc, &ck| acc * x + ck)
}

/// Field names for errors: `[f, g, q, r, degree]`.
pub(crate) type Names = [&'static str; 5];

const NAMES_PLAIN: Names = ["f", "g", "q", "r", "degree"];

/// Writes the feedback coefficients `u_0..u_degree` (`u_0 = 0`) of the degree-`degree` law into
/// `out[..=degree]` (the rest of `out` is left as it is). `out` must hold at least `degree + 1` values.
/// See [`ScalarLaw::solve`] for the arguments and errors. Allocation-free; on error `out` is unchanged.
pub fn scalar_law(
    f: &[f64],
    g: &[f64],
    q: f64,
    r: f64,
    degree: usize,
    out: &mut [f64],
) -> Result<()> {
    let law = ScalarLaw::solve(f, g, q, r, degree)?;
    write_coefficients(law.feedback(), out)
}

/// Copies `coeffs` into the front of `out` (an error if `out` is too short, `out` then unchanged).
fn write_coefficients(coeffs: &[f64], out: &mut [f64]) -> Result<()> {
    let n = coeffs.len();
    if out.len() < n {
        return Err(Error::invalid(
            "out",
            "must hold degree + 1 coefficients",
            out.len() as f64,
        ));
    }
    out[..n].copy_from_slice(coeffs);
    Ok(())
}

/// Writes the value-function gradient coefficients `p_0..p_degree` (`p_0 = 0`) into `out[..=degree]`.
/// Same arguments and errors as [`scalar_law`].
pub fn value_gradient(
    f: &[f64],
    g: &[f64],
    q: f64,
    r: f64,
    degree: usize,
    out: &mut [f64],
) -> Result<()> {
    let law = ScalarLaw::solve(f, g, q, r, degree)?;
    write_coefficients(law.gradient(), out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn linear_system_gives_lqr_and_no_higher_terms() {
        // dx/dt = -x + 2 u, q = 3, r = 1: p1 = (-1 + sqrt(1 + 12)) / 4.
        let law = ScalarLaw::solve(&[0.0, -1.0], &[2.0], 3.0, 1.0, 5).unwrap_or_else(|e| {
            unreachable!("{e}");
        });
        let p1 = (-1.0 + 13f64.sqrt()) / 4.0;
        assert!((law.gradient()[1] - p1).abs() < 1e-15);
        assert!((law.feedback()[1] + 2.0 * p1).abs() < 1e-15);
        for k in 2..=5 {
            assert_eq!(law.feedback()[k], 0.0);
        }
    }

    #[test]
    fn hjb_residual_vanishes_to_the_solved_degree() {
        let f = [0.0, 0.7, -0.4, 0.3, 0.1];
        let g = [1.5, 0.2, -0.3];
        let (q, r) = (2.0, 0.5);
        let k = 4;
        let law = ScalarLaw::solve(&f, &g, q, r, k).unwrap_or_else(|e| unreachable!("{e}"));
        // Residual p f - (g p)^2/(2r) + q x^2/2 is O(x^{k+2}); check at small x.
        let res = |x: f64| {
            let p = horner(law.gradient(), x);
            let fx = horner(&f, x);
            let gx = horner(&g, x);
            p * fx - (gx * p).powi(2) / (2.0 * r) + q * x * x / 2.0
        };
        let r1 = res(1e-2).abs();
        let r2 = res(5e-3).abs();
        // Ratio ~ 2^(k+2) = 64.
        assert!(r1 / r2 > 40.0, "{r1} {r2}");
    }
}
