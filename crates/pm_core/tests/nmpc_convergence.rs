//! Convergence of the Gauss-Newton / minimum-norm iteration (29)-(30) and the inverse-model
//! initialisation (41)-(43).
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic, missing_docs)]

mod nmpc_common;
use nmpc_common::{move_horizon, move_ref, rest_horizon};
use pm_core::flat::desired_pressures;
use pm_core::nmpc::{Discretisation, Initialisation, Nmpc, NmpcConfig};
use pm_core::params::AxisModel;

/// Error norms after k = 1..=6 iterations from the same start (fresh controller, `iterations = k`).
fn sequence(
    base: NmpcConfig,
    x0: [f64; 2],
    target: [f64; 2],
    u0: &[f64],
    u_append: [f64; 2],
) -> Vec<f64> {
    let mut seq = Vec::new();
    for k in 1..=6 {
        let mut c = Nmpc::new(NmpcConfig {
            iterations: k,
            ..base.clone()
        })
        .unwrap();
        c.reset(u0).unwrap();
        let info = c.step(x0, &[target], u_append, 0.0, None).unwrap();
        assert_eq!(info.iterations, k);
        if k == 1 {
            seq.push(info.error_norm_before);
        }
        // The error at the improved vector (terminal rows only), by the controller's own prediction;
        // with Armijo on the step reports the same figure (without it, it has no trial rollout: NaN).
        let xm = c.predict(x0, c.improved(), 0.0).unwrap();
        let e = (xm[0] - target[0]).hypot(xm[1] - target[1]);
        if base.armijo {
            assert!((info.error_norm_after - e).abs() <= 1e-9 * info.error_norm_before.max(e));
        } else {
            assert!(info.error_norm_after.is_nan());
        }
        seq.push(e);
    }
    seq
}

#[test]
fn iterations_reach_a_reachable_target() {
    for disc in [Discretisation::Euler, Discretisation::Heun] {
        for armijo in [true, false] {
            let base = NmpcConfig {
                discretisation: disc,
                armijo,
                ..NmpcConfig::default()
            };
            let m = base.horizon;
            let u0 = rest_horizon(0.155, 4e5, m);
            let u_append = desired_pressures(&AxisModel::NOMINAL, 0.16, 0.0, 4e5, 0.0);
            let seq = sequence(base, [0.155, 0.0], [0.16, 0.0], &u0, u_append);
            println!(
                "{disc:?} armijo={armijo}: |e| by iteration {:?}",
                seq.iter().map(|e| format!("{e:.3e}")).collect::<Vec<_>>()
            );
            let done = seq.iter().position(|&e| e < 1e-10).expect("no convergence");
            assert!(done <= 6, "{seq:?}");
            for w in seq.windows(2) {
                assert!(w[1] <= w[0] || w[1] < 1e-12, "{seq:?}");
            }
        }
    }
}

#[test]
fn one_iteration_from_the_inverse_model_reduces_the_error_100x() {
    for disc in [Discretisation::Euler, Discretisation::Heun] {
        let cfg = NmpcConfig {
            discretisation: disc,
            initialisation: Initialisation::InverseModel,
            ..NmpcConfig::default()
        };
        let (m, ts) = (cfg.horizon, cfg.sample_time);
        let mut c = Nmpc::new(cfg).unwrap();
        for t in [0.1, 0.3, 0.5, 0.8] {
            let (x, v, _) = move_ref(0.155, 0.02, 1.0, t);
            let (xm, vm, am) = move_ref(0.155, 0.02, 1.0, t + m as f64 * ts);
            let u_init = move_horizon(t, ts, m, 0.0);
            let u_append = desired_pressures(&AxisModel::NOMINAL, xm, am, 4e5, 0.0);
            let info = c
                .step([x, v], &[[xm, vm]], u_append, 0.0, Some(&u_init))
                .unwrap();
            let ratio = info.error_norm_before / info.error_norm_after;
            println!(
                "{disc:?} t={t}: |e| {:.3e} -> {:.3e} (x{ratio:.0}), eta={}",
                info.error_norm_before, info.error_norm_after, info.step_width
            );
            assert!(ratio >= 100.0, "ratio {ratio}");
        }
    }
}

#[test]
fn closed_loop_on_its_own_model_tracks_the_move() {
    // The NMPC driving its own Euler model along the move: tracking error stays small.
    let cfg = NmpcConfig::default();
    let (m, ts) = (cfg.horizon, cfg.sample_time);
    let model = AxisModel::NOMINAL;
    let mut c = Nmpc::new(cfg).unwrap();
    c.reset(&move_horizon(0.0, ts, m, 0.0)).unwrap();
    let mut s = [0.155, 0.0];
    let mut worst: f64 = 0.0;
    for k in 0..300 {
        let t = k as f64 * ts;
        let (xm, vm, am) = move_ref(0.155, 0.02, 1.0, t + m as f64 * ts);
        let ua = desired_pressures(&model, xm, am, 4e5, 0.0);
        let info = c.step(s, &[[xm, vm]], ua, 0.0, None).unwrap();
        let u = info.u_apply;
        // Fine-step integration of the model (44) over one sample.
        for _ in 0..50 {
            let a = model.net_force(s[0], u[0], u[1]) / model.mass;
            s = [s[0] + ts / 50.0 * s[1], s[1] + ts / 50.0 * a];
        }
        let (xr, _, _) = move_ref(0.155, 0.02, 1.0, t + ts);
        worst = worst.max((s[0] - xr).abs());
    }
    println!(
        "closed loop on the model: max |x - x_d| = {:.3} mm",
        worst * 1e3
    );
    assert!(worst < 0.5e-3, "{worst}"); // measured 0.232 mm
}
