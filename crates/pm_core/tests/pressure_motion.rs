//! Acceptance of issue 3 with the carriage moved along x_S(t) = 0.155 + 0.105 sin(w t),
//! w = 0.3/0.105 rad/s (peak 0.3 m/s), constant 4 bar reference for both muscles: after 0.2 s
//! |p - p_d| < 0.01 bar; with the motion terms off (scheduling at v_S = 0, no motion term in (16)) the
//! error is at least 5 times larger. Degree 1 versus degree 3 (and 5) with the carriage moving, where the
//! law's nonlinear terms are active: the runs differ, the linear part dominates (the errors differ by
//! under 1 %) and each added degree changes the run less than the one before (the series converges).
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

use common::*;
use pm_core::pressure::{PressureOptions, PressureTuning};

const T_END: f64 = 2.5;

fn const_ref(_t: f64) -> [(f64, f64); 2] {
    [(4e5, 0.0), (4e5, 0.0)]
}

fn moving(opts: PressureOptions) -> Vec<Sample> {
    let samples = run(opts, sine_path(T_END + 0.01), T_END, const_ref);
    assert!(samples.iter().all(|s| !s.capped[0] && !s.capped[1]));
    samples
}

fn errors(opts: PressureOptions) -> [f64; 2] {
    let samples = moving(opts);
    [max_error(&samples, 0, 0.2), max_error(&samples, 1, 0.2)]
}

/// Largest |p_a - p_b| over both muscles and every sample of two runs, Pa.
fn largest_difference(a: &[Sample], b: &[Sample]) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .flat_map(|(x, y)| (0..2).map(move |i| (x.p[i] - y.p[i]).abs()))
        .fold(0.0, f64::max)
}

#[test]
fn motion_terms_compensate_the_carriage_motion() {
    let on = errors(PressureOptions::default());
    let off = errors(PressureOptions {
        motion_terms: false,
        ..PressureOptions::default()
    });
    for i in 0..2 {
        println!(
            "moving carriage, muscle {i}: max |p - p_d| after 0.2 s: motion terms on {:.5} bar, \
             off {:.5} bar (ratio {:.1})",
            on[i] / 1e5,
            off[i] / 1e5,
            off[i] / on[i]
        );
        assert!(on[i] < 0.01e5, "with motion terms: {} Pa", on[i]);
        assert!(off[i] >= 5.0 * on[i], "off {} vs on {}", off[i], on[i]);
    }
}

#[test]
fn degree_one_versus_degree_three() {
    let runs: Vec<Vec<Sample>> = [1, 3, 5]
        .iter()
        .map(|&d| {
            moving(PressureOptions {
                lukes_degree: d,
                ..PressureOptions::default()
            })
        })
        .collect();
    let e: Vec<[f64; 2]> = runs
        .iter()
        .map(|s| [max_error(s, 0, 0.2), max_error(s, 1, 0.2)])
        .collect();
    for (d, e) in [1, 3, 5].iter().zip(&e) {
        println!(
            "moving carriage, degree {d}: max |p - p_d| after 0.2 s: left {:.6} Pa, right {:.6} Pa",
            e[0], e[1]
        );
        assert!(e[0] < 0.01e5 && e[1] < 0.01e5, "degree {d}: {e:?} Pa");
    }
    let d13 = largest_difference(&runs[0], &runs[1]);
    let d35 = largest_difference(&runs[1], &runs[2]);
    println!("largest pressure difference: degree 1 vs 3 {d13:.3e} Pa, degree 3 vs 5 {d35:.3e} Pa");
    // Moving, the nonlinear terms act: the runs are not the same (held, they are: pressure_tracking.rs).
    assert!(d13 > 1e-4, "degree 1 vs 3 differ by only {d13} Pa");
    // The linear part dominates: the tracking errors differ by under 1 %.
    for (i, (e3, e1)) in e[1].iter().zip(&e[0]).enumerate() {
        let rel = (e3 - e1).abs() / e1;
        println!(
            "muscle {i}: degree 3 vs 1 error difference {:.3e} Pa ({rel:.2e} relative)",
            e3 - e1
        );
        assert!(rel < 0.01, "muscle {i}: relative difference {rel}");
    }
    // The series converges: degree 5 changes the run less than degree 3 did.
    assert!(d35 < d13, "degree 3 vs 5 {d35} Pa, degree 1 vs 3 {d13} Pa");
}

#[test]
fn constant_weights_option_also_tracks() {
    // q, r for pressure in bar and u in bar m^3/s: sqrt(q/r) is the static gain (m^3/s per bar).
    let g0: f64 = 1.26
        / (4.886e-4 + 2.620e-3 * 0.155 - 2.822e-3 * 0.155 * 0.155 - 3.786e-4 * 0.155f64.powi(3))
        / 0.99;
    let k = 80.0 / g0;
    let e = errors(PressureOptions {
        tuning: PressureTuning::Weights { q: k * k, r: 1.0 },
        ..PressureOptions::default()
    });
    println!(
        "moving carriage, constant weights: {:.5} / {:.5} bar",
        e[0] / 1e5,
        e[1] / 1e5
    );
    assert!(e[0] < 0.01e5 && e[1] < 0.01e5);
}
