//! Acceptance of issue 3, carriage held at 0.155 m on the plant with the 3 ms spool lag: a 2 Hz,
//! 0.5 bar pressure sine is tracked with amplitude ratio in [0.95, 1.05] and a phase lag under 10
//! degrees; a rest-to-rest change 4 -> 5 bar in 0.2 s has a maximum error under 0.05 bar.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

use common::*;
use pm_core::pressure::PressureOptions;
use std::f64::consts::PI;

const W_REF: f64 = 2.0 * PI * 2.0;

fn sine_ref(t: f64) -> [(f64, f64); 2] {
    // Left follows the sine, right the opposite sine (both muscles exercised).
    let (s, c) = (W_REF * t).sin_cos();
    [
        (4e5 + 0.5e5 * s, 0.5e5 * W_REF * c),
        (4e5 - 0.5e5 * s, -0.5e5 * W_REF * c),
    ]
}

fn sine_response(degree: usize) -> [(f64, f64, f64); 2] {
    let opts = PressureOptions {
        lukes_degree: degree,
        ..PressureOptions::default()
    };
    let samples = run(opts, held(), 2.5, sine_ref);
    // Fit after 0.5 s over 4 whole periods.
    let win: Vec<_> = samples.iter().filter(|s| s.t >= 0.5 - 1e-9).collect();
    let t: Vec<f64> = win.iter().map(|s| s.t).collect();
    let mut res = [(0.0, 0.0, 0.0); 2];
    for (i, sign) in [(0usize, 1.0), (1, -1.0)] {
        let y: Vec<f64> = win.iter().map(|s| sign * (s.p[i] - 4e5)).collect();
        let (amp, phase) = fit_fundamental(&t, &y, W_REF);
        let lag_deg = -phase.to_degrees();
        res[i] = (amp / 0.5e5, lag_deg, max_error(&samples, i, 0.5));
    }
    assert!(samples.iter().all(|s| !s.capped[0] && !s.capped[1]));
    res
}

#[test]
fn sine_tracking_amplitude_and_phase() {
    for degree in [3, 1] {
        let r = sine_response(degree);
        for (i, (ratio, lag, emax)) in r.iter().enumerate() {
            println!(
                "sine 2 Hz, degree {degree}, muscle {i}: amplitude ratio {ratio:.5}, phase lag \
                 {lag:.3} deg, max error {:.5} bar",
                emax / 1e5
            );
            assert!((0.95..=1.05).contains(ratio), "amplitude ratio {ratio}");
            assert!(*lag < 10.0 && *lag > -10.0, "phase lag {lag} deg");
        }
    }
}

fn step_ref(t: f64) -> [(f64, f64); 2] {
    let (y, dy) = rest_to_rest((t - 0.1) / 0.2);
    [
        (4e5 + 1e5 * y, 1e5 * dy / 0.2),
        (4e5 - 1e5 * y, -1e5 * dy / 0.2),
    ]
}

#[test]
fn rest_to_rest_4_to_5_bar() {
    for degree in [3, 1] {
        let opts = PressureOptions {
            lukes_degree: degree,
            ..PressureOptions::default()
        };
        let samples = run(opts, held(), 0.6, step_ref);
        for i in 0..2 {
            let e = max_error(&samples, i, 0.0);
            let e_end = (samples.last().unwrap().p[i] - samples.last().unwrap().p_d[i]).abs();
            println!(
                "rest-to-rest 0.2 s, degree {degree}, muscle {i}: max error {:.5} bar, final {:.2e} bar",
                e / 1e5,
                e_end / 1e5
            );
            assert!(e < 0.05e5, "max error {e} Pa");
            assert!(e_end < 1.0, "final error {e_end} Pa");
        }
    }
}
