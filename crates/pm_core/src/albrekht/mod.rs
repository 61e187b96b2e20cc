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

/// Input check of the sizes: `n`, `m` and `degree` within the limits, `f` n entries, `g` n x m.
fn check_sizes(problem: &Problem, degree: usize) -> Result<()> {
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
fn check_field(problem: &Problem) -> Result<()> {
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
fn quadratic_form(mat: &DMatrix<f64>) -> impl Iterator<Item = (Exponents, f64)> + '_ {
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
fn state_cost(q: &StateCost, n: usize) -> Result<Sparse> {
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
fn cost_matrix(l: &Sparse, n: usize) -> Result<DMatrix<f64>> {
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
fn input_weight(r: &[f64], m: usize) -> Result<DMatrix<f64>> {
    let (rm, rlo, rhi) = symmetric("r", r, m)?;
    if rlo.is_nan() || rlo <= SYM_TOL * rhi {
        return Err(Error::invalid("r", "must be positive definite", rlo));
    }
    Ok(rm)
}

/// The linear part `A = f_x(0)`, `B = g(0)`.
fn linear_part(problem: &Problem) -> (DMatrix<f64>, DMatrix<f64>) {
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
fn check_linear_part(a: &DMatrix<f64>, b: &DMatrix<f64>, qm: &DMatrix<f64>) -> Result<()> {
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

/// Degree 2 of the HJB equation: the Riccati solution `P`, the gain `K = R^-1 B^T P` and `A - B K`.
struct Quadratic {
    r: DMatrix<f64>,
    r_inv: DMatrix<f64>,
    p: DMatrix<f64>,
    k: DMatrix<f64>,
    ac: DMatrix<f64>,
}

/// Solves degree 2: the Riccati equation ([`riccati::care`]), `R^-1`, `K` and the closed loop.
fn quadratic_solution(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    qm: &DMatrix<f64>,
    rm: DMatrix<f64>,
) -> Result<Quadratic> {
    let p = riccati::care(a, b, qm, &rm)?;
    let r_inv = rm.clone().try_inverse().ok_or(Error::Solver {
        reason: "R is singular",
    })?;
    let k = &r_inv * b.transpose() * &p;
    let ac = a - b * &k;
    Ok(Quadratic {
        r: rm,
        r_inv,
        p,
        k,
        ac,
    })
}

/// The truncated problem over the basis of degree <= K + 1 (dense `f`, `g`, `l`) and the series of
/// `J` and `u` (one dense polynomial per input) solved degree by degree.
struct Series {
    basis: Basis,
    n: usize,
    m: usize,
    fd: Vec<Vec<f64>>,
    gd: Vec<Vec<f64>>,
    ld: Vec<f64>,
    jv: Vec<f64>,
    u: Vec<Vec<f64>>,
}

impl Series {
    /// The truncated problem up to degree `top`, with the initial terms `J^[2] = x^T P x / 2` and
    /// `u^[1] = -K x`.
    fn new(problem: &Problem, l: &Sparse, quad: &Quadratic, top: usize) -> Self {
        let (n, m) = (problem.n, problem.m);
        let basis = Basis::new(n, top);
        let fd = problem.f.iter().map(|p| dense(&basis, p)).collect();
        let gd = problem.g.iter().map(|p| dense(&basis, p)).collect();
        let ld = dense(&basis, l);
        let jv = quadratic_value(&basis, &quad.p);
        let u = linear_feedback(&basis, &quad.k);
        Series {
            basis,
            n,
            m,
            fd,
            gd,
            ld,
            jv,
            u,
        }
    }

    /// Degree k of the HJB equation: `J^[k]` from the homological equation, then `u^[k-1]`.
    fn solve_degree(&mut self, quad: &Quadratic, kdeg: usize) -> Result<()> {
        let h = self.closed_loop_field(kdeg);
        let res = self.hjb_terms(&h, &quad.r, kdeg);
        let range = self.basis.degree_range(kdeg);
        let op = homological_operator(&self.basis, &quad.ac, kdeg);
        let rhs = DMatrix::from_iterator(range.len(), 1, res[range.clone()].iter().map(|v| -v));
        let sol = op.lu().solve(&rhs).ok_or(Error::Solver {
            reason: "Lukes recursion: singular operator (closed loop not asymptotically stable)",
        })?;
        self.jv[range].copy_from_slice(sol.as_slice());
        self.update_feedback(&quad.r_inv, kdeg - 1);
        Ok(())
    }

    /// `h = f + g u` up to degree k - 1 (u known up to degree k - 2).
    fn closed_loop_field(&self, kdeg: usize) -> Vec<Vec<f64>> {
        let m = self.m;
        let mut h = self.fd.clone();
        for (i, hi) in h.iter_mut().enumerate() {
            for (j, uj) in self.u.iter().enumerate() {
                for d in 1..kdeg {
                    mul_add_degree(&self.basis, &self.gd[i * m + j], uj, d, 1.0, hi);
                }
            }
        }
        h
    }

    /// The known part of the HJB equation at degree k: `[J_x h + l + u^T R u / 2]^[k]`.
    fn hjb_terms(&self, h: &[Vec<f64>], r: &DMatrix<f64>, kdeg: usize) -> Vec<f64> {
        let basis = &self.basis;
        let mut res = self.ld.clone();
        for (i, hi) in h.iter().enumerate() {
            let jx = derivative(basis, &self.jv, i);
            mul_add_degree(basis, &jx, hi, kdeg, 1.0, &mut res);
        }
        for j in 0..self.m {
            for jj in 0..self.m {
                mul_add_degree(
                    basis,
                    &self.u[j],
                    &self.u[jj],
                    kdeg,
                    0.5 * r[(j, jj)],
                    &mut res,
                );
            }
        }
        res
    }

    /// Eq. (12) at degree d: `u^[d] = -R^-1 [g^T J_x^T]^[d]`.
    fn update_feedback(&mut self, r_inv: &DMatrix<f64>, d: usize) {
        let (basis, m) = (&self.basis, self.m);
        let jx: Vec<Vec<f64>> = (0..self.n)
            .map(|i| derivative(basis, &self.jv, i))
            .collect();
        let mut w = vec![vec![0.0; basis.len()]; m];
        for (j, wj) in w.iter_mut().enumerate() {
            for (i, jxi) in jx.iter().enumerate() {
                mul_add_degree(basis, &self.gd[i * m + j], jxi, d, 1.0, wj);
            }
        }
        for ix in basis.degree_range(d) {
            for (j, uj) in self.u.iter_mut().enumerate() {
                uj[ix] = -(0..m).map(|jj| r_inv[(j, jj)] * w[jj][ix]).sum::<f64>();
            }
        }
    }
}

/// `J^[2] = x^T P x / 2` as dense coefficients over `basis`.
fn quadratic_value(basis: &Basis, p: &DMatrix<f64>) -> Vec<f64> {
    let mut jv = vec![0.0; basis.len()];
    for (e, c) in quadratic_form(p) {
        if let Some(ix) = basis.index(&e) {
            jv[ix] = c;
        }
    }
    jv
}

/// `u^[1] = -K x` as dense coefficients over `basis`, one polynomial per input (`K` m x n).
fn linear_feedback(basis: &Basis, k: &DMatrix<f64>) -> Vec<Vec<f64>> {
    let (m, n) = k.shape();
    let mut u: Vec<Vec<f64>> = vec![vec![0.0; basis.len()]; m];
    for (j, uj) in u.iter_mut().enumerate() {
        for i in 0..n {
            if let Some(ix) = basis.index(&unit(i)) {
                uj[ix] = -k[(j, i)];
            }
        }
    }
    u
}

/// The homological operator `J -> J_x (A - B K) x` on the homogeneous polynomials of degree k.
fn homological_operator(basis: &Basis, ac: &DMatrix<f64>, kdeg: usize) -> DMatrix<f64> {
    let n = ac.nrows();
    let range = basis.degree_range(kdeg);
    let nk = range.len();
    let off = range.start;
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
    op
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
