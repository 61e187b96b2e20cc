//! The problem of the multivariable Lukes method (Albrekht's power series) and its checks: the
//! polynomial vector field `f(x) + g(x) u` with the state cost `l(x)` and the input weight `R` (6)-(8), its
//! linear part `A = f_x(0)`, `B = g(0)`, and the conditions a solution needs (stabilisable, detectable,
//! `Q >= 0`, `R > 0`).

use super::basis::{degree_of, Exponents, MAX_DEGREE, MAX_INPUTS, MAX_STATES, MAX_TERM_DEGREE};
use super::riccati;
use crate::error::{Error, Result};
use nalgebra::DMatrix;

/// A sparse polynomial: terms `(exponents, coefficient)`; repeated exponents add up.
pub type Sparse = Vec<(Exponents, f64)>;

/// The state cost: `x^T Q x / 2`, or a polynomial `l(x)` without terms of degree 0 and 1.
#[derive(Debug, Clone, PartialEq)]
pub enum StateCost {
    /// Q, n x n row-major, symmetric positive semidefinite.
    Matrix(Vec<f64>),
    /// `l(x)`; its quadratic part `x^T Q x / 2` must have `Q` positive semidefinite.
    Polynomial(Sparse),
}

/// The optimal control problem of (6)-(8).
#[derive(Debug, Clone, PartialEq)]
pub struct Problem {
    /// Number of states n (`1..=6`).
    pub n: usize,
    /// Number of inputs m (`1..=3`).
    pub m: usize,
    /// `f_i(x)`, one sparse polynomial per state (length n), `f(0) = 0`.
    pub f: Vec<Sparse>,
    /// `g_ij(x)`, n x m row-major (entry `i * m + j`).
    pub g: Vec<Sparse>,
    /// State cost.
    pub q: StateCost,
    /// R, m x m row-major, symmetric positive definite.
    pub r: Vec<f64>,
}

/// Relative tolerance of the symmetry and definiteness checks.
pub(super) const SYM_TOL: f64 = 1e-10;

pub(super) fn check_terms(name: &'static str, p: &Sparse, n: usize) -> Result<()> {
    for (e, c) in p {
        if !c.is_finite() {
            return Err(Error::invalid(name, "coefficients must be finite", *c));
        }
        if e[n..].iter().any(|&a| a != 0) {
            return Err(Error::invalid(
                name,
                "exponent tuples must have one entry per state",
                f64::NAN,
            ));
        }
        let d = degree_of(e);
        if d > MAX_TERM_DEGREE {
            return Err(Error::invalid(
                name,
                "terms must have total degree <= 16",
                d as f64,
            ));
        }
    }
    Ok(())
}

/// Coefficient of the monomial `e` in a sparse polynomial.
pub(super) fn coefficient(p: &Sparse, e: &Exponents) -> f64 {
    p.iter().filter(|(x, _)| x == e).map(|(_, c)| c).sum()
}

pub(super) fn unit(i: usize) -> Exponents {
    let mut e = [0u8; MAX_STATES];
    e[i] = 1;
    e
}

pub(super) fn pair(i: usize, j: usize) -> Exponents {
    let mut e = unit(i);
    e[j] += 1;
    e
}

/// Symmetric matrix check, then symmetrised copy and its smallest/largest eigenvalue.
pub(super) fn symmetric(
    name: &'static str,
    v: &[f64],
    k: usize,
) -> Result<(DMatrix<f64>, f64, f64)> {
    if v.len() != k * k {
        return Err(Error::invalid(
            name,
            "must be a square matrix of the right size",
            v.len() as f64,
        ));
    }
    if let Some(&bad) = v.iter().find(|c| !c.is_finite()) {
        return Err(Error::invalid(name, "entries must be finite", bad));
    }
    let m = DMatrix::from_row_slice(k, k, v);
    let scale = m.abs().max();
    let asym = (&m - m.transpose()).abs().max();
    if asym > SYM_TOL * scale {
        return Err(Error::invalid(name, "must be symmetric", asym));
    }
    let m = (&m + m.transpose()) * 0.5;
    let eig = m.clone().symmetric_eigenvalues();
    let lo = eig.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = eig.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    Ok((m, lo, hi))
}

/// Input check of the sizes: `n`, `m` and `degree` within the limits, `f` n entries, `g` n x m.
pub(super) fn check_sizes(problem: &Problem, degree: usize) -> Result<()> {
    let Problem { n, m, f, g, .. } = problem;
    let (n, m) = (*n, *m);
    if !(1..=MAX_STATES).contains(&n) {
        return Err(Error::invalid(
            "f",
            "must have 1..=6 state equations",
            n as f64,
        ));
    }
    if !(1..=MAX_INPUTS).contains(&m) {
        return Err(Error::invalid(
            "g",
            "must have 1..=3 columns (inputs)",
            m as f64,
        ));
    }
    if !(1..=MAX_DEGREE).contains(&degree) {
        return Err(Error::invalid(
            "degree",
            "must be within 1..=7",
            degree as f64,
        ));
    }
    if f.len() != n {
        return Err(Error::invalid("f", "must have n entries", f.len() as f64));
    }
    if g.len() != n * m {
        return Err(Error::invalid("g", "must be n x m", g.len() as f64));
    }
    Ok(())
}

/// Input check of the terms of `f` and `g`, and `f(0) = 0` (the origin an equilibrium, eq. (6)).
pub(super) fn check_field(problem: &Problem) -> Result<()> {
    for fi in &problem.f {
        check_terms("f", fi, problem.n)?;
        let c0 = coefficient(fi, &[0; MAX_STATES]);
        if c0 != 0.0 {
            return Err(Error::invalid(
                "f",
                "f(0) must be 0 (the origin is an equilibrium)",
                c0,
            ));
        }
    }
    for gij in &problem.g {
        check_terms("g", gij, problem.n)?;
    }
    Ok(())
}

/// The monomials `(x_i x_j, c)`, `i <= j`, of `x^T M x / 2` for a symmetric n x n `M`.
pub(super) fn quadratic_form(mat: &DMatrix<f64>) -> impl Iterator<Item = (Exponents, f64)> + '_ {
    let n = mat.nrows();
    (0..n).flat_map(move |i| {
        (i..n).map(move |j| {
            let c = if i == j {
                0.5 * mat[(i, i)]
            } else {
                mat[(i, j)]
            };
            (pair(i, j), c)
        })
    })
}

/// The running cost `l(x)` of eq. (8) as a sparse polynomial (checked; `x^T Q x / 2` for a matrix).
pub(super) fn state_cost(q: &StateCost, n: usize) -> Result<Sparse> {
    match q {
        StateCost::Matrix(qm) => {
            let (qs, _, _) = symmetric("q", qm, n)?;
            Ok(quadratic_form(&qs).filter(|&(_, c)| c != 0.0).collect())
        }
        StateCost::Polynomial(lp) => {
            check_terms("q", lp, n)?;
            if lp.iter().any(|(e, c)| degree_of(e) < 2 && *c != 0.0) {
                return Err(Error::invalid(
                    "q",
                    "l(x) must have no terms of degree 0 or 1",
                    f64::NAN,
                ));
            }
            Ok(lp.clone())
        }
    }
}

/// `Q` from the quadratic part of `l` (`x^T Q x / 2 = sum_i Q_ii x_i^2 / 2 + sum_{i<j} Q_ij x_i x_j`),
/// checked positive semidefinite.
pub(super) fn cost_matrix(l: &Sparse, n: usize) -> Result<DMatrix<f64>> {
    let mut qv = vec![0.0; n * n];
    for i in 0..n {
        for j in i..n {
            let c = coefficient(l, &pair(i, j));
            let v = if i == j { 2.0 * c } else { c };
            qv[i * n + j] = v;
            qv[j * n + i] = v;
        }
    }
    let (qm, qlo, qhi) = symmetric("q", &qv, n)?;
    if qlo < -SYM_TOL * qhi.abs().max(f64::MIN_POSITIVE) {
        return Err(Error::invalid("q", "must be positive semidefinite", qlo));
    }
    Ok(qm)
}

/// `R`, checked symmetric positive definite.
pub(super) fn input_weight(r: &[f64], m: usize) -> Result<DMatrix<f64>> {
    let (rm, rlo, rhi) = symmetric("r", r, m)?;
    if rlo.is_nan() || rlo <= SYM_TOL * rhi {
        return Err(Error::invalid("r", "must be positive definite", rlo));
    }
    Ok(rm)
}

/// The linear part `A = f_x(0)`, `B = g(0)`.
pub(super) fn linear_part(problem: &Problem) -> (DMatrix<f64>, DMatrix<f64>) {
    let Problem { n, m, f, g, .. } = problem;
    let (n, m) = (*n, *m);
    let mut a = DMatrix::zeros(n, n);
    let mut b = DMatrix::zeros(n, m);
    for i in 0..n {
        for j in 0..n {
            a[(i, j)] = coefficient(&f[i], &unit(j));
        }
        for j in 0..m {
            b[(i, j)] = coefficient(&g[i * m + j], &[0; MAX_STATES]);
        }
    }
    (a, b)
}

/// The conditions of the Riccati solution: `(A, B)` stabilisable, `(Q, A)` detectable.
pub(super) fn check_linear_part(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    qm: &DMatrix<f64>,
) -> Result<()> {
    if !riccati::stabilisable(a, b) {
        return Err(Error::invalid(
            "f and g",
            "(A, B) = (df/dx(0), g(0)) is not stabilisable: no feedback stabilises the origin",
            f64::NAN,
        ));
    }
    if !riccati::detectable(a, qm) {
        return Err(Error::invalid(
            "q",
            "(Q, A) is not detectable: an unstable or marginal mode of df/dx(0) is not weighted",
            f64::NAN,
        ));
    }
    Ok(())
}
