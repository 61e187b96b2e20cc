//! The terminal-rows path (module `terminal`) against the general path, through a private switch.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use super::{Nmpc, NmpcConfig};
use crate::flat::desired_pressures;
use crate::params::{AxisModel, FrictionParams};

/// The terminal-rows path and the general path give the same step to rounding, with and without
/// Armijo halvings, clamping and several iterations.
#[test]
fn matches_the_general_path() {
    matches_the_general_path_with(None, 0.01);
}

/// The same with friction in the prediction model, moving (0.2 m/s), inside the smoothing band (5 mm/s)
/// and at rest.
#[test]
fn matches_the_general_path_with_friction() {
    let doubled = FrictionParams {
        coulomb: 30.0,
        static_force: 40.0,
        ..FrictionParams::RIG
    };
    for v0 in [0.2, 0.005, 0.0, -0.03] {
        matches_the_general_path_with(Some(FrictionParams::RIG), v0);
        matches_the_general_path_with(Some(doubled), v0);
    }
}

fn matches_the_general_path_with(friction: Option<FrictionParams>, v0: f64) {
    let model = AxisModel::NOMINAL;
    for (m, armijo, iterations, x_goal, f_hat) in [
        (5, true, 1, 0.16, 0.0),
        (15, true, 1, 0.17, 12.0),
        (15, false, 3, 0.16, -5.0),
        (30, true, 2, 0.30, 0.0), // far target: inputs clamp at the limits
        (30, false, 2, 0.30, 0.0),
        (5, false, 1, 0.16, 0.0),
        (60, false, 1, 0.15, 3.0),
        (1, true, 1, 0.1551, 0.0),
    ] {
        let cfg = NmpcConfig {
            horizon: m,
            armijo,
            iterations,
            ..NmpcConfig::default()
        };
        let mut fast = Nmpc::new(cfg.clone()).unwrap();
        let mut general = Nmpc::new(cfg).unwrap();
        assert!(fast.terminal);
        general.terminal = false;
        fast.set_friction(friction).unwrap();
        general.set_friction(friction).unwrap();
        let u0: Vec<f64> = (0..m)
            .flat_map(|i| desired_pressures(&model, 0.155 + 1e-4 * i as f64, 0.3, 4e5, 0.0))
            .collect();
        let ua = desired_pressures(&model, x_goal, 0.0, 4e5, f_hat);
        for c in [&mut fast, &mut general] {
            c.reset(&u0).unwrap();
        }
        for k in 0..3 {
            let x0 = [0.155 + 1e-3 * k as f64, v0];
            let target = [[x_goal, 0.0]];
            let a = fast.step(x0, &target, ua, f_hat, None).unwrap();
            let b = general.step(x0, &target, ua, f_hat, None).unwrap();
            let close = |x: f64, y: f64, tol: f64| (x - y).abs() <= tol * x.abs().max(y.abs());
            assert_eq!(a.iterations, b.iterations);
            assert_eq!(a.step_width, b.step_width, "M={m}");
            assert!(close(a.error_norm_before, b.error_norm_before, 1e-12));
            assert!(close(a.mu, b.mu, 1e-12));
            let du2: f64 = fast
                .improved()
                .iter()
                .zip(general.improved())
                .map(|(x, y)| (x - y) * (x - y))
                .sum();
            let n2: f64 = general
                .improved()
                .iter()
                .zip(&u0)
                .map(|(x, y)| (x - y) * (x - y))
                .sum();
            // Values at rounding level after converged iterations: compared on the problem's scale.
            let (e0, n) = (b.error_norm_before, n2.sqrt().max(1.0));
            if armijo {
                assert!(
                    (a.error_norm_after - b.error_norm_after).abs() <= 1e-9 * e0,
                    "{a:?} {b:?}"
                );
            } else {
                // No trial rollout with Armijo off: neither path evaluates the error after.
                assert!(a.error_norm_after.is_nan() && b.error_norm_after.is_nan());
            }
            assert!((a.step_norm - b.step_norm).abs() <= 1e-9 * n, "{a:?} {b:?}");
            assert!(du2.sqrt() <= 1e-9 * n, "M={m} k={k}");
        }
    }
}
