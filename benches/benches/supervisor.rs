//! The supervisor's overhead on the fault-free path: one NMPC period (5 consecutive inner samples, one
//! NMPC iteration among them) of the plain `AxisController::step` and of `Supervisor::step` around the
//! same cascade, both replaying the same measurements recorded once from the rig closed loop (rig
//! plant, rig sensor noise), so both go through exactly the states of that loop. The `reset` at the end
//! of the 4 s recording runs untimed.
#![allow(clippy::expect_used, missing_docs)]

use criterion::{criterion_group, criterion_main, Criterion};
use pm_core::cascade::{start_state, AxisController, CascadeConfig, Reference};
use pm_core::params::PlantParams;
use pm_core::plant::Plant;
use pm_core::sensors::{SensorParams, Sensors};
use pm_core::supervisor::{Supervisor, SupervisorConfig};
use pm_core::trajectory::{Move, Moves};
use std::hint::black_box;
use std::time::{Duration, Instant};

const DT: f64 = 1e-3;
const RATIO: usize = 5;

fn workout() -> Reference {
    let moves = [(0.3, 1.0, 0.06), (1.6, 1.0, 0.24), (2.9, 0.8, 0.155)]
        .iter()
        .map(|&(s, d, x)| Move::position(s, d, x))
        .collect();
    Moves::new(0.155, 4e5, moves)
        .expect("valid moves")
        .reference(DT, 4001)
        .expect("valid reference")
}

fn record(r: &Reference) -> Vec<[f64; 4]> {
    let mut plant = Plant::new(PlantParams::RIG).expect("valid plant");
    plant.set_state(start_state(r)).expect("valid state");
    let mut sensors = Sensors::new(SensorParams {
        position_noise: 2e-6,
        velocity_noise: 1e-3,
        pressure_noise: 500.0,
        seed: 1,
    })
    .expect("valid sensors");
    let mut ctrl = AxisController::new(CascadeConfig::default(), r.clone()).expect("valid");
    let mut out = Vec::with_capacity(r.len());
    for k in 0..r.len() {
        let m = sensors.measure(&plant.state());
        if k == 0 {
            ctrl.reset(m).expect("valid reset");
        }
        out.push(m);
        let s = ctrl.step(k as f64 * DT, m).expect("valid step");
        plant.step(s[0], s[1], DT).expect("valid plant step");
    }
    out
}

/// Times `iters` NMPC periods of `step` replaying `meas` (restarting with `reset` untimed).
fn periods(
    iters: u64,
    meas: &[[f64; 4]],
    k: &mut usize,
    mut reset: impl FnMut([f64; 4]),
    mut step: impl FnMut(f64, [f64; 4]) -> [f64; 2],
) -> Duration {
    let mut total = Duration::ZERO;
    for _ in 0..iters {
        if *k + RATIO > meas.len() {
            reset(meas[0]);
            *k = 0;
        }
        let start = Instant::now();
        for _ in 0..RATIO {
            black_box(step(*k as f64 * DT, meas[*k]));
            *k += 1;
        }
        total += start.elapsed();
    }
    total
}

fn bench(c: &mut Criterion) {
    let r = workout();
    let meas = record(&r);
    let mut g = c.benchmark_group("supervisor");
    g.bench_function("cascade_period", |b| {
        let mut ctrl = AxisController::new(CascadeConfig::default(), r.clone()).expect("valid");
        ctrl.reset(meas[0]).expect("valid reset");
        let mut k = 0;
        b.iter_custom(|iters| {
            let c = std::cell::RefCell::new(&mut ctrl);
            periods(
                iters,
                &meas,
                &mut k,
                |m| c.borrow_mut().reset(m).expect("valid reset"),
                |t, m| c.borrow_mut().step(t, m).expect("valid step"),
            )
        });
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
        b.iter_custom(|iters| {
            let c = std::cell::RefCell::new(&mut sup);
            periods(
                iters,
                &meas,
                &mut k,
                |m| c.borrow_mut().reset(m).expect("valid reset"),
                |t, m| c.borrow_mut().step(t, m).expect("valid step"),
            )
        });
        assert_eq!(sup.status().level_max, 0, "the replay is fault-free");
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
