//! The multivariable Lukes / Al'brekht solver (`pm_core::albrekht`, paper eqs. (6)-(12)): an
//! inverse-optimal problem with a known non-quadratic value function, agreement with the scalar law,
//! the HJB residual order, the limits and the input errors.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use pm_core::albrekht::basis::{derivative, mul_add_degree, Basis};
use pm_core::albrekht::{solve, Exponents, Problem, Sparse, StateCost, MAX_STATES};
use pm_core::lukes::ScalarLaw;
use pm_core::Error;

fn ex(e: &[u8]) -> Exponents {
    let mut x = [0u8; MAX_STATES];
    x[..e.len()].copy_from_slice(e);
    x
}

fn sparse(terms: &[(&[u8], f64)]) -> Sparse {
    terms.iter().map(|(e, c)| (ex(e), *c)).collect()
}

fn to_sparse(basis: &Basis, d: &[f64]) -> Sparse {
    d.iter()
        .enumerate()
        .filter(|(_, c)| **c != 0.0)
        .map(|(i, c)| (*basis.exponents(i), *c))
        .collect()
}

fn to_dense(basis: &Basis, s: &Sparse) -> Vec<f64> {
    let mut d = vec![0.0; basis.len()];
    for (e, c) in s {
        d[basis.index(e).unwrap()] += c;
    }
    d
}

/// Product of two dense polynomials over `basis` (all degrees).
fn mul(basis: &Basis, a: &[f64], b: &[f64]) -> Vec<f64> {
    let mut out = vec![0.0; basis.len()];
    for k in 0..=basis.max_degree() {
        mul_add_degree(basis, a, b, k, 1.0, &mut out);
    }
    out
}

/// The inverse-optimal problem: n = 3, m = 2, the value function
/// `V = x^T P x / 2 + V3 + V4` with P the Riccati solution of (A, B, Q = I, R), and
/// `l = -V_x f + V_x g R^-1 g^T V_x^T / 2`, so that V solves the HJB equation exactly and the optimal
/// feedback is `u = -R^-1 g^T V_x^T` (polynomial of degree 4).
struct InverseOptimal {
    problem: Problem,
    basis: Basis,
    v: Vec<f64>,
    u: Vec<Vec<f64>>,
}

fn inverse_optimal() -> InverseOptimal {
    let (n, m) = (3, 2);
    let basis = Basis::new(n, 10);
    // f: A x + quadratic + cubic terms.
    let f = vec![
        sparse(&[(&[0, 1, 0], 1.0), (&[2, 0, 0], 0.3)]),
        sparse(&[(&[0, 0, 1], 1.0), (&[1, 1, 0], -0.2), (&[3, 0, 0], -0.1)]),
        sparse(&[
            (&[1, 0, 0], -1.0),
            (&[0, 1, 0], -0.5),
            (&[0, 0, 1], 0.4),
            (&[0, 1, 1], 0.25),
        ]),
    ];
    // g: constant B plus linear terms.
    let g = vec![
        sparse(&[(&[0, 0, 0], 0.0)]),
        sparse(&[(&[0, 0, 0], 1.0), (&[1, 0, 0], 0.2)]),
        sparse(&[(&[0, 0, 0], 0.5), (&[0, 0, 1], -0.3)]),
        sparse(&[(&[0, 0, 0], 0.0)]),
        sparse(&[(&[0, 0, 0], 1.0), (&[0, 1, 0], 0.1)]),
        sparse(&[(&[0, 0, 0], 0.0)]),
    ];
    let r = [2.0, 0.3, 0.3, 1.0];
    // P from the degree-1 solve (Q = I) of the same (A, B, R).
    let lin = solve(
        &Problem {
            n,
            m,
            f: f.clone(),
            g: g.clone(),
            q: StateCost::Matrix(vec![1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]),
            r: r.to_vec(),
        },
        1,
    )
    .unwrap();
    let p = lin.riccati();
    let mut v = vec![0.0; basis.len()];
    for i in 0..n {
        for j in i..n {
            let mut e = [0u8; MAX_STATES];
            e[i] += 1;
            e[j] += 1;
            v[basis.index(&e).unwrap()] = if i == j {
                0.5 * p[i * n + i]
            } else {
                p[i * n + j]
            };
        }
    }
    for (e, c) in [
        (ex(&[3, 0, 0]), 0.2),
        (ex(&[1, 1, 1]), -0.15),
        (ex(&[0, 2, 1]), 0.1),
        (ex(&[4, 0, 0]), 0.05),
        (ex(&[2, 2, 0]), 0.08),
        (ex(&[0, 1, 3]), -0.04),
        (ex(&[0, 0, 4]), 0.03),
    ] {
        v[basis.index(&e).unwrap()] = c;
    }
    let fd: Vec<Vec<f64>> = f.iter().map(|s| to_dense(&basis, s)).collect();
    let gd: Vec<Vec<f64>> = g.iter().map(|s| to_dense(&basis, s)).collect();
    let vx: Vec<Vec<f64>> = (0..n).map(|i| derivative(&basis, &v, i)).collect();
    // w = g^T V_x^T.
    let mut w = vec![vec![0.0; basis.len()]; m];
    for (j, wj) in w.iter_mut().enumerate() {
        for i in 0..n {
            let t = mul(&basis, &gd[i * m + j], &vx[i]);
            wj.iter_mut().zip(&t).for_each(|(a, b)| *a += b);
        }
    }
    let det = r[0] * r[3] - r[1] * r[2];
    let r_inv = [r[3] / det, -r[1] / det, -r[2] / det, r[0] / det];
    let mut l = vec![0.0; basis.len()];
    for i in 0..n {
        let t = mul(&basis, &vx[i], &fd[i]);
        l.iter_mut().zip(&t).for_each(|(a, b)| *a -= b);
    }
    for j in 0..m {
        for k in 0..m {
            let t = mul(&basis, &w[j], &w[k]);
            l.iter_mut()
                .zip(&t)
                .for_each(|(a, b)| *a += 0.5 * r_inv[j * m + k] * b);
        }
    }
    let u: Vec<Vec<f64>> = (0..m)
        .map(|j| {
            (0..basis.len())
                .map(|ix| -(0..m).map(|k| r_inv[j * m + k] * w[k][ix]).sum::<f64>())
                .collect()
        })
        .collect();
    InverseOptimal {
        problem: Problem {
            n,
            m,
            f,
            g,
            q: StateCost::Polynomial(to_sparse(&basis, &l)),
            r: r.to_vec(),
        },
        basis,
        v,
        u,
    }
}

#[test]
fn inverse_optimal_value_and_feedback_are_recovered_coefficient_by_coefficient() {
    let io = inverse_optimal();
    let scale_v = io.v.iter().fold(0.0f64, |a, b| a.max(b.abs()));
    let scale_u = io.u.iter().flatten().fold(0.0f64, |a, b| a.max(b.abs()));
    for degree in 1..=6 {
        let law = solve(&io.problem, degree).unwrap();
        let m = law.inputs();
        for (e, &c) in law.value_exponents().iter().zip(law.value_coefficients()) {
            let exact = io.v[io.basis.index(e).unwrap()];
            assert!(
                (c - exact).abs() <= 1e-11 * scale_v,
                "degree {degree}: V coefficient {e:?}: {c} vs {exact}"
            );
        }
        for (i, e) in law.feedback_exponents().iter().enumerate() {
            for j in 0..m {
                let c = law.feedback_coefficients()[i * m + j];
                let exact = io.u[j][io.basis.index(e).unwrap()];
                assert!(
                    (c - exact).abs() <= 1e-11 * scale_u,
                    "degree {degree}: u_{j} coefficient {e:?}: {c} vs {exact}"
                );
            }
        }
        // The exact V solves the HJB equation: from degree 3 on (V and u complete) the residual
        // vanishes up to rounding.
        if degree >= 3 {
            for x in [[0.3, -0.2, 0.1], [-0.4, 0.25, 0.35]] {
                let res = law.hjb_residual(&x).unwrap();
                assert!(res.abs() < 1e-12, "degree {degree}: residual {res}");
            }
        }
    }
}

#[test]
fn scalar_law_equals_solve_for_one_state_and_one_input() {
    let f = [0.0, 0.7, -0.4, 0.3, 0.1, -0.05, 0.02, 0.01];
    let g = [1.5, 0.2, -0.3, 0.05, 0.01, 0.0, 0.02];
    for &(q, r) in &[(2.0, 0.5), (0.1, 3.0)] {
        for degree in 1..=7 {
            let scalar = ScalarLaw::solve(&f, &g, q, r, degree).unwrap();
            let fs: Sparse = f
                .iter()
                .enumerate()
                .map(|(k, &c)| (ex(&[k as u8]), c))
                .collect();
            let gs: Sparse = g
                .iter()
                .enumerate()
                .map(|(k, &c)| (ex(&[k as u8]), c))
                .collect();
            let law = solve(
                &Problem {
                    n: 1,
                    m: 1,
                    f: vec![fs],
                    g: vec![gs],
                    q: StateCost::Matrix(vec![q]),
                    r: vec![r],
                },
                degree,
            )
            .unwrap();
            let u = law.feedback_coefficients();
            let su = &scalar.feedback()[1..];
            let scale = su.iter().fold(0.0f64, |a, b| a.max(b.abs()));
            for k in 0..degree {
                assert!(
                    (u[k] - su[k]).abs() <= 1e-12 * scale,
                    "degree {degree}, u_{}: {} vs {}",
                    k + 1,
                    u[k],
                    su[k]
                );
            }
            // The value function's gradient is the scalar p(x): J = sum p_k x^(k+1) / (k + 1).
            for (k, &c) in law.value_coefficients().iter().enumerate() {
                let pk = scalar.gradient()[k + 1];
                assert!((c * (k + 2) as f64 - pk).abs() <= 1e-12 * pk.abs().max(1.0));
            }
        }
    }
}

#[test]
fn residual_is_of_order_k_plus_two() {
    let io = inverse_optimal();
    // A problem whose exact solution is not polynomial: drop the quartic terms of l.
    let mut p = io.problem.clone();
    if let StateCost::Polynomial(l) = &mut p.q {
        l.retain(|(e, _)| e.iter().map(|&a| a as usize).sum::<usize>() <= 3);
    }
    for degree in 1..=4 {
        let law = solve(&p, degree).unwrap();
        let x = [0.6, -0.4, 0.5];
        let at = |s: f64| law.hjb_residual(&x.map(|c| c * s)).unwrap().abs();
        let ratio = at(2e-2) / at(1e-2);
        let expected = 2f64.powi(degree as i32 + 2);
        assert!(
            ratio > 0.7 * expected && ratio < 1.4 * expected,
            "degree {degree}: ratio {ratio}, expected ~{expected}"
        );
    }
}

#[test]
fn linear_problem_gives_the_lqr_law_and_no_higher_terms() {
    // Largest sizes: n = 6, m = 3, degree 7; f linear, g constant, quadratic cost.
    let n = 6;
    let m = 3;
    let mut f = Vec::new();
    for i in 0..n {
        let mut row = Vec::new();
        for j in 0..n {
            let c = ((i * 7 + j * 3) % 5) as f64 * 0.3 - 0.6;
            let mut e = [0u8; MAX_STATES];
            e[j] = 1;
            row.push((e, c));
        }
        f.push(row);
    }
    let g: Vec<Sparse> = (0..n * m)
        .map(|ix| vec![([0u8; MAX_STATES], ((ix * 5) % 7) as f64 * 0.25 - 0.5)])
        .collect();
    let mut q = vec![0.0; n * n];
    for i in 0..n {
        q[i * n + i] = 1.0 + i as f64;
    }
    let r = vec![1.0, 0.0, 0.0, 0.0, 2.0, 0.0, 0.0, 0.0, 0.5];
    let law = solve(
        &Problem {
            n,
            m,
            f,
            g,
            q: StateCost::Matrix(q),
            r,
        },
        5,
    )
    .unwrap();
    let scale = law.gain().iter().fold(0.0f64, |a, b| a.max(b.abs()));
    for (i, e) in law.feedback_exponents().iter().enumerate() {
        let d: usize = e.iter().map(|&a| a as usize).sum();
        for j in 0..m {
            let c = law.feedback_coefficients()[i * m + j];
            if d == 1 {
                let var = e.iter().position(|&a| a == 1).unwrap();
                assert!((c + law.gain()[j * n + var]).abs() < 1e-15 * scale.max(1.0));
            } else {
                assert!(c.abs() < 1e-12 * scale, "{e:?}: {c}");
            }
        }
    }
}

fn field_of(e: Error) -> &'static str {
    match e {
        Error::InvalidInput { field, .. } => field,
        other => panic!("not InvalidInput: {other}"),
    }
}

fn double_integrator() -> Problem {
    Problem {
        n: 2,
        m: 1,
        f: vec![sparse(&[(&[0, 1], 1.0)]), sparse(&[(&[2, 0], 0.5)])],
        g: vec![sparse(&[]), sparse(&[(&[0, 0], 1.0)])],
        q: StateCost::Matrix(vec![1.0, 0.0, 0.0, 1.0]),
        r: vec![1.0],
    }
}

#[test]
fn bad_input_is_invalid_input_naming_the_argument() {
    assert!(solve(&double_integrator(), 5).is_ok());
    let cases: Vec<(Problem, usize, &str)> = vec![
        // Not stabilisable: the input does not reach the unstable first state.
        (
            Problem {
                f: vec![sparse(&[(&[1, 0], 1.0)]), sparse(&[(&[0, 1], -1.0)])],
                ..double_integrator()
            },
            3,
            "f and g",
        ),
        // Not detectable: the double integrator's position is not weighted.
        (
            Problem {
                q: StateCost::Matrix(vec![0.0, 0.0, 0.0, 1.0]),
                ..double_integrator()
            },
            3,
            "q",
        ),
        (
            Problem {
                q: StateCost::Matrix(vec![1.0, 0.5, 0.0, 1.0]),
                ..double_integrator()
            },
            3,
            "q",
        ),
        (
            Problem {
                q: StateCost::Matrix(vec![1.0, 0.0, 0.0, -1.0]),
                ..double_integrator()
            },
            3,
            "q",
        ),
        (
            Problem {
                q: StateCost::Polynomial(sparse(&[(&[2, 0], 0.5), (&[0, 2], -0.5)])),
                ..double_integrator()
            },
            3,
            "q",
        ),
        (
            Problem {
                q: StateCost::Polynomial(sparse(&[(&[1, 0], 0.5), (&[0, 2], 0.5)])),
                ..double_integrator()
            },
            3,
            "q",
        ),
        (
            Problem {
                r: vec![0.0],
                ..double_integrator()
            },
            3,
            "r",
        ),
        (
            Problem {
                m: 2,
                g: vec![
                    sparse(&[]),
                    sparse(&[]),
                    sparse(&[(&[0, 0], 1.0)]),
                    sparse(&[]),
                ],
                r: vec![1.0, 0.2, 0.0, 1.0],
                ..double_integrator()
            },
            3,
            "r",
        ),
        (
            Problem {
                f: vec![sparse(&[(&[0, 1], 1.0), (&[0, 0], 0.1)]), sparse(&[])],
                ..double_integrator()
            },
            3,
            "f",
        ),
        (
            Problem {
                f: vec![sparse(&[(&[0, 1], f64::NAN)]), sparse(&[])],
                ..double_integrator()
            },
            3,
            "f",
        ),
        (
            Problem {
                g: vec![sparse(&[]), sparse(&[(&[0, 0], f64::INFINITY)])],
                ..double_integrator()
            },
            3,
            "g",
        ),
        (double_integrator(), 0, "degree"),
        (double_integrator(), 8, "degree"),
    ];
    for (i, (p, degree, field)) in cases.into_iter().enumerate() {
        let e = solve(&p, degree).expect_err("must fail");
        assert_eq!(field_of(e), field, "case {i}: {e}");
    }
}
