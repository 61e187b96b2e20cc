//! One inner-loop step of one muscle (paper §3, §5.2): gain scheduling (13), expansion (14), Lukes
//! recursion, feedforward (16) and the inverse valve characteristic. Degree 3 (the paper) and 1.
#![allow(clippy::expect_used, missing_docs)]

use criterion::{criterion_group, criterion_main, Criterion};
use pm_core::lukes::ScalarLaw;
use pm_core::model::Side;
use pm_core::params::AxisModel;
use pm_core::pressure::{PressureController, PressureOptions};
use std::hint::black_box;

fn pressure_step(c: &mut Criterion) {
    for degree in [3usize, 1] {
        let opts = PressureOptions {
            lukes_degree: degree,
            ..PressureOptions::default()
        };
        let mut ctl =
            PressureController::new(AxisModel::NOMINAL, Side::Left, opts).expect("valid options");
        let mut k = 0u64;
        c.bench_function(&format!("pressure_step/degree_{degree}"), |b| {
            b.iter(|| {
                k += 1;
                let x = 0.1 + 1e-6 * (k % 1000) as f64;
                let o = ctl
                    .step(
                        black_box(x),
                        black_box(0.1),
                        black_box(4.02e5),
                        black_box(4e5),
                        black_box(1e4),
                    )
                    .expect("valid step");
                black_box(o.spool)
            })
        });
    }
    let f = [0.0, -0.3, 0.1, 0.02];
    let g = [1.26, -0.5, 0.2];
    c.bench_function("lukes_recursion/degree_3", |b| {
        b.iter(|| {
            ScalarLaw::solve(black_box(&f), black_box(&g), 2.0, 0.5, 3)
                .expect("valid law")
                .eval(black_box(0.2))
        })
    });
}

criterion_group!(benches, pressure_step);
criterion_main!(benches);
