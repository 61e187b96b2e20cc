//! The solution of the multivariable Lukes method degree by degree (9)-(12): the Riccati solution as the
//! quadratic part, then for each degree k the homological equation of the value function's terms of
//! degree k and the feedback's terms of degree k - 1, on a dense basis of monomials.

use super::basis::{derivative, mul_add_degree, Basis};
use super::problem::{quadratic_form, unit, Problem, Sparse};
use super::riccati;
use crate::error::{Error, Result};
use nalgebra::DMatrix;

/// Dense copy (over `basis`) of a sparse polynomial, truncated to the basis degree.
pub(super) fn dense(basis: &Basis, p: &Sparse) -> Vec<f64> {
    let mut d = vec![0.0; basis.len()];
    for (e, c) in p {
        if let Some(i) = basis.index(e) {
            d[i] += c;
        }
    }
    d
}

/// Degree 2 of the HJB equation: the Riccati solution `P`, the gain `K = R^-1 B^T P` and `A - B K`.
pub(super) struct Quadratic {
    pub(super) r: DMatrix<f64>,
    pub(super) r_inv: DMatrix<f64>,
    pub(super) p: DMatrix<f64>,
    pub(super) k: DMatrix<f64>,
    pub(super) ac: DMatrix<f64>,
}

/// Solves degree 2: the Riccati equation ([`riccati::care`]), `R^-1`, `K` and the closed loop.
pub(super) fn quadratic_solution(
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
pub(super) struct Series {
    pub(super) basis: Basis,
    pub(super) n: usize,
    pub(super) m: usize,
    pub(super) fd: Vec<Vec<f64>>,
    pub(super) gd: Vec<Vec<f64>>,
    pub(super) ld: Vec<f64>,
    pub(super) jv: Vec<f64>,
    pub(super) u: Vec<Vec<f64>>,
}

impl Series {
    /// The truncated problem up to degree `top`, with the initial terms `J^[2] = x^T P x / 2` and
    /// `u^[1] = -K x`.
    pub(super) fn new(problem: &Problem, l: &Sparse, quad: &Quadratic, top: usize) -> Self {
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
    pub(super) fn solve_degree(&mut self, quad: &Quadratic, kdeg: usize) -> Result<()> {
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
    pub(super) fn closed_loop_field(&self, kdeg: usize) -> Vec<Vec<f64>> {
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
    pub(super) fn hjb_terms(&self, h: &[Vec<f64>], r: &DMatrix<f64>, kdeg: usize) -> Vec<f64> {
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
    pub(super) fn update_feedback(&mut self, r_inv: &DMatrix<f64>, d: usize) {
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
pub(super) fn quadratic_value(basis: &Basis, p: &DMatrix<f64>) -> Vec<f64> {
    let mut jv = vec![0.0; basis.len()];
    for (e, c) in quadratic_form(p) {
        if let Some(ix) = basis.index(&e) {
            jv[ix] = c;
        }
    }
    jv
}

/// `u^[1] = -K x` as dense coefficients over `basis`, one polynomial per input (`K` m x n).
pub(super) fn linear_feedback(basis: &Basis, k: &DMatrix<f64>) -> Vec<Vec<f64>> {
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
pub(super) fn homological_operator(basis: &Basis, ac: &DMatrix<f64>, kdeg: usize) -> DMatrix<f64> {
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
