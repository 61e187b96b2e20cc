//! Lukes' (1969) / Al'brekht's method for multivariable systems (paper §3, eqs. (6)-(12)): the
//! H2-optimal polynomial state feedback of an input-affine system with a polynomial running cost.
//!
//! System `dx/dt = f(x) + g(x) u` (`x` in R^n, `u` in R^m, `f(0) = 0`), cost
//! `J = int_0^inf (l(x) + u^T R u / 2) dt` with `l(x) = x^T Q x / 2 + l^(3)(x) + ...` (eq. (8) with
//! `N = 0` and `l` independent of `u`). The stationarity condition (12) gives `u = -R^-1 g(x)^T J_x^T`
//! and the HJB equation (9)-(11) becomes
//!
//! `J_x f - J_x g R^-1 g^T J_x^T / 2 + l = 0`.
//!
//! Expanding `J = J^[2] + J^[3] + ...` and `u = u^[1] + u^[2] + ...` in homogeneous parts:
//! - degree 2 is the Riccati equation for `J^[2] = x^T P x / 2` with `A = f_x(0)`, `B = g(0)`; `u^[1] = -K x`,
//!   `K = R^-1 B^T P` ([`riccati`]);
//! - degree `k >= 3` is linear in `J^[k]`: `J^[k]_x (A - B K) x = -[J_x (f + g u) + l + u^T R u / 2]^[k]`,
//!   the right-hand side evaluated with `J^[2..k-1]` and `u^[1..k-2]` only (the terms in `u^[k-1]`
//!   cancel because `J^[2]_x B + u^[1]^T R = 0`). The operator on the left maps homogeneous polynomials
//!   of degree k into themselves; its eigenvalues are sums of k eigenvalues of `A - B K`, all in the left
//!   half plane, so it is invertible and the equation is solved exactly (dense LU);
//! - then `u^[k-1] = -R^-1 [g^T J_x^T]^[k-1]`.
//!
//! The feedback of degree K needs `J` up to degree K + 1, `f` up to degree K, `g` up to degree K - 1
//! and `l` up to degree K + 1; higher terms are kept only for [`PolynomialLaw::hjb_residual`].
//! Limits: `n <= 6`, `m <= 3`, `K <= 7`, input terms of degree `<= 16`. Solving allocates;
//! evaluating a [`PolynomialLaw`] does not.

pub mod basis;
mod law;
pub mod riccati;

pub use basis::{Basis, Exponents, MAX_DEGREE, MAX_INPUTS, MAX_STATES, MAX_TERM_DEGREE};
pub use law::{eval_polynomial, PolynomialLaw};

use crate::error::{Error, Result};
use basis::{degree_of, derivative, mul_add_degree};
use law::MatrixTerm;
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
const SYM_TOL: f64 = 1e-10;

fn check_terms(name: &'static str, p: &Sparse, n: usize) -> Result<()> {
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
fn coefficient(p: &Sparse, e: &Exponents) -> f64 {
    p.iter().filter(|(x, _)| x == e).map(|(_, c)| c).sum()
}

fn unit(i: usize) -> Exponents {
    let mut e = [0u8; MAX_STATES];
    e[i] = 1;
    e
}

fn pair(i: usize, j: usize) -> Exponents {
    let mut e = unit(i);
    e[j] += 1;
    e
}

/// Symmetric matrix check, then symmetrised copy and its smallest/largest eigenvalue.
fn symmetric(name: &'static str, v: &[f64], k: usize) -> Result<(DMatrix<f64>, f64, f64)> {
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

/// Dense copy (over `basis`) of a sparse polynomial, truncated to the basis degree.
fn dense(basis: &Basis, p: &Sparse) -> Vec<f64> {
    let mut d = vec![0.0; basis.len()];
    for (e, c) in p {
        if let Some(i) = basis.index(e) {
            d[i] += c;
        }
    }
    d
}

/// Solves the problem for the feedback of degree `degree` (`1..=MAX_DEGREE`).
///
/// Errors ([`Error::InvalidInput`], naming the argument): sizes or limits (`f`, `g`, `q`, `r`,
/// `degree`); non-finite coefficients; `f(0) != 0` (`f`); `l` with terms of degree 0 or 1 (`q`); `Q`
/// asymmetric or not positive semidefinite (`q`); `R` asymmetric or not positive definite (`r`);
/// `(A, B)` not stabilisable (`f and g`); `(Q, A)` not detectable (`q`). A numerical failure of valid
/// input is [`Error::Solver`].
pub fn solve(problem: &Problem, degree: usize) -> Result<PolynomialLaw> {
    let Problem { n, m, f, g, q, r } = problem;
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
    for fi in f {
        check_terms("f", fi, n)?;
        let c0 = coefficient(fi, &[0; MAX_STATES]);
        if c0 != 0.0 {
            return Err(Error::invalid(
                "f",
                "f(0) must be 0 (the origin is an equilibrium)",
                c0,
            ));
        }
    }
    for gij in g {
        check_terms("g", gij, n)?;
    }
    let l: Sparse = match q {
        StateCost::Matrix(qm) => {
            let (qs, _, _) = symmetric("q", qm, n)?;
            let mut l = Vec::new();
            for i in 0..n {
                for j in i..n {
                    let c = if i == j { 0.5 * qs[(i, i)] } else { qs[(i, j)] };
                    if c != 0.0 {
                        l.push((pair(i, j), c));
                    }
                }
            }
            l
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
            lp.clone()
        }
    };
    // Q from the quadratic part of l: x^T Q x / 2 = sum_i Q_ii x_i^2 / 2 + sum_{i<j} Q_ij x_i x_j.
    let mut qv = vec![0.0; n * n];
    for i in 0..n {
        for j in i..n {
            let c = coefficient(&l, &pair(i, j));
            let v = if i == j { 2.0 * c } else { c };
            qv[i * n + j] = v;
            qv[j * n + i] = v;
        }
    }
    let (qm, qlo, qhi) = symmetric("q", &qv, n)?;
    if qlo < -SYM_TOL * qhi.abs().max(f64::MIN_POSITIVE) {
        return Err(Error::invalid("q", "must be positive semidefinite", qlo));
    }
    let (rm, rlo, rhi) = symmetric("r", r, m)?;
    if rlo.is_nan() || rlo <= SYM_TOL * rhi {
        return Err(Error::invalid("r", "must be positive definite", rlo));
    }

    // The truncated problem over the basis of degree <= K + 1.
    let top = degree + 1;
    let basis = Basis::new(n, top);
    let fd: Vec<Vec<f64>> = f.iter().map(|p| dense(&basis, p)).collect();
    let gd: Vec<Vec<f64>> = g.iter().map(|p| dense(&basis, p)).collect();
    let ld = dense(&basis, &l);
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
    if !riccati::stabilisable(&a, &b) {
        return Err(Error::invalid(
            "f and g",
            "(A, B) = (df/dx(0), g(0)) is not stabilisable: no feedback stabilises the origin",
            f64::NAN,
        ));
    }
    if !riccati::detectable(&a, &qm) {
        return Err(Error::invalid(
            "q",
            "(Q, A) is not detectable: an unstable or marginal mode of df/dx(0) is not weighted",
            f64::NAN,
        ));
    }
    let p = riccati::care(&a, &b, &qm, &rm)?;
    let r_inv = rm.clone().try_inverse().ok_or(Error::Solver {
        reason: "R is singular",
    })?;
    let k = &r_inv * b.transpose() * &p;
    let ac = &a - &b * &k;

    // J^[2] and u^[1].
    let mut jv = vec![0.0; basis.len()];
    for i in 0..n {
        for j in i..n {
            let c = if i == j { 0.5 * p[(i, i)] } else { p[(i, j)] };
            if let Some(ix) = basis.index(&pair(i, j)) {
                jv[ix] = c;
            }
        }
    }
    let mut u: Vec<Vec<f64>> = vec![vec![0.0; basis.len()]; m];
    for (j, uj) in u.iter_mut().enumerate() {
        for i in 0..n {
            if let Some(ix) = basis.index(&unit(i)) {
                uj[ix] = -k[(j, i)];
            }
        }
    }

    for kdeg in 3..=top {
        // h = f + g u up to degree k - 1 (u known up to degree k - 2).
        let mut h = fd.clone();
        for i in 0..n {
            for j in 0..m {
                for d in 1..kdeg {
                    mul_add_degree(&basis, &gd[i * m + j], &u[j], d, 1.0, &mut h[i]);
                }
            }
        }
        // Right-hand side: the degree-k part of J_x h + l + u^T R u / 2.
        let mut res = ld.clone();
        for (i, hi) in h.iter().enumerate() {
            let jx = derivative(&basis, &jv, i);
            mul_add_degree(&basis, &jx, hi, kdeg, 1.0, &mut res);
        }
        for j in 0..m {
            for jj in 0..m {
                mul_add_degree(&basis, &u[j], &u[jj], kdeg, 0.5 * rm[(j, jj)], &mut res);
            }
        }
        let range = basis.degree_range(kdeg);
        let nk = range.len();
        let off = range.start;
        // The operator J -> J_x (A - B K) x on homogeneous polynomials of degree k.
        let mut op = DMatrix::<f64>::zeros(nk, nk);
        for col in 0..nk {
            let beta = *basis.exponents(off + col);
            for i in 0..n {
                if beta[i] == 0 {
                    continue;
                }
                for jv_ in 0..n {
                    let c = beta[i] as f64 * ac[(i, jv_)];
                    if c == 0.0 {
                        continue;
                    }
                    let mut e = beta;
                    e[i] -= 1;
                    e[jv_] += 1;
                    if let Some(row) = basis.index(&e) {
                        op[(row - off, col)] += c;
                    }
                }
            }
        }
        let rhs = DMatrix::from_iterator(nk, 1, res[range.clone()].iter().map(|v| -v));
        let sol = op.lu().solve(&rhs).ok_or(Error::Solver {
            reason: "Lukes recursion: singular operator (closed loop not asymptotically stable)",
        })?;
        jv[range.clone()].copy_from_slice(sol.as_slice());
        // u^[k-1] = -R^-1 [g^T J_x^T]^[k-1].
        let jx: Vec<Vec<f64>> = (0..n).map(|i| derivative(&basis, &jv, i)).collect();
        let mut w = vec![vec![0.0; basis.len()]; m];
        for (j, wj) in w.iter_mut().enumerate() {
            for (i, jxi) in jx.iter().enumerate() {
                mul_add_degree(&basis, &gd[i * m + j], jxi, kdeg - 1, 1.0, wj);
            }
        }
        for ix in basis.degree_range(kdeg - 1) {
            for (j, uj) in u.iter_mut().enumerate() {
                uj[ix] = -(0..m).map(|jj| r_inv[(j, jj)] * w[jj][ix]).sum::<f64>();
            }
        }
    }

    let u_range = basis.degree_range(1).start..basis.degree_range(degree).end;
    let v_range = basis.degree_range(2).start..basis.degree_range(top).end;
    let u_exps = basis.all_exponents()[u_range.clone()].to_vec();
    let mut u_coeffs = Vec::with_capacity(u_exps.len() * m);
    for ix in u_range {
        for uj in &u {
            u_coeffs.push(uj[ix]);
        }
    }
    let v_exps = basis.all_exponents()[v_range.clone()].to_vec();
    let v_coeffs = jv[v_range].to_vec();
    if u_coeffs.iter().chain(&v_coeffs).any(|c| !c.is_finite()) {
        return Err(Error::Solver {
            reason: "Lukes recursion overflowed: rescale the problem",
        });
    }
    let matrix_terms = |polys: &[Sparse], cols: usize| -> Vec<MatrixTerm> {
        let mut out = Vec::new();
        for (ix, p) in polys.iter().enumerate() {
            for &(exps, coeff) in p {
                if coeff != 0.0 {
                    out.push(MatrixTerm {
                        row: (ix / cols) as u8,
                        col: (ix % cols) as u8,
                        exps,
                        coeff,
                    });
                }
            }
        }
        out
    };
    let f_terms = matrix_terms(f, 1);
    let g_terms = matrix_terms(g, m);
    let term_top = f_terms
        .iter()
        .chain(&g_terms)
        .map(|t| degree_of(&t.exps))
        .chain(l.iter().map(|(e, _)| degree_of(e)))
        .fold(top, usize::max);
    let row_major = |x: &DMatrix<f64>| -> Vec<f64> { x.transpose().as_slice().to_vec() };
    Ok(PolynomialLaw {
        n,
        m,
        degree,
        u_exps,
        u_coeffs,
        v_exps,
        v_coeffs,
        gain: row_major(&k),
        riccati: row_major(&p),
        f_terms,
        g_terms,
        l_terms: l.into_iter().filter(|(_, c)| *c != 0.0).collect(),
        r_inv: row_major(&r_inv),
        top: term_top,
    })
}
