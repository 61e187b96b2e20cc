//! Acceptance of issue 3, carriage held at 0.155 m on the plant with the 3 ms spool lag: a 2 Hz,
//! 0.5 bar pressure sine is tracked with amplitude ratio in [0.95, 1.05] and a phase lag under 10
//! degrees; a rest-to-rest change 4 -> 5 bar in 0.2 s has a maximum error under 0.05 bar.
//!
//! With the carriage at rest the volume does not change: the drift of the scheduled pressure equation
//! (13) vanishes (`k1 = k2 = 0`), the Lukes law of degree 3 keeps only its linear term, and the degree-1
//! and degree-3 loops give the same run, sample by sample. `pressure_motion.rs` compares the degrees with
//! the carriage moving, where they differ.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

use common::*;
use pm_core::params::SensorParams;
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

fn degree(d: usize) -> PressureOptions {
    PressureOptions {
        lukes_degree: d,
        ..PressureOptions::default()
    }
}

/// Largest |p_a - p_b| over both muscles and every sample of two runs, Pa.
fn largest_difference(a: &[Sample], b: &[Sample]) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .flat_map(|(x, y)| (0..2).map(move |i| (x.p[i] - y.p[i]).abs()))
        .fold(0.0, f64::max)
}

fn sine_response(degree_k: usize, sensors: SensorParams) -> [(f64, f64, f64); 2] {
    let samples = run_measured(degree(degree_k), held(), 2.5, sine_ref, sensors);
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
    let r = sine_response(3, SensorParams::default());
    for (i, (ratio, lag, emax)) in r.iter().enumerate() {
        println!(
            "sine 2 Hz, muscle {i}: amplitude ratio {ratio:.5}, phase lag {lag:.3} deg, max error {:.5} bar",
            emax / 1e5
        );
        assert!((0.95..=1.05).contains(ratio), "amplitude ratio {ratio}");
        assert!(*lag < 10.0 && *lag > -10.0, "phase lag {lag} deg");
    }
}

/// Carriage held: degree 1 and degree 3 give the same pressures, sample by sample, for the sine and the
/// rest-to-rest reference (the nonlinear terms of the law vanish at rest).
#[test]
fn held_carriage_degree_one_and_three_are_the_same_law() {
    for (name, duration, reference) in [
        ("sine", 2.5, sine_ref as fn(f64) -> [(f64, f64); 2]),
        ("rest-to-rest", 0.6, step_ref),
    ] {
        let d1 = run(degree(1), held(), duration, reference);
        let d3 = run(degree(3), held(), duration, reference);
        let diff = largest_difference(&d1, &d3);
        println!("held, {name}: largest |p(degree 1) - p(degree 3)| = {diff:.3e} Pa");
        assert!(diff <= 1e-6, "{name}: {diff} Pa");
    }
}

#[test]
fn sine_tracking_with_the_rig_sensor_noise() {
    // The sensors of the `rig` scenario: 2e-6 m, 1e-3 m/s, 500 Pa.
    let noise = SensorParams {
        position_noise: 2e-6,
        velocity_noise: 1e-3,
        pressure_noise: 500.0,
        seed: 7,
    };
    let r = sine_response(3, noise);
    for (i, (ratio, lag, emax)) in r.iter().enumerate() {
        println!(
            "sine 2 Hz with sensor noise, muscle {i}: amplitude ratio {ratio:.5}, phase lag {lag:.3} deg, \
             max error {:.5} bar",
            emax / 1e5
        );
        assert!((0.95..=1.05).contains(ratio), "amplitude ratio {ratio}");
        assert!(*lag < 10.0 && *lag > -10.0, "phase lag {lag} deg");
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
    let samples = run(degree(3), held(), 0.6, step_ref);
    for i in 0..2 {
        let e = max_error(&samples, i, 0.0);
        let e_end = (samples.last().unwrap().p[i] - samples.last().unwrap().p_d[i]).abs();
        println!(
            "rest-to-rest 0.2 s, muscle {i}: max error {:.5} bar, final {:.2e} bar",
            e / 1e5,
            e_end / 1e5
        );
        assert!(e < 0.05e5, "max error {e} Pa");
        assert!(e_end < 1.0, "final error {e_end} Pa");
    }
}
