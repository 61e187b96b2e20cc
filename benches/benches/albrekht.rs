//! The multivariable Lukes / Al'brekht solver (paper eqs. (6)-(12)): solving n = 4, m = 2 at degree 5
//! (Riccati by the matrix sign function + Newton-Kleinman, then the exact recursive coefficient
//! equations), one evaluation of the solved feedback, and one coupled pressure-loop step (both muscles).
#![allow(clippy::expect_used, missing_docs)]

use criterion::{criterion_group, criterion_main, Criterion};
use pm_core::albrekht::{solve, Exponents, Problem, Sparse, StateCost, MAX_STATES};
use pm_core::params::AxisModel;
use pm_core::pressure::{PressureLaw, PressureLoops, PressureOptions};
use std::hint::black_box;

fn t(e: [u8; 4], c: f64) -> (Exponents, f64) {
    let mut x = [0u8; MAX_STATES];
    x[..4].copy_from_slice(&e);
    (x, c)
}

/// Two coupled oscillators with quadratic and cubic terms, inputs on the velocities (one with a
/// state-dependent gain), Q = I, R = diag(1, 2).
fn problem() -> Problem {
    let f: Vec<Sparse> = vec![
        vec![t([0, 1, 0, 0], 1.0)],
        vec![
            t([1, 0, 0, 0], -1.0),
            t([0, 1, 0, 0], -0.2),
            t([0, 0, 1, 0], 0.3),
            t([2, 0, 0, 0], 0.4),
            t([3, 0, 0, 0], -0.3),
        ],
        vec![t([0, 0, 0, 1], 1.0)],
        vec![
            t([1, 0, 0, 0], 0.3),
            t([0, 0, 1, 0], -2.0),
            t([0, 0, 0, 1], -0.1),
            t([1, 0, 1, 0], 0.2),
        ],
    ];
    let g: Vec<Sparse> = vec![
        vec![],
        vec![],
        vec![t([0, 0, 0, 0], 1.0), t([1, 0, 0, 0], 0.2)],
        vec![],
        vec![],
        vec![],
        vec![],
        vec![t([0, 0, 0, 0], 1.0)],
    ];
    let mut q = vec![0.0; 16];
    for i in 0..4 {
        q[i * 4 + i] = 1.0;
    }
    Problem {
        n: 4,
        m: 2,
        f,
        g,
        q: StateCost::Matrix(q),
        r: vec![1.0, 0.0, 0.0, 2.0],
    }
}

fn albrekht(c: &mut Criterion) {
    let p = problem();
    c.bench_function("albrekht_solve/n4_m2_degree5", |b| {
        b.iter(|| solve(black_box(&p), 5).expect("solvable"))
    });
    c.bench_function("albrekht_solve/n4_m2_degree1", |b| {
        b.iter(|| solve(black_box(&p), 1).expect("solvable"))
    });
    let law = solve(&p, 5).expect("solvable");
    let mut u = [0.0; 2];
    let mut k = 0u64;
    c.bench_function("albrekht_eval/n4_m2_degree5", |b| {
        b.iter(|| {
            k += 1;
            let s = 1e-6 * (k % 1000) as f64;
            let x = [0.1 + s, -0.2, 0.05, 0.3 - s];
            law.eval(black_box(&x), &mut u).expect("valid x");
            black_box(u[0] + u[1])
        })
    });
    let opts = PressureOptions {
        law: PressureLaw::Coupled {
            mean_bandwidth: 80.0,
            difference_bandwidth: 160.0,
        },
        ..PressureOptions::default()
    };
    c.bench_function("coupled_pressure/build_grid_degree3", |b| {
        b.iter(|| PressureLoops::new(AxisModel::NOMINAL, black_box(opts)).expect("valid"))
    });
    let mut loops = PressureLoops::new(AxisModel::NOMINAL, opts).expect("valid");
    c.bench_function("coupled_pressure/step_both_muscles", |b| {
        b.iter(|| {
            k += 1;
            let x = 0.1 + 1e-6 * (k % 1000) as f64;
            let o = loops
                .step(
                    black_box([x, 0.1, 4.02e5, 3.97e5]),
                    black_box([4e5, 4e5]),
                    black_box([1e4, -1e4]),
                )
                .expect("valid step");
            black_box(o[0].spool + o[1].spool)
        })
    });
}

criterion_group!(benches, albrekht);
criterion_main!(benches);
