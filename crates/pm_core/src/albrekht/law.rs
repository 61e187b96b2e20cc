//! The solved law of Lukes' method and its allocation-free evaluation: the feedback `u(x)`, the value
//! function `J(x)` (paper eq. (7)), its gradient `J_x(x)` and the residual of the HJB equation (9)-(11).

use super::basis::{Exponents, MAX_INPUTS, MAX_STATES, MAX_TERM_DEGREE};
use crate::error::{finite, Error, Result};

/// Highest power a power table holds.
const MAX_POW: usize = MAX_TERM_DEGREE;

/// A term of a polynomial matrix: `coeff x^exponents` at entry (`row`, `col`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct MatrixTerm {
    pub row: u8,
    pub col: u8,
    pub exps: Exponents,
    pub coeff: f64,
}

/// The powers `x_i^0..x_i^top` of every state.
type Powers = [[f64; MAX_POW + 1]; MAX_STATES];

#[inline]
fn powers(x: &[f64], top: usize) -> Powers {
    let mut p = [[0.0; MAX_POW + 1]; MAX_STATES];
    for (pi, &xi) in p.iter_mut().zip(x) {
        pi[0] = 1.0;
        for k in 1..=top.min(MAX_POW) {
            pi[k] = pi[k - 1] * xi;
        }
    }
    p
}

#[inline(always)]
fn monomial(p: &Powers, e: &Exponents, n: usize) -> f64 {
    let mut v = 1.0;
    for i in 0..n {
        v *= p[i][e[i] as usize];
    }
    v
}

/// `out[j] = sum_i coeffs[i * m + j] x^exps[i]` for a polynomial map with `m` outputs, given the power
/// table of `x`. No allocation.
#[inline]
fn eval_with(p: &Powers, n: usize, exps: &[Exponents], coeffs: &[f64], out: &mut [f64]) {
    let m = out.len();
    out.iter_mut().for_each(|o| *o = 0.0);
    for (e, c) in exps.iter().zip(coeffs.chunks_exact(m)) {
        let mono = monomial(p, e, n);
        for (o, &cj) in out.iter_mut().zip(c) {
            *o += cj * mono;
        }
    }
}

/// Evaluates the polynomial map `x -> sum_i coeffs[i, :] x^exps[i]` (`coeffs` row-major, one row of
/// `out.len()` outputs per monomial, exponents of total degree `<= top`) at `x`. Allocation-free; the
/// caller checks the lengths.
#[inline]
pub fn eval_polynomial(x: &[f64], top: usize, exps: &[Exponents], coeffs: &[f64], out: &mut [f64]) {
    let p = powers(x, top);
    eval_with(&p, x.len(), exps, coeffs, out);
}

/// The H2-optimal polynomial feedback of degree K from Lukes' method, with the value function of degree
/// K + 1 and the problem it solves (for the HJB residual).
///
/// Basis: the feedback is `u_j(x) = sum_i c[i][j] x^a_i` over the monomials `a_i` of degree `1..=K` in
/// graded lexicographic order ([`super::basis`]); the value function `J(x) = sum_i v[i] x^b_i` over the
/// monomials of degree `2..=K+1`.
#[derive(Debug, Clone, PartialEq)]
pub struct PolynomialLaw {
    pub(crate) n: usize,
    pub(crate) m: usize,
    pub(crate) degree: usize,
    pub(crate) u_exps: Vec<Exponents>,
    pub(crate) u_coeffs: Vec<f64>,
    pub(crate) v_exps: Vec<Exponents>,
    pub(crate) v_coeffs: Vec<f64>,
    pub(crate) gain: Vec<f64>,
    pub(crate) riccati: Vec<f64>,
    pub(crate) f_terms: Vec<MatrixTerm>,
    pub(crate) g_terms: Vec<MatrixTerm>,
    pub(crate) l_terms: Vec<(Exponents, f64)>,
    pub(crate) r_inv: Vec<f64>,
    pub(crate) top: usize,
}

impl PolynomialLaw {
    /// Number of states n.
    pub fn states(&self) -> usize {
        self.n
    }

    /// Number of inputs m.
    pub fn inputs(&self) -> usize {
        self.m
    }

    /// Degree K of the feedback.
    pub fn degree(&self) -> usize {
        self.degree
    }

    /// The LQR gain K (m x n, row-major) of the degree-1 part `u = -K x`.
    pub fn gain(&self) -> &[f64] {
        &self.gain
    }

    /// The stabilising Riccati solution P (n x n, row-major): the quadratic part of `J` is `x^T P x / 2`.
    pub fn riccati(&self) -> &[f64] {
        &self.riccati
    }

    /// Exponents of the feedback basis (degrees `1..=K`, graded lexicographic).
    pub fn feedback_exponents(&self) -> &[Exponents] {
        &self.u_exps
    }

    /// Feedback coefficients, row-major (one row of m inputs per monomial of
    /// [`PolynomialLaw::feedback_exponents`]).
    pub fn feedback_coefficients(&self) -> &[f64] {
        &self.u_coeffs
    }

    /// Exponents of the value-function basis (degrees `2..=K+1`, graded lexicographic).
    pub fn value_exponents(&self) -> &[Exponents] {
        &self.v_exps
    }

    /// Value-function coefficients, one per monomial of [`PolynomialLaw::value_exponents`].
    pub fn value_coefficients(&self) -> &[f64] {
        &self.v_coeffs
    }

    fn check_x(&self, x: &[f64]) -> Result<()> {
        if x.len() != self.n {
            return Err(Error::invalid(
                "x",
                "must have one entry per state",
                x.len() as f64,
            ));
        }
        for &xi in x {
            finite("x", xi)?;
        }
        Ok(())
    }

    /// The feedback `u(x)` into `u` (length m). Allocation-free, bounded work; on error (`x` not of
    /// length n or not finite, `u` not of length m) `u` is unchanged.
    #[inline]
    pub fn eval(&self, x: &[f64], u: &mut [f64]) -> Result<()> {
        self.check_x(x)?;
        if u.len() != self.m {
            return Err(Error::invalid(
                "u",
                "must have one entry per input",
                u.len() as f64,
            ));
        }
        eval_polynomial(x, self.degree, &self.u_exps, &self.u_coeffs, u);
        Ok(())
    }

    /// The value function `J(x)` of degree K + 1. Allocation-free.
    pub fn value(&self, x: &[f64]) -> Result<f64> {
        self.check_x(x)?;
        let mut v = [0.0];
        eval_polynomial(x, self.degree + 1, &self.v_exps, &self.v_coeffs, &mut v);
        Ok(v[0])
    }

    /// The gradient `J_x(x)` into `out` (length n). Allocation-free.
    pub fn gradient(&self, x: &[f64], out: &mut [f64]) -> Result<()> {
        self.check_x(x)?;
        if out.len() != self.n {
            return Err(Error::invalid(
                "out",
                "must have one entry per state",
                out.len() as f64,
            ));
        }
        let p = powers(x, self.degree + 1);
        self.gradient_with(&p, out);
        Ok(())
    }

    fn gradient_with(&self, p: &Powers, out: &mut [f64]) {
        let n = self.n;
        out.iter_mut().for_each(|o| *o = 0.0);
        for (e, &c) in self.v_exps.iter().zip(&self.v_coeffs) {
            for (v, o) in out.iter_mut().enumerate() {
                if e[v] == 0 {
                    continue;
                }
                let mut d = *e;
                d[v] -= 1;
                *o += c * e[v] as f64 * monomial(p, &d, n);
            }
        }
    }

    /// The residual of the HJB equation (9) for the computed value function `J` at `x`:
    /// `min_u H = J_x f(x) - J_x g(x) R^-1 g(x)^T J_x^T / 2 + l(x)`, with the full (untruncated) `f`,
    /// `g` and `l` of the problem. It is `O(|x|^(K+2))` at the origin. Allocation-free.
    pub fn hjb_residual(&self, x: &[f64]) -> Result<f64> {
        self.check_x(x)?;
        let (n, m) = (self.n, self.m);
        let p = powers(x, self.top);
        let mut jx = [0.0; MAX_STATES];
        self.gradient_with(&p, &mut jx[..n]);
        let mut fx = [0.0; MAX_STATES];
        for t in &self.f_terms {
            fx[t.row as usize] += t.coeff * monomial(&p, &t.exps, n);
        }
        // w = g^T J_x^T (m).
        let mut w = [0.0; MAX_INPUTS];
        for t in &self.g_terms {
            w[t.col as usize] += t.coeff * monomial(&p, &t.exps, n) * jx[t.row as usize];
        }
        let mut l = 0.0;
        for (e, c) in &self.l_terms {
            l += c * monomial(&p, e, n);
        }
        let jf: f64 = jx[..n].iter().zip(&fx[..n]).map(|(a, b)| a * b).sum();
        let mut wrw = 0.0;
        for j in 0..m {
            for k in 0..m {
                wrw += w[j] * self.r_inv[j * m + k] * w[k];
            }
        }
        Ok(jf - 0.5 * wrw + l)
    }
}
