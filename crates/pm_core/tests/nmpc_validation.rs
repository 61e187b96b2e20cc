//! Configuration validation, rejection of non-finite input (state unchanged), near-singular S.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic, missing_docs)]

mod nmpc_common;
use nmpc_common::rest_horizon;
use pm_core::error::Error;
use pm_core::flat::{desired_pressures, desired_pressures_into};
use pm_core::nmpc::{Initialisation, Nmpc, NmpcConfig};
use pm_core::params::{AxisModel, ForceMap};
use pm_core::poly::Cubic;

fn field(r: Result<Nmpc, Error>) -> &'static str {
    match r {
        Err(Error::InvalidInput { field, .. }) => field,
        Err(e) => panic!("expected InvalidInput, got {e:?}"),
        Ok(_) => panic!("expected InvalidInput, got a controller"),
    }
}

#[test]
fn every_invalid_setting_names_its_field() {
    let d = NmpcConfig::default;
    let cases: Vec<(NmpcConfig, &str)> = vec![
        (NmpcConfig { horizon: 0, ..d() }, "controller.horizon"),
        (
            NmpcConfig {
                horizon: 1_000_000,
                ..d()
            },
            "controller.horizon",
        ),
        (
            NmpcConfig {
                sample_time: 0.0,
                ..d()
            },
            "controller.sample_time",
        ),
        (
            NmpcConfig {
                sample_time: -5e-3,
                ..d()
            },
            "controller.sample_time",
        ),
        (
            NmpcConfig {
                sample_time: f64::NAN,
                ..d()
            },
            "controller.sample_time",
        ),
        (
            NmpcConfig {
                iterations: 0,
                ..d()
            },
            "controller.iterations",
        ),
        (
            NmpcConfig {
                iterations: 1_000_000,
                ..d()
            },
            "controller.iterations",
        ),
        (
            NmpcConfig {
                mu_relative: -1e-9,
                ..d()
            },
            "controller.mu_relative",
        ),
        (
            NmpcConfig {
                mu_relative: f64::INFINITY,
                ..d()
            },
            "controller.mu_relative",
        ),
        (NmpcConfig { mu_min: 0.0, ..d() }, "controller.mu_min"),
        (
            NmpcConfig {
                pressure_limits: [6.8e5, 1.2e5],
                ..d()
            },
            "controller.pressure_limits",
        ),
        (
            NmpcConfig {
                pressure_limits: [4e5, 4e5],
                ..d()
            },
            "controller.pressure_limits",
        ),
        (
            NmpcConfig {
                pressure_limits: [f64::NAN, 4e5],
                ..d()
            },
            "controller.pressure_limits",
        ),
        (
            NmpcConfig {
                pressure_limits: [1e5, f64::INFINITY],
                ..d()
            },
            "controller.pressure_limits",
        ),
        (
            NmpcConfig {
                constraint_penalty: Some(-1.0),
                ..d()
            },
            "controller.constraint_penalty",
        ),
        (
            NmpcConfig {
                constraint_penalty: Some(0.0),
                ..d()
            },
            "controller.constraint_penalty",
        ),
        (
            NmpcConfig {
                constraint_penalty: Some(f64::NAN),
                ..d()
            },
            "controller.constraint_penalty",
        ),
        (
            NmpcConfig {
                intermediate_points: vec![0],
                ..d()
            },
            "controller.intermediate_points",
        ),
        (
            NmpcConfig {
                intermediate_points: vec![15],
                ..d()
            },
            "controller.intermediate_points",
        ),
        (
            NmpcConfig {
                intermediate_points: vec![5, 5],
                ..d()
            },
            "controller.intermediate_points",
        ),
        (
            NmpcConfig {
                intermediate_points: vec![10, 5],
                ..d()
            },
            "controller.intermediate_points",
        ),
        (
            NmpcConfig {
                mean_pressure_weight: -1.0,
                ..d()
            },
            "controller.mean_pressure_weight",
        ),
        (
            NmpcConfig {
                mean_pressure_weight: f64::NAN,
                ..d()
            },
            "controller.mean_pressure_weight",
        ),
        (
            NmpcConfig {
                model_mass: 0.0,
                ..d()
            },
            "controller.model_mass",
        ),
        (
            NmpcConfig {
                model_mass: f64::INFINITY,
                ..d()
            },
            "controller.model_mass",
        ),
    ];
    for (cfg, want) in cases {
        assert_eq!(field(Nmpc::new(cfg.clone())), want, "{cfg:?}");
    }
    // Valid corner cases.
    assert!(Nmpc::new(NmpcConfig { horizon: 1, ..d() }).is_ok());
    assert!(Nmpc::new(NmpcConfig {
        intermediate_points: vec![1, 14],
        ..d()
    })
    .is_ok());
    assert!(Nmpc::new(NmpcConfig {
        mu_relative: 0.0,
        ..d()
    })
    .is_ok());
}

fn invalid_field<T: std::fmt::Debug>(r: Result<T, Error>) -> &'static str {
    match r {
        Err(Error::InvalidInput { field, .. }) => field,
        other => panic!("expected InvalidInput, got {other:?}"),
    }
}

#[test]
fn non_finite_input_is_rejected_and_leaves_the_horizon_unchanged() {
    let cfg = NmpcConfig {
        intermediate_points: vec![5],
        ..NmpcConfig::default()
    };
    let m = cfg.horizon;
    let mut c = Nmpc::new(cfg).unwrap();
    let u0 = rest_horizon(0.155, 4e5, m);
    c.reset(&u0).unwrap();
    let good_t = [[0.155, 0.0], [0.156, 0.0]];
    let ua = [4e5, 4e5];
    // One good step so that the horizon and the improved vector are non-trivial.
    c.step([0.155, 0.0], &good_t, ua, 0.0, None).unwrap();
    let before = c.horizon_inputs().to_vec();
    let mut bad_init = u0.clone();
    bad_init[7] = f64::NAN;
    let nan = f64::NAN;
    let inf = f64::INFINITY;
    let cases: Vec<(&str, Result<_, Error>)> = vec![
        ("x0", c.step([nan, 0.0], &good_t, ua, 0.0, None)),
        ("x0", c.step([0.155, inf], &good_t, ua, 0.0, None)),
        (
            "x_target",
            c.step([0.155, 0.0], &[[0.155, 0.0], [nan, 0.0]], ua, 0.0, None),
        ),
        (
            "x_target",
            c.step([0.155, 0.0], &[[0.155, 0.0]], ua, 0.0, None),
        ),
        (
            "u_append",
            c.step([0.155, 0.0], &good_t, [4e5, -inf], 0.0, None),
        ),
        ("f_hat", c.step([0.155, 0.0], &good_t, ua, nan, None)),
        (
            "u_init",
            c.step([0.155, 0.0], &good_t, ua, 0.0, Some(&bad_init)),
        ),
        (
            "u_init",
            c.step([0.155, 0.0], &good_t, ua, 0.0, Some(&u0[..10])),
        ),
    ];
    for (want, r) in cases {
        assert_eq!(invalid_field(r), want);
    }
    assert_eq!(invalid_field(c.reset(&bad_init)), "u");
    assert_eq!(
        c.horizon_inputs(),
        &before[..],
        "horizon changed by rejected input"
    );
    assert_eq!(invalid_field(c.predict([0.1, 0.0], &bad_init, 0.0)), "u");
    assert_eq!(invalid_field(c.predict([0.1, 0.0], &u0, nan)), "f_hat");
    let mut jac = vec![0.0; c.rows() * 2 * m];
    assert_eq!(
        invalid_field(c.jacobian([nan, 0.0], &u0, 0.0, &mut jac)),
        "x0"
    );
    assert_eq!(c.horizon_inputs(), &before[..]);
    // Still works afterwards.
    assert!(c.step([0.155, 0.0], &good_t, ua, 0.0, None).is_ok());
}

/// With Armijo off on the terminal rows, `step` checks finiteness after the arithmetic instead of before.
/// Every non-finite value (NaN, +inf, -inf) in every entry of every argument still gets the error the full
/// check gives, naming its field (the first field first when several are bad), and leaves the horizon
/// unchanged; an overflow from finite input is a solver error.
#[test]
fn armijo_off_names_every_non_finite_argument() {
    let m = 5;
    let mut c = Nmpc::new(NmpcConfig {
        horizon: m,
        armijo: false,
        ..NmpcConfig::default()
    })
    .unwrap();
    let [x0, t, ua] = [[0.155, 0.0], [0.156, 0.0], [4e5, 4e5]];
    assert_eq!(invalid_field(c.step(x0, &[t], ua, 0.0, None)), "u");
    let u0 = rest_horizon(0.155, 4e5, m);
    c.reset(&u0).unwrap();
    c.step(x0, &[t], ua, 0.0, None).unwrap();
    let before = c.horizon_inputs().to_vec();
    let mut cases = 0;
    for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        for i in 0..2 {
            let (mut xb, mut tb, mut ub) = (x0, t, ua);
            xb[i] = bad;
            tb[i] = bad;
            ub[i] = bad;
            assert_eq!(invalid_field(c.step(xb, &[t], ua, 0.0, None)), "x0");
            assert_eq!(invalid_field(c.step(x0, &[tb], ua, 0.0, None)), "x_target");
            assert_eq!(invalid_field(c.step(x0, &[t], ub, 0.0, None)), "u_append");
            // The first field first: x0 before a short u_init, x_target before a bad u_append.
            assert_eq!(
                invalid_field(c.step(xb, &[t], ua, 0.0, Some(&u0[..4]))),
                "x0"
            );
            assert_eq!(invalid_field(c.step(x0, &[tb], ub, 0.0, None)), "x_target");
            cases += 5;
        }
        assert_eq!(invalid_field(c.step(x0, &[t], ua, bad, None)), "f_hat");
        for k in 0..2 * m {
            let mut ui = u0.clone();
            ui[k] = bad;
            assert_eq!(
                invalid_field(c.step(x0, &[t], ua, 0.0, Some(&ui))),
                "u_init"
            );
            assert_eq!(invalid_field(c.step(x0, &[t], ua, bad, Some(&ui))), "f_hat");
            cases += 2;
        }
    }
    assert_eq!(cases, 90);
    assert_eq!(
        invalid_field(c.step(x0, &[t], ua, 0.0, Some(&u0[1..]))),
        "u_init"
    );
    assert_eq!(
        invalid_field(c.step(x0, &[t, t], ua, 0.0, None)),
        "x_target"
    );
    // Finite input whose prediction overflows: the solver's error, not an input's.
    assert!(matches!(
        c.step([1e200, 0.0], &[t], ua, 0.0, None),
        Err(Error::Solver { .. })
    ));
    assert_eq!(c.horizon_inputs(), &before[..], "horizon changed");
    // The same step from u_init as from the equal horizon.
    let mut d = c.clone();
    let a = d.step(x0, &[t], ua, 0.0, Some(&before)).unwrap();
    let b = c.step(x0, &[t], ua, 0.0, None).unwrap();
    assert!(a.error_norm_after.is_nan() && b.error_norm_after.is_nan());
    assert_eq!(format!("{a:?}"), format!("{b:?}"));
    assert_eq!(d.horizon_inputs(), c.horizon_inputs());
    assert_ne!(c.horizon_inputs(), &before[..]);
}

#[test]
fn step_needs_a_horizon_or_u_init() {
    let mut c = Nmpc::new(NmpcConfig::default()).unwrap();
    assert_eq!(
        invalid_field(c.step([0.155, 0.0], &[[0.155, 0.0]], [4e5; 2], 0.0, None)),
        "u"
    );
    let mut c = Nmpc::new(NmpcConfig {
        initialisation: Initialisation::InverseModel,
        ..NmpcConfig::default()
    })
    .unwrap();
    c.reset(&rest_horizon(0.155, 4e5, 15)).unwrap();
    assert_eq!(
        invalid_field(c.step([0.155, 0.0], &[[0.155, 0.0]], [4e5; 2], 0.0, None)),
        "u_init"
    );
}

fn assert_finite_step(c: &mut Nmpc, u0: &[f64], x0: [f64; 2], target: [f64; 2]) {
    c.reset(u0).unwrap();
    let info = c.step(x0, &[target], [4e5, 4e5], 0.0, None).unwrap();
    println!("{info:?}");
    for v in [
        info.error_norm_before,
        info.error_norm_after,
        info.mu,
        info.step_norm,
    ] {
        assert!(v.is_finite(), "{info:?}");
    }
    assert!(info.mu > 0.0);
    assert!(c.improved().iter().all(|v| v.is_finite()));
    assert!(c.horizon_inputs().iter().all(|v| v.is_finite()));
}

#[test]
fn near_singular_s_gives_a_finite_step() {
    // Both model forces' pressure sensitivities ~0: Fbar = 1e-20 m^2 everywhere.
    let model = AxisModel {
        force_map: ForceMap {
            fbar: Cubic([1e-20, 0.0, 0.0, 0.0]),
            f: ForceMap::DATASHEET.f,
        },
        ..AxisModel::NOMINAL
    };
    let mut c = Nmpc::with_model(NmpcConfig::default(), model).unwrap();
    assert_finite_step(&mut c, &[4e5; 30], [0.155, 0.0], [0.16, 0.0]);
    // Exactly zero sensitivities: J = 0, S = 0, only mu remains.
    let model0 = AxisModel {
        force_map: ForceMap {
            fbar: Cubic([1e-300, 0.0, 0.0, 0.0]),
            f: Cubic([0.0; 4]),
        },
        ..AxisModel::NOMINAL
    };
    let mut c = Nmpc::with_model(NmpcConfig::default(), model0).unwrap();
    assert_finite_step(&mut c, &[4e5; 30], [0.155, 0.0], [0.16, 0.0]);
    // The heaviest model mass the schema allows (S 1e-11 of the nominal) and a singular S (M = 1, Euler:
    // position row is zero).
    let mut c = Nmpc::new(NmpcConfig {
        model_mass: 1e4,
        ..NmpcConfig::default()
    })
    .unwrap();
    assert_finite_step(&mut c, &[4e5; 30], [0.155, 0.0], [0.16, 0.0]);
    let mut c = Nmpc::new(NmpcConfig {
        horizon: 1,
        mu_relative: 0.0,
        ..NmpcConfig::default()
    })
    .unwrap();
    assert_finite_step(&mut c, &[4e5; 2], [0.155, 0.0], [0.16, 0.1]);
}

#[test]
fn clamp_shift_and_apply() {
    let cfg = NmpcConfig::default();
    let m = cfg.horizon;
    let mut c = Nmpc::new(cfg).unwrap();
    c.reset(&rest_horizon(0.155, 4e5, m)).unwrap();
    // An unreachable target forces the inputs to the limits.
    let info = c
        .step([0.155, 0.0], &[[0.30, 0.0]], [4.5e5, 3.5e5], 0.0, None)
        .unwrap();
    let v = c.improved().to_vec();
    assert!(v.iter().all(|&p| (1.2e5..=6.8e5).contains(&p)));
    assert!(v.iter().any(|&p| p == 6.8e5 || p == 1.2e5), "{v:?}");
    assert_eq!(info.u_apply, [v[0], v[1]]);
    assert_eq!(info.u_next, [v[2], v[3]]);
    let h = c.horizon_inputs();
    assert_eq!(&h[..2 * m - 2], &v[2..]);
    assert_eq!(&h[2 * m - 2..], &[4.5e5, 3.5e5]);
    // The reported final error is that of the clamped vector.
    let mut e = vec![0.0; c.rows()];
    let n = c
        .errors(
            [0.155, 0.0],
            &v,
            &[[0.30, 0.0]],
            [4.5e5, 3.5e5],
            0.0,
            &mut e,
        )
        .unwrap();
    assert!(
        (n - info.error_norm_after).abs() <= 1e-12 * n,
        "{n} {}",
        info.error_norm_after
    );
}

#[test]
fn predict_is_the_rollout_and_flat_is_vectorised() {
    let c = Nmpc::new(NmpcConfig::default()).unwrap();
    let u = rest_horizon(0.1, 4e5, 15);
    let x = c.predict([0.1, 0.0], &u, 0.0).unwrap();
    assert!((x[0] - 0.1).abs() < 1e-12 && x[1].abs() < 1e-10, "{x:?}");
    let m = AxisModel::NOMINAL;
    let xs = [0.02, 0.1, 0.29];
    let mut out = [0.0; 6];
    desired_pressures_into(&m, &xs, &[1.0], &[4e5, 5e5, 4e5], &[3.0], &mut out).unwrap();
    for (k, &xk) in xs.iter().enumerate() {
        let p = desired_pressures(&m, xk, 1.0, [4e5, 5e5, 4e5][k], 3.0);
        assert_eq!([out[2 * k], out[2 * k + 1]], p);
    }
    assert_eq!(
        invalid_field(desired_pressures_into(
            &m,
            &xs,
            &[1.0, 2.0],
            &[4e5],
            &[0.0],
            &mut out
        )),
        "a"
    );
    assert_eq!(
        invalid_field(desired_pressures_into(
            &m,
            &xs,
            &[1.0],
            &[f64::NAN],
            &[0.0],
            &mut out
        )),
        "p_mean"
    );
}

#[test]
fn penalty_rows_shorten_a_step_that_leaves_the_limits() {
    let run = |penalty: Option<f64>| {
        let cfg = NmpcConfig {
            constraint_penalty: penalty,
            ..NmpcConfig::default()
        };
        let mut c = Nmpc::new(cfg).unwrap();
        c.reset(&rest_horizon(0.155, 4e5, 15)).unwrap();
        // Unreachable in 75 ms: the full step drives the inputs far outside [1.2e5, 6.8e5].
        c.step([0.155, 0.0], &[[0.25, 0.0]], [4e5, 4e5], 0.0, None)
            .unwrap()
    };
    let free = run(None);
    let pen = run(Some(1e-12));
    println!("without penalty: {free:?}\nwith penalty:    {pen:?}");
    assert_eq!(free.step_width, 1.0);
    assert!(pen.step_width < 1.0, "{pen:?}");
}

#[test]
fn rank_deficient_mixed_scale_s_still_gives_a_finite_step() {
    // M = 1 with penalty rows: J is 4 x 2, S = J J^T has rank 2, entries from 1e-14 (velocity row) to 1e10
    // (penalty rows), mu only the 1e-30 floor. Rounding can make S + mu I indefinite; mu is raised then.
    for (w, p) in [(1.0, 7.5e5), (1e3, 9e5), (1e-3, 1.0e5), (1e6, 6.9e5)] {
        let cfg = NmpcConfig {
            horizon: 1,
            mu_relative: 0.0,
            constraint_penalty: Some(w),
            ..NmpcConfig::default()
        };
        let mut c = Nmpc::new(cfg).unwrap();
        c.reset(&[p, 2.0 * 4e5 - p]).unwrap();
        let info = c
            .step([0.155, 0.01], &[[0.155, 0.0]], [4e5, 4e5], 0.0, None)
            .unwrap();
        println!("w={w:e} p={p:e}: {info:?}");
        assert!(
            info.error_norm_after.is_finite() && info.mu.is_finite() && info.step_norm.is_finite()
        );
        assert!(c.improved().iter().all(|v| v.is_finite()));
    }
}
