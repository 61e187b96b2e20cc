//! The cascade controller (paper §5) in closed loop with the plant: tracking, input checks that
//! leave the controller as it was, the time contract of `step`, determinism, the disturbance observer's
//! effect on the rig and the accuracy of the plant integration.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic, missing_docs)]

mod cascade_common;
use cascade_common::{
    five_seconds, invalid_field, measure, one_move, print_metrics, rig_sensors, sim, start_plant,
    DT,
};
use pm_core::cascade::{AxisController, CascadeConfig};
use pm_core::params::PlantParams;
use pm_core::params::SensorParams;
use pm_core::plant::Plant;
use pm_core::simulation::SimOutput;
use pm_core::trajectory::Reference;

/// A controller and its plant after `steps` closed-loop inner samples (noise-free measurements).
fn warm(
    cfg: CascadeConfig,
    params: PlantParams,
    r: Reference,
    steps: usize,
) -> (AxisController, Plant) {
    let mut plant = start_plant(params, &r);
    let mut c = AxisController::new(cfg, r).unwrap();
    c.reset(measure(&plant)).unwrap();
    for k in 0..steps {
        let s = c.step(k as f64 * DT, measure(&plant)).unwrap();
        plant.step(s[0], s[1], DT).unwrap();
    }
    (c, plant)
}

/// `a` and `b` agree in every field, work buffers included, bit for bit (Debug prints every f64 so
/// that it reads back exactly): the strongest form of "the call changed nothing".
fn assert_same_state(a: &AxisController, b: &AxisController) {
    assert!(
        format!("{a:?}") == format!("{b:?}"),
        "the controller's state changed"
    );
}

/// Runs `a` and `b` (which must be in the same state) `n` more closed-loop samples, each with its own copy
/// of `plant`, and asserts bit-identical commands and diagnostics throughout.
fn assert_same_future(a: &mut AxisController, b: &mut AxisController, plant: &Plant, n: usize) {
    assert_eq!(a.next_index(), b.next_index());
    assert_eq!(
        format!("{:?}", a.diagnostics()),
        format!("{:?}", b.diagnostics())
    );
    let (mut pa, mut pb) = (plant.clone(), plant.clone());
    for _ in 0..n {
        let k = a.next_index();
        let t = k as f64 * DT;
        let sa = a.step(t, measure(&pa)).unwrap();
        let sb = b.step(t, measure(&pb)).unwrap();
        assert_eq!(sa.map(f64::to_bits), sb.map(f64::to_bits), "step {k}");
        assert_eq!(
            format!("{:?}", a.diagnostics()),
            format!("{:?}", b.diagnostics()),
            "step {k}"
        );
        pa.step(sa[0], sa[1], DT).unwrap();
        pb.step(sb[0], sb[1], DT).unwrap();
    }
}

fn bits(v: &[f64]) -> Vec<u64> {
    v.iter().map(|x| x.to_bits()).collect()
}

/// Every recorded array and the metrics agree bit for bit.
fn assert_identical(a: &SimOutput, b: &SimOutput) {
    for (name, x, y) in [
        ("t", &a.t, &b.t),
        ("x", &a.x, &b.x),
        ("v", &a.v, &b.v),
        ("p_l", &a.p_l, &b.p_l),
        ("p_r", &a.p_r, &b.p_r),
        ("x_ref", &a.x_ref, &b.x_ref),
        ("p_mean_ref", &a.p_mean_ref, &b.p_mean_ref),
        ("f_hat", &a.f_hat, &b.f_hat),
        ("valve_l", &a.valve_l, &b.valve_l),
        ("valve_r", &a.valve_r, &b.valve_r),
        ("nmpc_error", &a.nmpc_error, &b.nmpc_error),
        ("p_l_des", &a.p_l_des, &b.p_l_des),
        ("p_r_des", &a.p_r_des, &b.p_r_des),
    ] {
        assert_eq!(bits(x), bits(y), "array {name}");
    }
    assert_eq!(format!("{:?}", a.metrics), format!("{:?}", b.metrics));
}

/// (a) Nominal plant, no noise, one move 0.155 -> 0.10 m in 1 s: the position error after 0.5 s stays
/// far below 1 mm (measured 0.0715 mm; regression bound 0.15 mm).
#[test]
fn nominal_closed_loop_tracks_one_move() {
    let o = sim(
        PlantParams::NOMINAL,
        SensorParams::default(),
        CascadeConfig::default(),
        one_move(3.0),
    );
    let m = o.metrics;
    print_metrics("nominal, one move", &m);
    assert_eq!(o.t.len(), 600);
    assert!(!m.end_stop_hit);
    assert!(m.max_abs_ex_mm < 1.0, "{}", m.max_abs_ex_mm);
    assert!(m.max_abs_ex_mm < 0.15, "regression: {}", m.max_abs_ex_mm);
    assert!(m.rms_ex_mm < 0.06, "{}", m.rms_ex_mm);
    // The mean pressure is held at 4 bar through the move and at rest.
    assert!(m.max_abs_ep_bar < 1e-3, "{}", m.max_abs_ep_bar);
    assert!(m.ss_abs_ex_mm < 1e-2, "{}", m.ss_abs_ex_mm);
    // The reference really moved: the carriage ends near 0.10 m.
    let x_end = o.x[o.x.len() - 1];
    assert!((x_end - 0.10).abs() < 1e-4, "{x_end}");
}

/// Measurements that are not finite, field by field, and grossly out of range.
fn bad_measurements(good: [f64; 4]) -> Vec<([f64; 4], &'static str)> {
    let names = [
        "measurement.x_S",
        "measurement.v_S",
        "measurement.p_l",
        "measurement.p_r",
    ];
    let mut out = Vec::new();
    for (i, name) in names.iter().enumerate() {
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            let mut m = good;
            m[i] = bad;
            out.push((m, *name));
        }
    }
    let range: [(usize, f64); 11] = [
        (0, 0.31 + 0.1 + 1e-3),
        (0, -0.1 - 1e-3),
        (0, 5.0),
        (1, 20.5),
        (1, -100.0),
        (2, 0.0),
        (2, -4e5),
        (2, 2.5e6),
        (3, 0.0),
        (3, -1.0),
        (3, 1e7),
    ];
    for (i, bad) in range {
        let mut m = good;
        m[i] = bad;
        out.push((m, names[i]));
    }
    out
}

/// (b) Every bad measurement is `InvalidInput` naming its field, at an NMPC sample and between two, and
/// the controller goes on exactly like a clone that never saw the bad call.
#[test]
fn bad_measurements_are_rejected_and_change_nothing() {
    for warm_steps in [1200usize, 1203] {
        let (ctrl, plant) = warm(
            CascadeConfig::default(),
            PlantParams::NOMINAL,
            one_move(3.0),
            warm_steps,
        );
        let t = ctrl.next_index() as f64 * DT;
        let good = measure(&plant);
        let cases = bad_measurements(good);
        for (bad, field) in &cases {
            let mut c = ctrl.clone();
            let mut twin = ctrl.clone();
            assert_eq!(invalid_field(c.step(t, *bad)), *field, "{bad:?}");
            assert_same_state(&c, &twin);
            assert_same_future(&mut c, &mut twin, &plant, 12);
        }
        println!(
            "{} bad measurements rejected at step {warm_steps}",
            cases.len()
        );
    }
}

/// Positions a little outside the stroke are measurement noise, not errors.
#[test]
fn noise_near_the_stroke_ends_passes() {
    let (ctrl, plant) = warm(
        CascadeConfig::default(),
        PlantParams::NOMINAL,
        one_move(3.0),
        10,
    );
    let t = ctrl.next_index() as f64 * DT;
    let good = measure(&plant);
    for x in [-0.002, 0.312, -0.1, 0.41] {
        let mut c = ctrl.clone();
        let s = c.step(t, [x, good[1], good[2], good[3]]).unwrap();
        assert!(s.iter().all(|u| u.is_finite() && u.abs() <= 1.0), "{s:?}");
    }
}

/// (b) `reset` checks its measurement the same way and on error changes nothing.
#[test]
fn bad_reset_measurement_changes_nothing() {
    let r = one_move(3.0);
    let plant = start_plant(PlantParams::NOMINAL, &r);
    let good = measure(&plant);
    // Before any reset: a bad reset does not start the controller.
    let mut fresh = AxisController::new(CascadeConfig::default(), r.clone()).unwrap();
    for (bad, field) in bad_measurements(good) {
        assert_eq!(invalid_field(fresh.reset(bad)), field, "{bad:?}");
        assert_eq!(invalid_field(fresh.step(0.0, good)), "reset");
    }
    // While running.
    let (ctrl, plant) = warm(CascadeConfig::default(), PlantParams::NOMINAL, r, 1100);
    let good = measure(&plant);
    for (bad, field) in bad_measurements(good) {
        let mut c = ctrl.clone();
        let mut twin = ctrl.clone();
        assert_eq!(invalid_field(c.reset(bad)), field, "{bad:?}");
        assert_same_state(&c, &twin);
        assert_same_future(&mut c, &mut twin, &plant, 7);
    }
}

/// (c) A step before `reset` is `InvalidInput`; it leaves the controller unstarted and unchanged.
#[test]
fn step_before_reset_is_an_error() {
    let r = one_move(3.0);
    let plant = start_plant(PlantParams::NOMINAL, &r);
    let meas = measure(&plant);
    let mut c = AxisController::new(CascadeConfig::default(), r.clone()).unwrap();
    let mut twin = c.clone();
    for t in [0.0, DT, f64::NAN] {
        assert_eq!(invalid_field(c.step(t, meas)), "reset");
    }
    assert_eq!(c.next_index(), 0);
    assert_same_state(&c, &twin);
    c.reset(meas).unwrap();
    twin.reset(meas).unwrap();
    assert_same_future(&mut c, &mut twin, &plant, 30);
}

/// (c) A time that is not the next inner sample (out of order, repeated, skipping one, off the grid,
/// not finite) is `InvalidInput` on "t" and changes nothing; checked at an NMPC sample and between.
#[test]
fn times_out_of_order_repeated_or_skipping_are_rejected() {
    for warm_steps in [1000usize, 1002] {
        let (ctrl, plant) = warm(
            CascadeConfig::default(),
            PlantParams::NOMINAL,
            one_move(3.0),
            warm_steps,
        );
        let k = ctrl.next_index() as f64;
        assert_eq!(k as usize, warm_steps);
        let meas = measure(&plant);
        let cases = [
            ("repeated", (k - 1.0) * DT),
            ("out of order", (k - 2.0) * DT),
            ("back to the start", 0.0),
            ("negative", -DT),
            ("skips one sample", (k + 1.0) * DT),
            ("skips many", (k + 100.0) * DT),
            ("off the grid (+half)", (k + 0.5) * DT),
            ("off the grid (-1 us)", k * DT - 1e-6),
            ("NaN", f64::NAN),
            ("+inf", f64::INFINITY),
            ("-inf", f64::NEG_INFINITY),
        ];
        for (name, t) in cases {
            let mut c = ctrl.clone();
            let mut twin = ctrl.clone();
            assert_eq!(invalid_field(c.step(t, meas)), "t", "{name}: t = {t}");
            // A bad time with a bad measurement is still a time error (and changes nothing).
            assert_eq!(
                invalid_field(c.step(t, [f64::NAN; 4])),
                "t",
                "{name}: t = {t}"
            );
            assert_same_state(&c, &twin);
            assert_same_future(&mut c, &mut twin, &plant, 6);
        }
    }
}

/// After a step at `k`, `k + 1` is expected; after `reset`, 0 again.
#[test]
fn reset_restarts_the_clock() {
    let (mut c, plant) = warm(
        CascadeConfig::default(),
        PlantParams::NOMINAL,
        one_move(3.0),
        37,
    );
    assert_eq!(c.next_index(), 37);
    c.reset(measure(&plant)).unwrap();
    assert_eq!(c.next_index(), 0);
    assert_eq!(invalid_field(c.step(37.0 * DT, measure(&plant))), "t");
    c.step(0.0, measure(&plant)).unwrap();
    assert_eq!(c.next_index(), 1);
}

/// (d) The same configuration and reference give bit-identical runs; so does a controller that is reset
/// after a run, compared with a fresh one.
#[test]
fn runs_are_deterministic() {
    let a = sim(
        PlantParams::RIG,
        SensorParams::default(),
        CascadeConfig::default(),
        five_seconds(),
    );
    let b = sim(
        PlantParams::RIG,
        SensorParams::default(),
        CascadeConfig::default(),
        five_seconds(),
    );
    assert_identical(&a, &b);

    // A used controller, reset, behaves exactly like a fresh one.
    let r = five_seconds();
    let (mut used, _) = warm(CascadeConfig::default(), PlantParams::RIG, r.clone(), 2345);
    let plant = start_plant(PlantParams::RIG, &r);
    let mut fresh = AxisController::new(CascadeConfig::default(), r).unwrap();
    used.reset(measure(&plant)).unwrap();
    fresh.reset(measure(&plant)).unwrap();
    assert_same_future(&mut used, &mut fresh, &plant, 3000);
}

/// (d) With sensor noise: the same seed gives the same run (metrics and arrays), another seed a
/// different one.
#[test]
fn noise_is_reproducible_by_seed() {
    let run = |seed| {
        sim(
            PlantParams::RIG,
            rig_sensors(seed),
            CascadeConfig::default(),
            one_move(3.0),
        )
    };
    let (a, b, c) = (run(11), run(11), run(12));
    assert_identical(&a, &b);
    assert_eq!(a.metrics, b.metrics);
    // Another seed: the recorded arrays differ (almost everywhere after the first sample).
    let differ = |x: &[f64], y: &[f64]| x.iter().zip(y).filter(|(p, q)| p != q).count();
    let n = a.t.len();
    for (name, x, y) in [
        ("x", &a.x, &c.x),
        ("p_l", &a.p_l, &c.p_l),
        ("valve_l", &a.valve_l, &c.valve_l),
        ("f_hat", &a.f_hat, &c.f_hat),
    ] {
        let d = differ(x, y);
        println!("seed 11 vs 12: {name} differs in {d} of {n} samples");
        assert!(d > n / 2, "{name}: only {d} of {n} samples differ");
    }
    assert_ne!(a.metrics, c.metrics);
    // The noise is small: both seeds track comparably.
    print_metrics("rig + noise, seed 11", &a.metrics);
    print_metrics("rig + noise, seed 12", &c.metrics);
    assert!((a.metrics.max_abs_ex_mm - c.metrics.max_abs_ex_mm).abs() < 0.2);
}

/// (e) On the rig (martens map, friction, 3 ms spool lag) the disturbance observer at least halves the
/// largest position error (measured: 0.564 mm with, 4.74 mm without, factor 8.4).
#[test]
fn observer_compensates_the_rig_disturbance() {
    let run = |observer| {
        sim(
            PlantParams::RIG,
            SensorParams::default(),
            CascadeConfig {
                observer,
                ..CascadeConfig::default()
            },
            five_seconds(),
        )
    };
    let (on, off) = (run(true), run(false));
    print_metrics("rig, observer on ", &on.metrics);
    print_metrics("rig, observer off", &off.metrics);
    let factor = off.metrics.max_abs_ex_mm / on.metrics.max_abs_ex_mm;
    println!("observer factor (max |ex| off / on): {factor:.2}");
    assert!(factor >= 2.0, "factor {factor}");
    assert!(
        on.metrics.max_abs_ex_mm < 1.0,
        "{}",
        on.metrics.max_abs_ex_mm
    );
    assert!(!on.metrics.end_stop_hit && !off.metrics.end_stop_hit);
    // Off, the estimate is still computed but not used.
    assert!(off.f_hat.iter().all(|&f| f == 0.0));
    assert!(on.f_hat.iter().any(|&f| f.abs() > 5.0));
}

/// (f) A 10x finer plant integration step than the default changes no metric of a 5 s rig run (with the
/// rig's sensor noise) by more than 1e-4 relative.
#[test]
fn integration_step_is_converged() {
    let run = |h| {
        sim(
            PlantParams {
                integration_step: h,
                ..PlantParams::RIG
            },
            rig_sensors(0),
            CascadeConfig::default(),
            five_seconds(),
        )
        .metrics
    };
    let h = PlantParams::RIG.integration_step;
    let (a, b) = (run(h), run(h / 10.0));
    print_metrics("rig, default step", &a);
    print_metrics("rig, step / 10", &b);
    assert_eq!(a.end_stop_hit, b.end_stop_hit);
    let mut worst: f64 = 0.0;
    for (name, x, y) in [
        ("max_abs_ex_mm", a.max_abs_ex_mm, b.max_abs_ex_mm),
        ("rms_ex_mm", a.rms_ex_mm, b.rms_ex_mm),
        ("max_abs_ep_bar", a.max_abs_ep_bar, b.max_abs_ep_bar),
        ("ss_abs_ex_mm", a.ss_abs_ex_mm, b.ss_abs_ex_mm),
        ("ss_abs_ep_bar", a.ss_abs_ep_bar, b.ss_abs_ep_bar),
    ] {
        assert!(x.abs() > 1e-6, "{name} = {x} is too small to compare");
        let rel = (x - y).abs() / x.abs().max(y.abs());
        println!("{name}: {x:.6e} vs {y:.6e}, relative difference {rel:.2e}");
        assert!(rel < 1e-4, "{name}: {x} vs {y} (relative {rel})");
        worst = worst.max(rel);
    }
    println!("largest relative change of a metric: {worst:.2e}");
}

/// (b) A measurement that passes the gross range check must either be controlled or be rejected
/// without any change. Near the stroke ends with a large but accepted speed (|v_S| >= 3.98 m/s at
/// x_S = -0.1 or 0.41, >= 11.8 m/s at x_S = 0 or 0.31) the scheduled pressure law does not exist
/// (sigma = 80 1/s below |f_1|): the step schedules both laws before it changes anything and rejects
/// the measurement, naming `measurement.v_S`.
#[test]
fn accepted_measurements_are_controlled_or_rejected_atomically() {
    let (ctrl, plant) = warm(
        CascadeConfig::default(),
        PlantParams::NOMINAL,
        one_move(3.0),
        1200,
    );
    let mut failures = Vec::new();
    for at_nmpc_sample in [true, false] {
        let mut base = ctrl.clone();
        if !at_nmpc_sample {
            base.step(1200.0 * DT, measure(&plant)).unwrap();
        }
        let t = base.next_index() as f64 * DT;
        for x in [-0.1, 0.0, 0.155, 0.31, 0.41] {
            for v in [-20.0, -5.0, 0.0, 5.0, 20.0] {
                for p in [1.0f64, 1e5, 4e5, 2e6] {
                    let mut c = base.clone();
                    let meas = [x, v, p, 8e5 - p.min(7e5)];
                    match c.step(t, meas) {
                        Ok(s) => assert!(s.iter().all(|u| u.abs() <= 1.0), "{s:?}"),
                        Err(e) => {
                            if format!("{c:?}") != format!("{base:?}") {
                                failures.push(format!("{meas:?}: {e}"));
                            }
                        }
                    }
                }
            }
        }
    }
    assert!(
        failures.is_empty(),
        "{} accepted measurements failed after changing the controller, e.g. {}",
        failures.len(),
        failures[0]
    );
}
