//! Acceptance of issue 3 for `pm_core::lukes`: the power-series law against the exact optimal law of
//! dx/dt = 1.26 (u - 0.3 x - 0.1 x^2) / (1 + 0.4 x), q = 2, r = 0.5; plus input validation.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use pm_core::lukes::{scalar_law, value_gradient, ScalarLaw, MAX_DEGREE};
use pm_core::Error;

const Q: f64 = 2.0;
const R: f64 = 0.5;

/// Series of f = -1.26 (0.3 x + 0.1 x^2) / (1 + 0.4 x) and g = 1.26 / (1 + 0.4 x) to degree `n - 1`.
fn series(n: usize) -> (Vec<f64>, Vec<f64>) {
    let g: Vec<f64> = (0..n).map(|j| 1.26 * (-0.4f64).powi(j as i32)).collect();
    let mut f = vec![0.0; n];
    for k in 1..n {
        f[k] = -0.3 * g[k - 1] - if k >= 2 { 0.1 * g[k - 2] } else { 0.0 };
    }
    (f, g)
}

fn f_exact(x: f64) -> f64 {
    -1.26 * (0.3 * x + 0.1 * x * x) / (1.0 + 0.4 * x)
}
fn g_exact(x: f64) -> f64 {
    1.26 / (1.0 + 0.4 * x)
}
fn u_exact(x: f64) -> f64 {
    if x == 0.0 {
        return 0.0;
    }
    let (f, g) = (f_exact(x), g_exact(x));
    -(f + x * ((f / x).powi(2) + Q * g * g / R).sqrt()) / g
}

fn max_dev(degree: usize) -> f64 {
    let (f, g) = series(20);
    let mut u = vec![0.0; degree + 1];
    scalar_law(&f, &g, Q, R, degree, &mut u).unwrap();
    assert_eq!(u[0], 0.0);
    let mut worst: f64 = 0.0;
    for i in 0..=2000 {
        let x = -0.5 + i as f64 * 5e-4;
        let ux = u.iter().rev().fold(0.0, |a, &c| a * x + c);
        worst = worst.max((ux - u_exact(x)).abs());
    }
    worst
}

#[test]
fn acceptance_deviation_from_the_exact_law() {
    let d1 = max_dev(1);
    let d3 = max_dev(3);
    let d5 = max_dev(5);
    println!("max |u_K - u*| on |x| <= 0.5: K=1 {d1:.3e}, K=3 {d3:.3e}, K=5 {d5:.3e}");
    assert!(d1 <= 3e-2, "degree 1: {d1}");
    assert!(d3 <= 2e-6, "degree 3: {d3}");
    assert!(d5 <= 1e-9, "degree 5: {d5}");
}

#[test]
fn coefficients_match_the_taylor_series_of_the_exact_law() {
    // Taylor coefficients of u*(x) to degree 8, computed independently with sympy (15 digits).
    const TAYLOR: [f64; 9] = [
        0.0,
        -1.72237484161567,
        0.0851659547069755,
        -0.00241793729307652,
        1.77354813673095e-5,
        1.31534539887951e-6,
        -3.08524284161803e-8,
        -1.26854956373336e-9,
        5.77268072888306e-11,
    ];
    let (f, g) = series(9);
    let mut u = [0.0; 9];
    scalar_law(&f, &g, Q, R, 8, &mut u).unwrap();
    for k in 1..9 {
        // Tolerance on the natural scale of the series (radius of 1/(1 + 0.4 x) is 2.5): the high
        // coefficients are small differences of larger terms.
        let tol = 1e-12 * TAYLOR[1].abs() * 0.4f64.powi(k as i32);
        assert!(
            (u[k] - TAYLOR[k]).abs() < tol,
            "u_{k}: {} vs {}",
            u[k],
            TAYLOR[k]
        );
    }
}

#[test]
fn deviation_shrinks_with_the_degree_up_to_max() {
    let mut prev = f64::INFINITY;
    for k in 1..=MAX_DEGREE {
        let d = max_dev(k);
        assert!(d < prev || d < 1e-13, "degree {k}: {d} vs {prev}");
        prev = d;
    }
}

#[test]
fn degree_one_is_the_scalar_lqr_gain() {
    let (f, g) = series(4);
    let (a, b) = (f[1], g[0]);
    // Scalar Riccati 2 a P - b^2 P^2 / r + q = 0, K = b P / r.
    let p = (a * R + (a * a * R * R + Q * R * b * b).sqrt()) / (b * b);
    let k_lqr = b * p / R;
    for degree in [1, 3, 8] {
        let mut u = [0.0; 9];
        scalar_law(&f, &g, Q, R, degree, &mut u).unwrap();
        assert!((u[1] + k_lqr).abs() <= 1e-12, "{} vs {}", u[1], -k_lqr);
        let mut pg = [0.0; 9];
        value_gradient(&f, &g, Q, R, degree, &mut pg).unwrap();
        assert!((pg[1] - p).abs() <= 1e-12);
    }
}

#[test]
fn degree_3_coefficients_match_the_hand_recursion() {
    // Independent check of u_2 from degree 3 of the HJB identity, written out by hand.
    let (f, g) = series(4);
    let law = ScalarLaw::solve(&f, &g, Q, R, 3).unwrap();
    let p = law.gradient();
    let lam = -(f[1] * f[1] + Q * g[0] * g[0] / R).sqrt();
    let p2 = (-(p[1] * f[2]) + (2.0 * g[0] * p[1] * g[1] * p[1]) / (2.0 * R)) / lam;
    assert!((p[2] - p2).abs() < 1e-14 * p2.abs().max(1.0));
    let u2 = -(g[0] * p[2] + g[1] * p[1]) / R;
    assert!((law.feedback()[2] - u2).abs() < 1e-14);
}

#[test]
fn q_zero_with_unstable_drift_stabilises() {
    // q = 0, f1 = 1 > 0: minimum-energy stabilisation, closed loop pole -1.
    let law = ScalarLaw::solve(&[0.0, 1.0], &[1.0], 0.0, 1.0, 2).unwrap();
    assert!((law.feedback()[1] + 2.0).abs() < 1e-14);
    // q = 0, f1 < 0: no control needed.
    let law = ScalarLaw::solve(&[0.0, -1.0, 0.3], &[1.0, 0.2], 0.0, 1.0, 4).unwrap();
    assert!(law.feedback().iter().all(|&c| c.abs() < 1e-15));
}

fn field(r: Result<ScalarLaw, Error>) -> &'static str {
    match r {
        Err(Error::InvalidInput { field, .. }) => field,
        other => panic!("expected InvalidInput, got {other:?}"),
    }
}

#[test]
fn bad_input_is_invalid_input_naming_the_argument() {
    let f = [0.0, -0.3, 0.1];
    let g = [1.0, 0.1];
    assert_eq!(field(ScalarLaw::solve(&f, &g, 1.0, 0.0, 3)), "r");
    assert_eq!(field(ScalarLaw::solve(&f, &g, 1.0, -1.0, 3)), "r");
    assert_eq!(field(ScalarLaw::solve(&f, &g, 1.0, f64::NAN, 3)), "r");
    assert_eq!(field(ScalarLaw::solve(&f, &g, -1.0, 1.0, 3)), "q");
    assert_eq!(field(ScalarLaw::solve(&f, &g, f64::INFINITY, 1.0, 3)), "q");
    assert_eq!(field(ScalarLaw::solve(&f, &[0.0, 1.0], 1.0, 1.0, 3)), "g");
    assert_eq!(field(ScalarLaw::solve(&f, &[], 1.0, 1.0, 3)), "g");
    assert_eq!(
        field(ScalarLaw::solve(&[0.0, 0.0, 1.0], &g, 0.0, 1.0, 3)),
        "q"
    );
    assert_eq!(
        field(ScalarLaw::solve(&[0.0, f64::NAN], &g, 1.0, 1.0, 3)),
        "f"
    );
    assert_eq!(
        field(ScalarLaw::solve(&f, &[1.0, f64::INFINITY], 1.0, 1.0, 3)),
        "g"
    );
    assert_eq!(field(ScalarLaw::solve(&[0.1, -0.3], &g, 1.0, 1.0, 3)), "f");
    assert_eq!(field(ScalarLaw::solve(&f, &g, 1.0, 1.0, 0)), "degree");
    assert_eq!(
        field(ScalarLaw::solve(&f, &g, 1.0, 1.0, MAX_DEGREE + 1)),
        "degree"
    );
    let mut short = [7.0; 3];
    assert!(matches!(
        scalar_law(&f, &g, 1.0, 1.0, 3, &mut short),
        Err(Error::InvalidInput { field: "out", .. })
    ));
    assert_eq!(short, [7.0; 3], "out unchanged on error");
}
