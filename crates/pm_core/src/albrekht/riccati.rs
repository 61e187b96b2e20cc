//! Degree 1 of Lukes' method (paper eqs. (9)-(12) at second order): the continuous algebraic Riccati
//! equation `A^T P + P A - P B R^-1 B^T P + Q = 0` and its stabilising solution.
//!
//! Method: the matrix sign function of the Hamiltonian `H = [[A, -G], [-Q, -A^T]]` (`G = B R^-1 B^T`) by
//! Newton's iteration `Z <- (Z / c + c Z^-1) / 2` with determinant scaling `c = |det Z|^(1/2n)`; the
//! stable invariant subspace `[I; P]` spans the null space of `sign(H) + I`, so `P` is the least-squares
//! solution of `[W12; W22 + I] P = -[W11 + I; W21]`. The result is then refined by Newton-Kleinman
//! steps (each a Lyapunov equation `A_k^T P + P A_k + Q + K_k^T R K_k = 0`, `A_k = A - B K_k`, solved
//! through its Kronecker form), which converge quadratically from the sign-function solution.
//! The tests of stabilisability and detectability (Popov-Belevitch-Hautus) are here too.

use crate::error::{Error, Result};
use nalgebra::{Complex, DMatrix};

/// Largest number of sign iterations.
const SIGN_ITERATIONS: usize = 100;
/// Largest number of Newton-Kleinman refinements.
const NK_ITERATIONS: usize = 12;

/// The stabilising solution `P` of the Riccati equation; `a` n x n, `b` n x m, `q` n x n symmetric
/// positive semidefinite, `r` m x m symmetric positive definite. Assumes (A, B) stabilisable and
/// (Q, A) detectable (see [`stabilisable`], [`detectable`]); a numerical failure is [`Error::Solver`].
pub fn care(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
) -> Result<DMatrix<f64>> {
    let n = a.nrows();
    let r_inv = r.clone().try_inverse().ok_or(Error::Solver {
        reason: "Riccati: R is singular",
    })?;
    let g = b * &r_inv * b.transpose();
    let w = matrix_sign(hamiltonian(a, &g, q))?;
    let p = symmetric(&stable_graph(&w, n)?);
    if !is_hurwitz(&(a - &g * &p)) {
        return Err(Error::Solver {
            reason: "Riccati: the sign-function solution is not stabilising",
        });
    }
    let equation = Equation {
        a,
        b,
        q,
        r,
        r_inv: &r_inv,
        g: &g,
    };
    let p = newton_kleinman(&equation, p);
    if p.iter().any(|v| !v.is_finite()) {
        return Err(Error::Solver {
            reason: "Riccati: non-finite solution",
        });
    }
    Ok(p)
}

/// The Hamiltonian `H = [[A, -G], [-Q, -A^T]]` (2n x 2n).
fn hamiltonian(a: &DMatrix<f64>, g: &DMatrix<f64>, q: &DMatrix<f64>) -> DMatrix<f64> {
    let n = a.nrows();
    let mut z = DMatrix::zeros(2 * n, 2 * n);
    z.view_mut((0, 0), (n, n)).copy_from(a);
    z.view_mut((0, n), (n, n)).copy_from(&(-g));
    z.view_mut((n, 0), (n, n)).copy_from(&(-q));
    z.view_mut((n, n), (n, n)).copy_from(&(-a.transpose()));
    z
}

/// `sign(Z)` by Newton's iteration with determinant scaling, to relative change `1e-13`.
fn matrix_sign(mut z: DMatrix<f64>) -> Result<DMatrix<f64>> {
    for _ in 0..SIGN_ITERATIONS {
        let next = sign_step(&z)?;
        let change = (&next - &z).abs().sum();
        let size = next.abs().sum();
        z = next;
        if !size.is_finite() {
            break;
        }
        if change <= 1e-13 * size {
            return Ok(z);
        }
    }
    Err(Error::Solver {
        reason: "Riccati: the matrix sign iteration did not converge",
    })
}

/// One scaled Newton step of the sign iteration: `(Z / c + c Z^-1) / 2`, `c = |det Z|^(1/2n)`.
fn sign_step(z: &DMatrix<f64>) -> Result<DMatrix<f64>> {
    let lu = z.clone().lu();
    let det = lu.determinant().abs();
    let zi = lu.try_inverse().ok_or(Error::Solver {
        reason: "Riccati: the Hamiltonian has eigenvalues on the imaginary axis",
    })?;
    let c = if det.is_finite() && det > 0.0 {
        det.powf(1.0 / z.nrows() as f64)
    } else {
        1.0
    };
    Ok((z / c + &zi * c) * 0.5)
}

/// `P` from the stable subspace `[I; P]` of `W = sign(H)`: least squares (QR) of
/// `[W12; W22 + I] P = -[W11 + I; W21]`.
fn stable_graph(w: &DMatrix<f64>, n: usize) -> Result<DMatrix<f64>> {
    let mut lhs = DMatrix::zeros(2 * n, n);
    lhs.view_mut((0, 0), (n, n))
        .copy_from(&w.view((0, n), (n, n)));
    lhs.view_mut((n, 0), (n, n))
        .copy_from(&(w.view((n, n), (n, n)) + DMatrix::identity(n, n)));
    let mut rhs = DMatrix::zeros(2 * n, n);
    rhs.view_mut((0, 0), (n, n))
        .copy_from(&(-(w.view((0, 0), (n, n)) + DMatrix::identity(n, n))));
    rhs.view_mut((n, 0), (n, n))
        .copy_from(&(-w.view((n, 0), (n, n))));
    let qr = lhs.qr();
    let qtb = qr.q().transpose() * rhs;
    qr.r().solve_upper_triangular(&qtb).ok_or(Error::Solver {
        reason: "Riccati: the stable subspace is not a graph [I; P]",
    })
}

/// The data of the Riccati equation: `A`, `B`, `Q`, `R`, `R^-1` and `G = B R^-1 B^T`.
struct Equation<'a> {
    a: &'a DMatrix<f64>,
    b: &'a DMatrix<f64>,
    q: &'a DMatrix<f64>,
    r: &'a DMatrix<f64>,
    r_inv: &'a DMatrix<f64>,
    g: &'a DMatrix<f64>,
}

/// Newton-Kleinman refinement of a stabilising `p` while it reduces the Riccati residual.
fn newton_kleinman(eq: &Equation, mut p: DMatrix<f64>) -> DMatrix<f64> {
    let Equation {
        a,
        b,
        q,
        r,
        r_inv,
        g,
    } = *eq;
    let mut best = residual(a, g, q, &p);
    for _ in 0..NK_ITERATIONS {
        let k = r_inv * b.transpose() * &p;
        let ak = a - b * &k;
        let c = q + k.transpose() * r * &k;
        let next = match lyapunov(&ak, &c) {
            Some(x) => x,
            None => break,
        };
        let res = residual(a, g, q, &next);
        if res.is_nan() || res >= best || !is_hurwitz(&(a - g * &next)) {
            break;
        }
        let step = (&next - &p).abs().max();
        p = next;
        best = res;
        if step <= 1e-16 * p.abs().max() {
            break;
        }
    }
    p
}

/// Max-abs residual of the Riccati equation.
fn residual(a: &DMatrix<f64>, g: &DMatrix<f64>, q: &DMatrix<f64>, p: &DMatrix<f64>) -> f64 {
    (a.transpose() * p + p * a - p * g * p + q).abs().max()
}

/// `(X + X^T) / 2`.
fn symmetric(x: &DMatrix<f64>) -> DMatrix<f64> {
    (x + x.transpose()) * 0.5
}

/// The solution of `A^T X + X A + C = 0` (Kronecker form, `n^2` unknowns), symmetrised.
fn lyapunov(a: &DMatrix<f64>, c: &DMatrix<f64>) -> Option<DMatrix<f64>> {
    let n = a.nrows();
    let at = a.transpose();
    let eye = DMatrix::<f64>::identity(n, n);
    // vec(A^T X) = (I (x) A^T) vec X, vec(X A) = (A^T (x) I) vec X (column-major vec).
    let op = eye.kronecker(&at) + at.kronecker(&eye);
    let rhs = DMatrix::from_column_slice(n * n, 1, (-c).as_slice());
    let x = op.lu().solve(&rhs)?;
    Some(symmetric(&DMatrix::from_column_slice(n, n, x.as_slice())))
}

/// True if every eigenvalue of `a` has a negative real part.
pub fn is_hurwitz(a: &DMatrix<f64>) -> bool {
    a.complex_eigenvalues().iter().all(|l| l.re < 0.0)
}

/// The eigenvalues of `a` that are not clearly stable (real part `>= -tol`).
fn marginal_eigenvalues(a: &DMatrix<f64>, tol: f64) -> Vec<Complex<f64>> {
    a.complex_eigenvalues()
        .iter()
        .copied()
        .filter(|l| l.re >= -tol)
        .collect()
}

/// Smallest singular value of `[A - lambda I, B]` (`right = true`) or `[A - lambda I; C]`, complex.
fn pbh_sigma(a: &DMatrix<f64>, other: &DMatrix<f64>, lambda: Complex<f64>, right: bool) -> f64 {
    let n = a.nrows();
    let k = if right { other.ncols() } else { other.nrows() };
    let (rows, cols) = if right { (n, n + k) } else { (n + k, n) };
    let mut m = DMatrix::<Complex<f64>>::zeros(rows, cols);
    for i in 0..n {
        for j in 0..n {
            let d = if i == j {
                lambda
            } else {
                Complex::new(0.0, 0.0)
            };
            m[(i, j)] = Complex::new(a[(i, j)], 0.0) - d;
        }
    }
    for i in 0..other.nrows() {
        for j in 0..other.ncols() {
            let (ri, cj) = if right { (i, n + j) } else { (n + i, j) };
            m[(ri, cj)] = Complex::new(other[(i, j)], 0.0);
        }
    }
    m.singular_values()
        .iter()
        .copied()
        .fold(f64::INFINITY, f64::min)
}

/// Relative rank tolerance of the PBH tests.
const PBH_TOL: f64 = 1e-9;

/// (A, B) stabilisable: `[A - lambda I, B]` has full row rank at every eigenvalue with `Re >= 0`.
pub fn stabilisable(a: &DMatrix<f64>, b: &DMatrix<f64>) -> bool {
    let scale = 1.0 + a.abs().max().max(b.abs().max());
    marginal_eigenvalues(a, PBH_TOL * scale)
        .into_iter()
        .all(|l| pbh_sigma(a, b, l, true) > PBH_TOL * scale)
}

/// (Q, A) detectable: `[A - lambda I; Q]` has full column rank at every eigenvalue with `Re >= 0`
/// (for `Q >= 0`, `ker Q = ker Q^(1/2)`).
pub fn detectable(a: &DMatrix<f64>, q: &DMatrix<f64>) -> bool {
    let scale = 1.0 + a.abs().max().max(q.abs().max());
    marginal_eigenvalues(a, PBH_TOL * scale)
        .into_iter()
        .all(|l| pbh_sigma(a, q, l, false) > PBH_TOL * scale)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scalar_riccati_has_the_closed_form() {
        // a = 1, b = 2, q = 3, r = 1: 4 p^2 - 2 p - 3 = 0.
        let p = care(
            &DMatrix::from_element(1, 1, 1.0),
            &DMatrix::from_element(1, 1, 2.0),
            &DMatrix::from_element(1, 1, 3.0),
            &DMatrix::from_element(1, 1, 1.0),
        )
        .unwrap_or_else(|e| unreachable!("{e}"));
        let exact = (2.0 + (4.0f64 + 48.0).sqrt()) / 8.0;
        assert!((p[(0, 0)] - exact).abs() < 1e-14);
    }

    #[test]
    fn pbh_detects_an_uncontrollable_unstable_mode() {
        let a = DMatrix::from_row_slice(2, 2, &[1.0, 0.0, 0.0, -1.0]);
        let b = DMatrix::from_row_slice(2, 1, &[0.0, 1.0]);
        assert!(!stabilisable(&a, &b));
        let b2 = DMatrix::from_row_slice(2, 1, &[1.0, 0.0]);
        assert!(stabilisable(&a, &b2));
    }
}
