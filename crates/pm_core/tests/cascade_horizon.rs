//! The cascade's horizon and its options in closed loop: intermediate error points with fast pressure
//! loops, the horizon's limits (one refused, the longest run), and the model's rates at rest.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic, missing_docs)]

mod cascade_common;
use cascade_common::{five_seconds, invalid_field, one_move, print_metrics, sim};
use pm_core::cascade::{AxisController, CascadeConfig};
use pm_core::nmpc::NmpcConfig;
use pm_core::params::PlantParams;
use pm_core::params::SensorParams;
use pm_core::pressure::{PressureOptions, PressureTuning};

/// Intermediate error points (40) need fast inner loops. With the default 80 1/s pressure loops, points
/// [1], [5, 10] or [4, 8, 12] make the nominal closed loop diverge into the end stops (measured: max |ex|
/// 206, 188, 169 mm; [12]: 10.6 mm): the minimum-norm correction then sits in the first stages, the
/// pressure loops cannot follow it and the lag destabilises the outer loop (a finding reported by
/// `pm-axis findings`). With 400 1/s pressure loops [5, 10] and [12] track (measured 0.067 and 0.49 mm);
/// [1] diverges there too since the observer uses the estimate after its update (159 mm), and [4, 8, 12]
/// reaches 6.2 mm.
#[test]
fn intermediate_points_track_with_fast_pressure_loops() {
    let run = |points: &[usize], bandwidth: f64| {
        let cfg = CascadeConfig {
            nmpc: NmpcConfig {
                intermediate_points: points.to_vec(),
                ..NmpcConfig::default()
            },
            pressure: PressureOptions {
                tuning: PressureTuning::Bandwidth(bandwidth),
                ..PressureOptions::default()
            },
            ..CascadeConfig::default()
        };
        let o = sim(
            PlantParams::NOMINAL,
            SensorParams::default(),
            cfg,
            five_seconds(),
        );
        print_metrics(
            &format!("nominal, points {points:?}, {bandwidth} 1/s"),
            &o.metrics,
        );
        o.metrics
    };
    let mut failures = Vec::new();
    for points in [vec![5, 10], vec![12]] {
        let m = run(&points, 400.0);
        if m.end_stop_hit || m.max_abs_ex_mm.is_nan() || m.max_abs_ex_mm >= 1.0 {
            failures.push(format!(
                "{points:?}: {:.1} mm, end stop {}",
                m.max_abs_ex_mm, m.end_stop_hit
            ));
        }
    }
    assert!(failures.is_empty(), "{failures:?}");
    // The fast loops are what makes them track: with the default 80 1/s, [5, 10] diverges.
    let slow = run(&[5, 10], 80.0);
    assert!(
        slow.end_stop_hit || slow.max_abs_ex_mm > 50.0,
        "points [5, 10] at 80 1/s: {} mm",
        slow.max_abs_ex_mm
    );
}

/// M = 1 is refused at validation, naming the key: with Euler (45) the predicted position x_1 = x_0 +
/// t_s v_0 does not depend on the inputs, and with Heun the closed loop runs into an end stop (measured
/// on rig: 116 mm; before this check the Euler run hit the end stop at 233.7 mm).
#[test]
fn horizon_of_one_is_refused() {
    for discretisation in [
        pm_core::nmpc::Discretisation::Euler,
        pm_core::nmpc::Discretisation::Heun,
    ] {
        let cfg = CascadeConfig {
            nmpc: NmpcConfig {
                horizon: 1,
                discretisation,
                ..NmpcConfig::default()
            },
            ..CascadeConfig::default()
        };
        assert_eq!(invalid_field(cfg.validate()), "controller.horizon");
        assert_eq!(
            invalid_field(AxisController::new(cfg, five_seconds())),
            "controller.horizon"
        );
    }
}

/// The longest horizon allowed (M = 200, T_P = 1 s) runs to the end with finite predictions.
#[test]
fn longest_horizon_runs() {
    let cfg = CascadeConfig {
        nmpc: NmpcConfig {
            horizon: 200,
            ..NmpcConfig::default()
        },
        ..CascadeConfig::default()
    };
    let o = sim(
        PlantParams::NOMINAL,
        SensorParams::default(),
        cfg,
        five_seconds(),
    );
    print_metrics("nominal, M = 200", &o.metrics);
    assert!(o.metrics.max_abs_ex_mm.is_finite() && !o.metrics.end_stop_hit);
}

/// The model's rates (the supervisor's fault-path prediction) take the disturbance as the observer and
/// the NMPC do, `m dv/dt = F - F_U`: at the pressures (47) holds the carriage with, against an estimated
/// disturbance, the predicted acceleration is zero, and a larger estimate decelerates.
#[test]
fn the_models_rates_hold_still_at_the_flat_pressures_against_the_disturbance() {
    let c = AxisController::new(CascadeConfig::default(), one_move(1.0)).unwrap();
    let m = c.model();
    for (x, f_u) in [(0.1, 40.0), (0.155, -25.0), (0.25, 0.0)] {
        let [p_l, p_r] = pm_core::flat::desired_pressures(m, x, 0.0, 4e5, f_u);
        let a = c.rates([x, 0.0, p_l, p_r], [0.0, 0.0], f_u)[1];
        assert!(a.abs() < 1e-9, "x {x}, F_U {f_u}: a = {a}");
        let more = c.rates([x, 0.0, p_l, p_r], [0.0, 0.0], f_u + 30.0)[1];
        assert!((more + 30.0 / m.mass).abs() < 1e-9, "{more}");
    }
}
