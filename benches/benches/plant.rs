//! One RK4 plant integration step, nominal and rig parameter sets.
#![allow(clippy::expect_used, missing_docs)]

use criterion::{criterion_group, criterion_main, Criterion};
use pm_core::params::PlantParams;
use pm_core::plant::Plant;
use std::hint::black_box;

fn plant_step(c: &mut Criterion) {
    for (name, params) in [("nominal", PlantParams::NOMINAL), ("rig", PlantParams::RIG)] {
        let mut plant = Plant::new(params).expect("valid parameters");
        // One step of 1e-4 s, the default before it became 1e-3 s: the same trajectory (and the same
        // friction branches) as the earlier runs of this bench.
        let h = 1e-4;
        let mut k = 0u64;
        c.bench_function(&format!("plant_rk4_step/{name}"), |b| {
            b.iter(|| {
                k += 1;
                let s = if (k / 2000) % 2 == 0 { 0.3 } else { -0.3 };
                plant
                    .step(black_box(s), black_box(-s), black_box(h))
                    .expect("valid step");
            })
        });
    }
}

criterion_group!(benches, plant_step);
criterion_main!(benches);
