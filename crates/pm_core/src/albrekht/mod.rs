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
mod problem;
pub mod riccati;
mod series;

pub use basis::{Basis, Exponents, MAX_DEGREE, MAX_INPUTS, MAX_STATES, MAX_TERM_DEGREE};
pub use law::{eval_polynomial, PolynomialLaw};
pub use problem::{Problem, Sparse, StateCost};

use crate::error::{Error, Result};
use basis::degree_of;
use law::MatrixTerm;
use nalgebra::DMatrix;
use problem::{
    check_field, check_linear_part, check_sizes, cost_matrix, input_weight, linear_part, state_cost,
};
use series::{quadratic_solution, Quadratic, Series};

/// Solves the problem for the feedback of degree `degree` (`1..=MAX_DEGREE`).
///
/// Errors ([`Error::InvalidInput`], naming the argument): sizes or limits (`f`, `g`, `q`, `r`,
/// `degree`); non-finite coefficients; `f(0) != 0` (`f`); `l` with terms of degree 0 or 1 (`q`); `Q`
/// asymmetric or not positive semidefinite (`q`); `R` asymmetric or not positive definite (`r`);
/// `(A, B)` not stabilisable (`f and g`); `(Q, A)` not detectable (`q`). A numerical failure of valid
/// input is [`Error::Solver`].
pub fn solve(problem: &Problem, degree: usize) -> Result<PolynomialLaw> {
    check_sizes(problem, degree)?;
    check_field(problem)?;
    let l = state_cost(&problem.q, problem.n)?;
    let qm = cost_matrix(&l, problem.n)?;
    let rm = input_weight(&problem.r, problem.m)?;
    let (a, b) = linear_part(problem);
    check_linear_part(&a, &b, &qm)?;
    let quad = quadratic_solution(&a, &b, &qm, rm)?;
    let mut series = Series::new(problem, &l, &quad, degree + 1);
    for kdeg in 3..=degree + 1 {
        series.solve_degree(&quad, kdeg)?;
    }
    assemble(problem, degree, l, &series, &quad)
}

/// The entries of a matrix of sparse polynomials (row-major, `cols` columns) as [`MatrixTerm`]s.
fn matrix_terms(polys: &[Sparse], cols: usize) -> Vec<MatrixTerm> {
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
}

/// A matrix as a row-major vector.
fn row_major(x: &DMatrix<f64>) -> Vec<f64> {
    x.transpose().as_slice().to_vec()
}

/// The [`PolynomialLaw`]: `u^[1..K]`, `J^[2..K+1]`, the linear part and the problem's terms (kept for
/// [`PolynomialLaw::hjb_residual`]); an error if the recursion overflowed.
fn assemble(
    problem: &Problem,
    degree: usize,
    l: Sparse,
    series: &Series,
    quad: &Quadratic,
) -> Result<PolynomialLaw> {
    let (basis, top) = (&series.basis, degree + 1);
    let u_range = basis.degree_range(1).start..basis.degree_range(degree).end;
    let v_range = basis.degree_range(2).start..basis.degree_range(top).end;
    let u_exps = basis.all_exponents()[u_range.clone()].to_vec();
    let mut u_coeffs = Vec::with_capacity(u_exps.len() * series.m);
    for ix in u_range {
        for uj in &series.u {
            u_coeffs.push(uj[ix]);
        }
    }
    let v_exps = basis.all_exponents()[v_range.clone()].to_vec();
    let v_coeffs = series.jv[v_range].to_vec();
    if u_coeffs.iter().chain(&v_coeffs).any(|c| !c.is_finite()) {
        return Err(Error::Solver {
            reason: "Lukes recursion overflowed: rescale the problem",
        });
    }
    let f_terms = matrix_terms(&problem.f, 1);
    let g_terms = matrix_terms(&problem.g, problem.m);
    let term_top = f_terms
        .iter()
        .chain(&g_terms)
        .map(|t| degree_of(&t.exps))
        .chain(l.iter().map(|(e, _)| degree_of(e)))
        .fold(top, usize::max);
    Ok(PolynomialLaw {
        n: problem.n,
        m: problem.m,
        degree,
        u_exps,
        u_coeffs,
        v_exps,
        v_coeffs,
        gain: row_major(&quad.k),
        riccati: row_major(&quad.p),
        f_terms,
        g_terms,
        l_terms: l.into_iter().filter(|(_, c)| *c != 0.0).collect(),
        r_inv: row_major(&quad.r_inv),
        top: term_top,
    })
}
