//! The supervisor's overhead on the fault-free path: one NMPC period (5 consecutive inner samples, one
//! NMPC iteration among them) of the plain `AxisController::step` and of `Supervisor::step` around the
//! same cascade, both replaying the same measurements recorded once from the rig closed loop (rig
//! plant, rig sensor noise), so both go through exactly the states of that loop. The `reset` at the end
//! of the 4 s recording runs untimed.
#![allow(clippy::expect_used, missing_docs)]

use criterion::{criterion_group, criterion_main, Criterion};
use pm_core::cascade::{AxisController, CascadeConfig};
use pm_core::runner::Controller;
use pm_core::supervisor::{Supervisor, SupervisorConfig};
use std::hint::black_box;
use std::time::{Duration, Instant};

mod replay;
use replay::{record, workout, DT, RATIO};

/// Times `iters` NMPC periods of `ctrl` replaying `meas` (restarting with `reset` untimed).
fn periods<C: Controller>(iters: u64, meas: &[[f64; 4]], k: &mut usize, ctrl: &mut C) -> Duration {
    let mut total = Duration::ZERO;
    for _ in 0..iters {
        if *k + RATIO > meas.len() {
            ctrl.reset(meas[0]).expect("valid reset");
            *k = 0;
        }
        let start = Instant::now();
        for _ in 0..RATIO {
            black_box(ctrl.step(*k as f64 * DT, meas[*k]).expect("valid step"));
            *k += 1;
        }
        total += start.elapsed();
    }
    total
}

fn bench(c: &mut Criterion) {
    let r = workout();
    let meas = record(&CascadeConfig::default(), &r);
    let mut g = c.benchmark_group("supervisor");
    g.bench_function("cascade_period", |b| {
        let mut ctrl = AxisController::new(CascadeConfig::default(), r.clone()).expect("valid");
        ctrl.reset(meas[0]).expect("valid reset");
        let mut k = 0;
        b.iter_custom(|iters| periods(iters, &meas, &mut k, &mut ctrl));
    });
    g.bench_function("supervised_period", |b| {
        let mut sup = Supervisor::new(
            SupervisorConfig::default(),
            CascadeConfig::default(),
            r.clone(),
        )
        .expect("valid");
        sup.reset(meas[0]).expect("valid reset");
        let mut k = 0;
        b.iter_custom(|iters| periods(iters, &meas, &mut k, &mut sup));
        assert_eq!(sup.status().level_max, 0, "the replay is fault-free");
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
