//! The supervisor's contract: a step never fails for four floats whatever their values and always gives
//! a finite command within [-1, 1]; only a bad `t` is an error; overruns are counted and the schedule
//! catches up; the worst-case safe state (peak speed, heading for the nearer end stop, at stop_margin)
//! stops without an end-stop hit; the event log is bounded; reset_fault leaves the safe state.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic, missing_docs)]

mod cascade_common;
use cascade_common::{five_seconds, start_plant, DT};
use pm_core::cascade::CascadeConfig;
use pm_core::consts::DL_MAX;
use pm_core::flat::desired_pressures;
use pm_core::params::{AxisModel, PlantParams};
use pm_core::plant::Plant;
use pm_core::sensors::Rng;
use pm_core::supervisor::{Reason, SafeAction, Supervisor, SupervisorConfig, EVENT_LOG_LEN};
use pm_core::Error;

fn supervisor() -> Supervisor {
    Supervisor::new(
        SupervisorConfig::default(),
        CascadeConfig::default(),
        five_seconds(),
    )
    .unwrap()
}

/// The five-second reference, a plant at its start and the supervisor reset to it.
fn started(params: PlantParams) -> (pm_core::trajectory::Reference, Plant, Supervisor) {
    let r = five_seconds();
    let plant = start_plant(params, &r);
    let mut sup = supervisor();
    sup.reset(meas(&plant)).unwrap();
    (r, plant, sup)
}

fn meas(p: &Plant) -> [f64; 4] {
    let s = p.state();
    [s[0], s[1], s[2], s[3]]
}

const WILD: [f64; 12] = [
    f64::NAN,
    f64::INFINITY,
    f64::NEG_INFINITY,
    1e300,
    -1e300,
    5e-324,
    -0.0,
    1e9,
    -1.0,
    0.5,
    4e5,
    0.155,
];

#[test]
fn step_never_fails_for_any_measurement_and_commands_stay_finite_and_bounded() {
    let (_, mut plant, mut sup) = started(PlantParams::RIG);
    let mut rng = Rng::new(3);
    for k in 0..3000 {
        let mut y = meas(&plant);
        // Every fifth sample one or more channels take wild values.
        if k % 5 == 0 {
            for yc in y.iter_mut() {
                if rng.uniform() < 0.5 {
                    *yc = WILD[(rng.next_u64() % WILD.len() as u64) as usize];
                }
            }
        }
        let s = sup.step(k as f64 * DT, y).unwrap();
        assert!(
            s.iter().all(|v| v.is_finite() && (-1.0..=1.0).contains(v)),
            "{s:?}"
        );
        plant.step(s[0], s[1], DT).unwrap();
    }
    assert!(sup.status().counts[Reason::NonFinite as usize] > 0);
    assert!(!plant.end_stop_hit());
}

#[test]
fn only_a_bad_time_is_an_error_and_it_changes_nothing() {
    let r = five_seconds();
    let plant = start_plant(PlantParams::RIG, &r);
    let mut sup = supervisor();
    // Before reset: closed valves and the safe state, no error.
    assert_eq!(sup.step(0.0, meas(&plant)).unwrap(), [0.0, 0.0]);
    assert_eq!(sup.status().safe_reason, Some(Reason::NotReset));
    sup.reset(meas(&plant)).unwrap();
    sup.step(0.0, meas(&plant)).unwrap();
    sup.step(DT, meas(&plant)).unwrap();
    let before = sup.status();
    for t in [f64::NAN, f64::INFINITY, -1.0, 0.5 * DT, 1e300] {
        let e = sup.step(t, meas(&plant)).unwrap_err();
        assert!(
            matches!(e, Error::InvalidInput { field: "t", .. }),
            "{t}: {e:?}"
        );
    }
    assert_eq!(sup.status(), before);
    // The same sample again: the previous command.
    let c = sup.step(2.0 * DT, meas(&plant)).unwrap();
    assert_eq!(sup.step(2.0 * DT, meas(&plant)).unwrap(), c);
}

#[test]
fn overruns_are_counted_the_schedule_catches_up_and_the_watchdog_expires() {
    let r = five_seconds();
    let plant = start_plant(PlantParams::RIG, &r);
    let mut sup = supervisor();
    sup.reset(meas(&plant)).unwrap();
    for k in 0..10 {
        sup.step(k as f64 * DT, meas(&plant)).unwrap();
    }
    assert_eq!(sup.status().overruns, 0);
    // 4 samples skipped (one of them an NMPC sample): the NMPC runs at once.
    sup.step(14.0 * DT, meas(&plant)).unwrap();
    let st = sup.status();
    assert_eq!((st.overruns, st.skipped_samples), (1, 4));
    assert!(sup.controller().diagnostics().nmpc_ran);
    assert_eq!(sup.controller().next_index(), 15);
    sup.step(15.0 * DT, meas(&plant)).unwrap();
    assert_eq!(sup.status().overruns_in_a_row, 0);
    // max_overruns late steps in a row: the watchdog closes the valves.
    let mut t = 15.0 * DT;
    for _ in 0..SupervisorConfig::default().max_overruns {
        t += 3.0 * DT;
        sup.step(t, meas(&plant)).unwrap();
    }
    let st = sup.status();
    assert_eq!(st.safe_reason, Some(Reason::Watchdog));
    assert_eq!(st.action, Some(SafeAction::CloseValves));
    assert_eq!(sup.step(t + DT, meas(&plant)).unwrap(), [0.0, 0.0]);
    sup.reset_fault();
    assert!(!sup.status().safe);
    assert_eq!(sup.status().last_event.unwrap().reason, Reason::FaultReset);
}

/// Enters the safe state at peak speed heading for the end stop `toward` (0 or DL_MAX), at stop_margin.
fn worst_case(toward: f64) -> (Plant, Supervisor, f64) {
    let cfg = SupervisorConfig::default();
    let m = cfg.stop_margin;
    let (x, v) = if toward > 0.0 {
        (DL_MAX - m, 0.39)
    } else {
        (m, -0.39)
    };
    let r = five_seconds();
    let mut plant = Plant::new(PlantParams::RIG).unwrap();
    let p = desired_pressures(&AxisModel::NOMINAL, x, 0.0, 4e5, 0.0);
    plant.set_state([x, v, p[0], p[1], 0.0, 0.0]).unwrap();
    let mut sup = Supervisor::new(cfg, CascadeConfig::default(), r).unwrap();
    sup.reset(meas(&plant)).unwrap();
    let mut vmax_after: f64 = 0.0;
    for k in 0..2000 {
        let s = sup.step(k as f64 * DT, meas(&plant)).unwrap();
        plant.step(s[0], s[1], DT).unwrap();
        if k >= 1500 {
            vmax_after = vmax_after.max(plant.state()[1].abs());
        }
    }
    (plant, sup, vmax_after)
}

#[test]
fn the_worst_case_safe_state_stops_short_of_the_end_stop() {
    for toward in [DL_MAX, 0.0] {
        let (plant, sup, v_end) = worst_case(toward);
        let st = sup.status();
        assert_eq!(st.safe_reason, Some(Reason::EndStop), "{toward}");
        assert_eq!(st.action, Some(SafeAction::Brake));
        assert!(
            !plant.end_stop_hit(),
            "toward {toward}: end stop hit at {:?}",
            plant.state()
        );
        assert!(v_end < 0.01, "toward {toward}: still moving at {v_end} m/s");
        let x = plant.state()[0];
        assert!(x > 0.0 && x < DL_MAX, "{x}");
        println!("toward {toward}: rest at x = {x:.4} m");
    }
}

#[test]
fn the_event_log_is_bounded_and_counts_every_event() {
    let r = five_seconds();
    let mut plant = start_plant(PlantParams::RIG, &r);
    let mut sup = supervisor();
    sup.reset(meas(&plant)).unwrap();
    for k in 0..400 {
        let mut y = meas(&plant);
        if k % 2 == 0 {
            y[3] = f64::NAN;
        }
        let s = sup.step(k as f64 * DT, y).unwrap();
        plant.step(s[0], s[1], DT).unwrap();
    }
    let st = sup.status();
    assert_eq!(st.counts[Reason::NonFinite as usize], 200);
    assert_eq!(st.counts[Reason::Recovered as usize], 200);
    assert_eq!(sup.events().iter().count(), EVENT_LOG_LEN);
    assert_eq!(sup.events().total(), 400);
    assert!(
        !st.safe,
        "a dropout every other sample never lasts hold_time"
    );
}

#[test]
fn a_pressure_loop_failure_falls_back_to_the_feedforward_for_that_sample() {
    use pm_core::pressure::{PressureOptions, PressureTuning};
    // Slow pressure loops: their scheduled law does not exist at moderate speeds.
    let cfg = CascadeConfig {
        pressure: PressureOptions {
            tuning: PressureTuning::Bandwidth(2.0),
            ..PressureOptions::default()
        },
        ..CascadeConfig::default()
    };
    let r = five_seconds();
    let plant = start_plant(PlantParams::RIG, &r);
    let s0 = plant.state();
    let wide = SupervisorConfig {
        max_tracking_error: 0.3,
        ..SupervisorConfig::default()
    };
    let mut sup = Supervisor::new(wide, cfg, r).unwrap();
    sup.reset([s0[0], s0[1], s0[2], s0[3]]).unwrap();
    let mut x = s0[0];
    for k in 0..60 {
        // A speed rising by 0.05 m/s per sample (within the spike bound), the position following it.
        let v = 0.05 * k as f64;
        x += v * DT;
        let d = if k % 2 == 0 { 100.0 } else { -100.0 };
        let c = sup
            .step(k as f64 * DT, [x, v, s0[2] + d, s0[3] - d])
            .unwrap();
        assert!(c.iter().all(|u| u.is_finite() && u.abs() <= 1.0));
    }
    let st = sup.status();
    assert!(
        st.counts[Reason::PressureLoopFailure as usize] > 0,
        "{st:?}"
    );
    assert!(sup.events().iter().any(|e| e.level == 1));
    assert!(!st.safe, "{st:?}");
}

/// The level-1 NMPC fallback's command path: with `Outer::Flat` the cascade runs the flat inputs (47)
/// with the observer's compensation and no NMPC, and the closed loop still tracks (the trigger itself:
/// `an_nmpc_failure_falls_back_to_the_flat_inputs_and_the_nmpc_runs_again`).
#[test]
fn the_flat_inputs_fallback_tracks_without_the_nmpc() {
    use pm_core::cascade::{AxisController, Inner, Outer};
    let r = five_seconds();
    let mut c = AxisController::new(CascadeConfig::default(), r.clone()).unwrap();
    let mut plant = start_plant(PlantParams::NOMINAL, &r);
    c.reset(meas(&plant)).unwrap();
    let mut worst: f64 = 0.0;
    for k in 0..5000usize {
        let s = c
            .step_with(k as f64 * DT, meas(&plant), Outer::Flat, Inner::Loops)
            .unwrap();
        assert!(s.iter().all(|x| x.is_finite() && x.abs() <= 1.0));
        assert!(!c.diagnostics().nmpc_ran || c.diagnostics().nmpc.is_none());
        plant.step(s[0], s[1], DT).unwrap();
        if k > 500 {
            worst = worst.max((plant.state()[0] - r.at(k + 1).x).abs());
        }
    }
    println!("flat inputs alone: max error {:.3} mm", worst * 1e3);
    // On the nominal plant the flat inputs alone track the move to within a few mm (NMPC: 0.07 mm).
    assert!(worst < 5e-3, "flat inputs alone: {:.2} mm", worst * 1e3);
    assert!(!plant.end_stop_hit());
}

/// The level-1 NMPC fallback provoked: while the NMPC is made to fail (the `nmpc_failure` fault's hook),
/// every step is level 1 with an `nmpc_failure` event and a finite command from the flat inputs, no
/// safe state; once it may run again, the NMPC runs at the next step and the level is 0.
#[test]
fn an_nmpc_failure_falls_back_to_the_flat_inputs_and_the_nmpc_runs_again() {
    let (r, mut plant, mut sup) = started(PlantParams::NOMINAL);
    let (from, to) = (1000usize, 1200usize);
    let mut worst: f64 = 0.0;
    for k in 0..2000usize {
        sup.set_nmpc_fault((from..to).contains(&k));
        let s = sup.step(k as f64 * DT, meas(&plant)).unwrap();
        assert!(s.iter().all(|x| x.is_finite() && x.abs() <= 1.0));
        let d = sup.controller().diagnostics();
        if (from..to).contains(&k) {
            assert_eq!(sup.level(), 1, "step {k}");
            assert!(!d.nmpc_ran, "step {k}");
            let last = sup.events().last().unwrap();
            assert_eq!((last.level, last.reason), (1, Reason::NmpcFailure));
        } else if k >= to {
            assert_eq!(sup.level(), 0, "step {k}");
        }
        if k == to {
            assert!(
                d.nmpc_ran,
                "the NMPC runs at the first step after the failure"
            );
        }
        plant.step(s[0], s[1], DT).unwrap();
        worst = worst.max((plant.state()[0] - r.at(k + 1).x).abs());
    }
    let st = sup.status();
    // The NMPC is due again after each failure: it fails at every step of the window.
    assert_eq!(st.counts[Reason::NmpcFailure as usize], (to - from) as u64);
    assert_eq!(st.level_max, 1);
    assert!(!st.safe, "{st:?}");
    assert!(worst < 5e-3, "{:.2} mm", worst * 1e3);
}
