//! The coupled H2 pressure law (`PressureLaw::Coupled`, the multivariable Lukes method (6)-(12) in error
//! coordinates) against the paper's two scalar laws (13)-(15): its linear structure, and the closed loop
//! on the `rig` scenario (martens force map, friction, 3 ms spool lag, the rig's sensor noise, the paper's
//! trajectory). `cargo test --release -p pm_core --test albrekht_pressure -- --nocapture` prints the
//! comparison.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod cascade_common;

use cascade_common::{mv_p, mv_x, reference, DT};
use pm_core::albrekht::solve;
use pm_core::cascade::CascadeConfig;
use pm_core::metrics::Metrics;
use pm_core::model::Side;
use pm_core::params::SensorParams;
use pm_core::params::{AxisModel, PlantParams};
use pm_core::pressure::{
    error_problem, CoupledLaw, PressureLaw, PressureOptions, PressureTuning, ScheduledLaw,
};
use pm_core::scenario::SimConfig;
use pm_core::simulation::simulate;
use pm_core::trajectory::Reference;

/// The `rig` scenario's trajectory: the `paper` preset (shaped like the paper's Fig. 4).
fn paper_reference() -> Reference {
    let moves = [
        mv_x(1.0, 1.0, 0.02),
        mv_x(3.0, 1.5, 0.29),
        mv_x(5.5, 1.5, 0.02),
        mv_x(8.0, 1.0, 0.155),
        mv_p(10.0, 1.0, 5e5),
        mv_x(12.0, 0.3, 0.135),
        mv_x(13.0, 0.3, 0.115),
        mv_x(14.0, 0.3, 0.095),
        mv_x(15.0, 0.6, 0.155),
        mv_p(16.6, 1.0, 4e5),
        mv_x(18.6, 1.0, 0.05),
        mv_x(20.6, 1.0, 0.25),
        mv_x(22.6, 1.0, 0.08),
        mv_x(24.6, 1.0, 0.2),
        mv_x(26.6, 0.8, 0.155),
    ];
    // Duration as the scenario's default: the end of the last move + 2 s.
    reference(0.155, 4e5, &moves, 29.4)
}

/// What a run measured: the metrics and the spool travel (sum of |change| of both spool commands over
/// the NMPC-rate record, a measure of valve activity).
#[derive(Debug, Clone, Copy)]
struct Run {
    metrics: Metrics,
    spool_travel: f64,
}

fn rig(law: PressureLaw) -> Run {
    rig_with(law, PressureTuning::Bandwidth(80.0))
}

fn rig_with(law: PressureLaw, tuning: PressureTuning) -> Run {
    let r = paper_reference();
    let cfg = SimConfig {
        record_interval: 5e-3,
        effects: pm_core::params::LoopEffects::NONE,
        supervisor: Default::default(),
        faults: Vec::new(),
        plant: PlantParams::RIG,
        sensors: SensorParams {
            position_noise: 2e-6,
            velocity_noise: 1e-3,
            pressure_noise: 500.0,
            seed: 0,
        },
        controller: CascadeConfig {
            pressure: PressureOptions {
                law,
                tuning,
                ..PressureOptions::default()
            },
            ..CascadeConfig::default()
        },
        duration: (r.samples().expect("sampled reference") - 1) as f64 * DT,
    };
    let out = simulate(&cfg, r).unwrap();
    let travel = |s: &[f64]| s.windows(2).map(|w| (w[1] - w[0]).abs()).sum::<f64>();
    Run {
        metrics: out.metrics,
        spool_travel: travel(&out.valve_l) + travel(&out.valve_r),
    }
}

fn show(name: &str, run: &Run) {
    let m = &run.metrics;
    println!(
        "{name}: max|ex| {:.4} mm, rms|ex| {:.4} mm, max|ep| {:.5} bar, ss|ex| {:.5} mm, ss|ep| {:.6} bar, spool travel {:.1}, end stop {}",
        m.max_abs_ex_mm, m.rms_ex_mm, m.max_abs_ep_bar, m.ss_abs_ex_mm, m.ss_abs_ep_bar, run.spool_travel, m.end_stop_hit
    );
}

#[test]
fn rig_comparison() {
    let scalar = rig(PressureLaw::Scalar);
    show("scalar laws (paper), bandwidth 80/s", &scalar);
    let scalar160 = rig_with(PressureLaw::Scalar, PressureTuning::Bandwidth(160.0));
    show("scalar laws (paper), bandwidth 160/s", &scalar160);
    // The local bandwidth of the paper's law about its operating point: it is designed at p = 0.
    for p_d in [2e5, 4e5, 6e5] {
        let law = ScheduledLaw::new(
            &AxisModel::NOMINAL,
            Side::Left,
            0.155,
            0.0,
            PressureTuning::Bandwidth(80.0),
            3,
        )
        .unwrap();
        let h = 1.0;
        let slope = (law.feedback(p_d + h) - law.feedback(p_d - h)) / (2.0 * h);
        let s = &law.schedule;
        let sigma = -s.n * slope / (s.k3 + s.k4 * p_d);
        println!(
            "scalar law, x_S = 0.155 m, v_S = 0: local bandwidth at p_d = {:.0} bar: {sigma:.1}/s",
            p_d * 1e-5
        );
    }
    let mut coupled = Vec::new();
    for (sm, sd) in [
        (80.0, 80.0),
        (160.0, 160.0),
        (40.0, 160.0),
        (80.0, 160.0),
        (160.0, 80.0),
        (80.0, 240.0),
    ] {
        let m = rig(PressureLaw::Coupled {
            mean_bandwidth: sm,
            difference_bandwidth: sd,
        });
        show(&format!("coupled, sigma_M {sm}/s, sigma_D {sd}/s"), &m);
        assert!(!m.metrics.end_stop_hit);
        coupled.push(((sm, sd), m));
    }
    let m = |key: (f64, f64)| {
        coupled
            .iter()
            .find(|(k, _)| *k == key)
            .map(|(_, m)| m.metrics)
            .unwrap()
    };
    let (scalar, scalar160) = (scalar.metrics, scalar160.metrics);
    // The measured findings. (1) Weighting the force (difference) error twice as fast as the mean error
    // halves the largest position error of the paper's laws and lowers the largest mean-pressure error.
    let better = m((80.0, 160.0));
    assert!(better.max_abs_ex_mm < 0.75 * scalar.max_abs_ex_mm);
    assert!(better.rms_ex_mm < 0.75 * scalar.rms_ex_mm);
    assert!(better.max_abs_ep_bar < scalar.max_abs_ep_bar);
    // (2) The position gain is that of a faster difference loop: the paper's laws at 160/s track the
    // position as well; what the coupling adds is the slower mean loop, with a smaller largest
    // mean-pressure error than both loops at 160/s.
    assert!((better.max_abs_ex_mm - scalar160.max_abs_ex_mm).abs() < 0.1 * scalar160.max_abs_ex_mm);
    assert!(better.max_abs_ep_bar < 0.9 * scalar160.max_abs_ep_bar);
    assert!(better.max_abs_ep_bar < 0.9 * m((160.0, 160.0)).max_abs_ep_bar);
}

/// The linear part of the coupled law: `w = -K e` with `K = sqrt(Q)`, i.e. the mean error decays with
/// `sigma_M` and the difference with `sigma_D`, whatever the operating point.
#[test]
fn coupled_law_separates_mean_and_difference_bandwidths() {
    let law = CoupledLaw::new(&AxisModel::NOMINAL, 50.0, 200.0, 3).unwrap();
    for rho in [[0.0, 0.0], [0.02, 0.005], [0.01, 0.024]] {
        let h = 1e-6;
        let mut k = [[0.0; 2]; 2];
        for j in 0..2 {
            let mut e = [0.0; 2];
            e[j] = h;
            let wp = law.rate_inputs(rho, e);
            e[j] = -h;
            let wm = law.rate_inputs(rho, e);
            for i in 0..2 {
                k[i][j] = -(wp[i] - wm[i]) / (2.0 * h);
            }
        }
        let (d, o) = (0.5 * (50.0 + 200.0), 0.5 * (50.0 - 200.0));
        for (i, row) in k.iter().enumerate() {
            for (j, &kij) in row.iter().enumerate() {
                let exact = if i == j { d } else { o };
                assert!(
                    (kij - exact).abs() < 1e-6 * d,
                    "rho {rho:?}: K[{i}][{j}] = {kij}, expected {exact}"
                );
            }
        }
    }
}

/// With equal bandwidths the cost does not couple the loops: the law is two scalar laws (each the
/// scalar Lukes law of `de/dt = w / (1 + rho e)` with `q = sigma^2`, `r = 1`).
#[test]
fn equal_bandwidths_decouple_into_scalar_laws() {
    let rho = [0.02, 0.011];
    let law = solve(&error_problem(rho, 80.0, 80.0, 5), 5).unwrap();
    for (ix, e) in law.feedback_exponents().iter().enumerate() {
        for j in 0..2 {
            let c = law.feedback_coefficients()[ix * 2 + j];
            let other = 1 - j;
            if e[other] != 0 {
                assert!(c.abs() < 1e-9, "{e:?}, input {j}: {c}");
                continue;
            }
            let g: Vec<f64> = (0..6).map(|k| (-rho[j]).powi(k)).collect();
            let scalar = pm_core::lukes::ScalarLaw::solve(&[0.0], &g, 6400.0, 1.0, 5).unwrap();
            let exact = scalar.feedback()[e[j] as usize];
            assert!(
                (c - exact).abs() < 1e-9 * 80.0,
                "{e:?}, input {j}: {c} vs {exact}"
            );
        }
    }
}

/// Between the grid nodes the interpolated law is the law solved at the operating point (the
/// dependence on `rho` is smooth and weak).
#[test]
fn grid_interpolation_matches_the_law_solved_at_the_operating_point() {
    let law = CoupledLaw::new(&AxisModel::NOMINAL, 80.0, 160.0, 3).unwrap();
    // rho = k4 / (k3 + k4 p_d) in 1/bar lies within [0, rho(p = 0)].
    let m = AxisModel::NOMINAL;
    let rho_max = 1e5 * (1.0 + m.n) * m.volume.b1 / m.volume.b0;
    for frac in [[0.54, 0.23], [0.96, 0.05], [0.17, 0.79]] {
        let rho = frac.map(|f| f * rho_max);
        let exact = solve(&error_problem(rho, 80.0, 160.0, 3), 3).unwrap();
        for e in [[0.3, -0.2], [-0.5, -0.4], [0.05, 0.5]] {
            let w = law.rate_inputs(rho, e);
            let mut u = [0.0; 2];
            exact.eval(&e, &mut u).unwrap();
            for i in 0..2 {
                let rel = (w[i] - u[i]).abs() / u[0].abs().max(u[1].abs());
                println!(
                    "rho {rho:?}, e {e:?}: w_{i} {:.6} vs {:.6}, relative {rel:.2e}",
                    w[i], u[i]
                );
                assert!(rel < 1e-6, "rho {rho:?}, e {e:?}: {} vs {}", w[i], u[i]);
            }
        }
    }
}
