//! Jacobian (37) against central finite differences of the rollout (1 Pa steps).
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic, missing_docs)]

mod nmpc_common;
use nmpc_common::{rest_horizon, Rng};
use pm_core::nmpc::{Discretisation, Nmpc, NmpcConfig};
use pm_core::params::FrictionParams;

fn check(cfg: NmpcConfig, with_violations: bool) -> f64 {
    check_at(cfg, with_violations, None, 0.05)
}

/// The check at the start velocity `v0` with the prediction model's friction `friction`.
fn check_at(
    cfg: NmpcConfig,
    with_violations: bool,
    friction: Option<FrictionParams>,
    v0: f64,
) -> f64 {
    let m = cfg.horizon;
    let mut nmpc = Nmpc::new(cfg.clone()).unwrap();
    nmpc.set_friction(friction).unwrap();
    let rows = nmpc.rows();
    let mut rng = Rng(0x9e3779b97f4a7c15 ^ m as u64);
    let mut u = rest_horizon(0.155, 4e5, m);
    for v in u.iter_mut() {
        *v += 3e4 * rng.uniform();
    }
    if with_violations {
        // Some inputs well outside the limits [1.2e5, 6.8e5], none within 1 kPa of a kink.
        for (i, v) in u.iter_mut().enumerate() {
            match i % 5 {
                0 => *v = 7.0e5 + 1e3 * i as f64,
                3 => *v = 1.0e5 - 1e3 * i as f64,
                _ => {}
            }
        }
    }
    let (x0, f_hat) = ([0.12, v0], 17.0);
    let targets = vec![[0.1, 0.0]; nmpc.error_points()];
    let u_append = [3.9e5, 4.3e5];
    let mut jac = vec![0.0; rows * 2 * m];
    nmpc.jacobian(x0, &u, f_hat, &mut jac).unwrap();
    let (mut ep, mut em) = (vec![0.0; rows], vec![0.0; rows]);
    let mut diff2 = 0.0;
    let mut norm2 = 0.0;
    let (mut row_d2, mut row_n2) = (vec![0.0; rows], vec![0.0; rows]);
    let h = 1.0;
    for c in 0..2 * m {
        let mut up = u.clone();
        up[c] += h;
        let mut um = u.clone();
        um[c] -= h;
        nmpc.errors(x0, &up, &targets, u_append, f_hat, &mut ep)
            .unwrap();
        nmpc.errors(x0, &um, &targets, u_append, f_hat, &mut em)
            .unwrap();
        for r in 0..rows {
            let fd = (ep[r] - em[r]) / (2.0 * h);
            let an = jac[r * 2 * m + c];
            diff2 += (fd - an) * (fd - an);
            norm2 += an * an;
            row_d2[r] += (fd - an) * (fd - an);
            row_n2[r] += an * an;
        }
    }
    let rel = (diff2 / norm2).sqrt();
    println!(
        "M={m:3} {:?} friction={} v0={v0} rows={rows} penalty={:?} points={:?} mean_w={}: |J-J_fd|/|J| = {rel:.3e}",
        cfg.discretisation,
        friction.is_some(),
        cfg.constraint_penalty,
        cfg.intermediate_points,
        cfg.mean_pressure_weight
    );
    assert!(norm2 > 0.0);
    assert!(rel <= 1e-6, "relative Jacobian error {rel:e}");
    // Row by row as well, so that large penalty rows cannot hide an error in the dynamics rows.
    for r in 0..rows {
        if row_n2[r] > 0.0 {
            let rr = (row_d2[r] / row_n2[r]).sqrt();
            assert!(rr <= 1e-6, "row {r}: relative error {rr:e}");
        } else {
            assert!(
                row_d2[r] == 0.0,
                "row {r}: analytic zero, fd {}",
                row_d2[r].sqrt()
            );
        }
    }
    rel
}

#[test]
fn jacobian_matches_central_differences() {
    for disc in [Discretisation::Euler, Discretisation::Heun] {
        for m in [1usize, 5, 15, 60] {
            let base = NmpcConfig {
                horizon: m,
                discretisation: disc,
                ..NmpcConfig::default()
            };
            check(base.clone(), false);
            // All extra rows: penalty (38)-(39), intermediate points (40), mean-pressure row.
            let points: Vec<usize> = if m >= 5 {
                vec![1, m / 3, (2 * m) / 3]
                    .into_iter()
                    .filter(|&i| i >= 1 && i < m)
                    .collect()
            } else {
                vec![]
            };
            let mut pts = points.clone();
            pts.dedup();
            let extra = NmpcConfig {
                constraint_penalty: Some(1e-12),
                intermediate_points: pts,
                mean_pressure_weight: 1e-7,
                ..base
            };
            check(extra.clone(), true);
            check(extra, false);
        }
    }
}

/// With friction in the prediction model the stage Jacobians carry `da/dv = -F_R'(v)/m`: checked moving
/// (0.05 m/s), inside the zero-velocity smoothing band (4 mm/s, where F_R' is largest), at rest and moving
/// backwards, for Euler and Heun, with the terminal rows only and with every extra row.
#[test]
fn jacobian_with_friction_matches_central_differences() {
    let doubled = FrictionParams {
        coulomb: 30.0,
        static_force: 40.0,
        viscous: 100.0,
        ..FrictionParams::RIG
    };
    for friction in [FrictionParams::RIG, doubled] {
        for disc in [Discretisation::Euler, Discretisation::Heun] {
            for m in [5usize, 15] {
                for v0 in [0.05, 0.004, 0.0, -0.03] {
                    let base = NmpcConfig {
                        horizon: m,
                        discretisation: disc,
                        ..NmpcConfig::default()
                    };
                    check_at(base.clone(), false, Some(friction), v0);
                    let extra = NmpcConfig {
                        constraint_penalty: Some(1e-12),
                        intermediate_points: vec![1, m / 2],
                        mean_pressure_weight: 1e-7,
                        ..base
                    };
                    check_at(extra, true, Some(friction), v0);
                }
            }
        }
    }
}
