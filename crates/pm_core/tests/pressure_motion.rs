//! Acceptance of issue 3 with the carriage moved along x_S(t) = 0.155 + 0.105 sin(w t),
//! w = 0.3/0.105 rad/s (peak 0.3 m/s), constant 4 bar reference for both muscles: after 0.2 s
//! |p - p_d| < 0.01 bar; with the motion terms off (scheduling at v_S = 0, no motion term in (16)) the
//! error is at least 5 times larger. Degree 1 versus degree 3 errors are printed.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

use common::*;
use pm_core::pressure::{PressureOptions, PressureTuning};

const T_END: f64 = 2.5;

fn const_ref(_t: f64) -> [(f64, f64); 2] {
    [(4e5, 0.0), (4e5, 0.0)]
}

fn errors(opts: PressureOptions) -> [f64; 2] {
    let samples = run(opts, sine_path(T_END + 0.01), T_END, const_ref);
    assert!(samples.iter().all(|s| !s.capped[0] && !s.capped[1]));
    [max_error(&samples, 0, 0.2), max_error(&samples, 1, 0.2)]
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
    let mut all = Vec::new();
    for degree in [1, 3, 5] {
        let e = errors(PressureOptions {
            lukes_degree: degree,
            ..PressureOptions::default()
        });
        println!(
            "moving carriage, degree {degree}: max |p - p_d| after 0.2 s: left {:.4} Pa, right {:.4} Pa",
            e[0], e[1]
        );
        all.push(e);
    }
    for e in &all {
        assert!(e[0] < 0.01e5 && e[1] < 0.01e5);
    }
    println!(
        "degree 3 - degree 1 max-error difference: left {:.3e} Pa, right {:.3e} Pa",
        all[1][0] - all[0][0],
        all[1][1] - all[0][1]
    );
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
