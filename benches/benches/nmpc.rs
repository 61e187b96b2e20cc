//! One NMPC sample (one Gauss-Newton iteration with Armijo, clamp, shift) for M in {5, 10, 15, 30, 60},
//! and at M = 15 each option: penalty rows (38)-(39), 3 intermediate points (40), Heun, inverse-model
//! initialisation (41)-(43).

#![allow(clippy::expect_used)]

use criterion::{criterion_group, criterion_main, Criterion};
use pm_core::flat::desired_pressures;
use pm_core::nmpc::{Discretisation, Initialisation, Nmpc, NmpcConfig};
use pm_core::params::AxisModel;
use pm_core::trajectory::rest_to_rest;
use std::hint::black_box;

/// Rest-to-rest move 0.155 -> 0.02 m in 1 s: (x, v, a) at time t.
fn reference(t: f64) -> (f64, f64, f64) {
    let [p, dp, ddp, _] = rest_to_rest(t);
    let h = 0.02 - 0.155;
    (0.155 + h * p, h * dp, h * ddp)
}

fn bench_one(c: &mut Criterion, name: &str, cfg: NmpcConfig) {
    let model = AxisModel::NOMINAL;
    let (m, ts) = (cfg.horizon, cfg.sample_time);
    let inverse = cfg.initialisation == Initialisation::InverseModel;
    let points: Vec<usize> = cfg.intermediate_points.iter().copied().chain([m]).collect();
    let mut nmpc = Nmpc::new(cfg).expect("valid configuration");
    // A mid-move sample: t_k = 0.3 s, state slightly off the reference.
    let t = 0.3;
    let u0: Vec<f64> = (0..m)
        .flat_map(|i| {
            let (x, _, a) = reference(t + i as f64 * ts);
            desired_pressures(&model, x, a, 4e5, 0.0)
        })
        .collect();
    let targets: Vec<[f64; 2]> = points
        .iter()
        .map(|&i| {
            let (x, v, _) = reference(t + i as f64 * ts);
            [x, v]
        })
        .collect();
    let (xm, _, am) = reference(t + m as f64 * ts);
    let ua = desired_pressures(&model, xm, am, 4e5, 0.0);
    let (x, v, _) = reference(t);
    let x0 = [x + 2e-4, v - 1e-3];
    if std::env::var_os("NMPC_BENCH_VERBOSE").is_some() {
        nmpc.reset(&u0).expect("valid horizon");
        let init = if inverse { Some(&u0[..]) } else { None };
        let info = nmpc.step(x0, &targets, ua, 0.0, init).expect("valid step");
        eprintln!("{name}: {info:?}");
    }
    c.bench_function(name, |b| {
        b.iter(|| {
            // The same sample every time: reset restores the horizon (a 2M copy, included).
            nmpc.reset(&u0).expect("valid horizon");
            let init = if inverse { Some(&u0[..]) } else { None };
            nmpc.step(black_box(x0), black_box(&targets), ua, 0.0, init)
                .expect("valid step")
        })
    });
}

fn nmpc_iteration(c: &mut Criterion) {
    let d = NmpcConfig::default;
    for m in [5usize, 10, 15, 30, 60] {
        bench_one(
            c,
            &format!("nmpc_step/default/M={m}"),
            NmpcConfig { horizon: m, ..d() },
        );
    }
    bench_one(
        c,
        "nmpc_step/penalty/M=15",
        NmpcConfig {
            constraint_penalty: Some(1e-12),
            ..d()
        },
    );
    bench_one(
        c,
        "nmpc_step/3_intermediate_points/M=15",
        NmpcConfig {
            intermediate_points: vec![4, 8, 12],
            ..d()
        },
    );
    bench_one(
        c,
        "nmpc_step/heun/M=15",
        NmpcConfig {
            discretisation: Discretisation::Heun,
            ..d()
        },
    );
    bench_one(
        c,
        "nmpc_step/inverse_model_init/M=15",
        NmpcConfig {
            initialisation: Initialisation::InverseModel,
            ..d()
        },
    );
    bench_one(
        c,
        "nmpc_step/mean_pressure_row/M=15",
        NmpcConfig {
            mean_pressure_weight: 1e-7,
            ..d()
        },
    );
    bench_one(
        c,
        "nmpc_step/armijo_off/M=15",
        NmpcConfig {
            armijo: false,
            ..d()
        },
    );
}

criterion_group!(benches, nmpc_iteration);
criterion_main!(benches);
