//! Property tests of the online estimator (`pm_core::learning::OnlineEstimator::observe`) with arbitrary
//! f64 input (NaN, infinities, subnormals, huge values) in the measurement, the model force and the
//! hysteresis regressor, and arbitrary holds, on several starting models and settings: it never panics,
//! after every call every learned value is finite and within its bounds, and the model it hands the
//! controller validates (`AxisModel::validate`, the friction the NMPC's sample time admits, a finite slip
//! force).
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic, missing_docs)]

mod fuzz_common;
use fuzz_common::{config, measurement, plausible, wild};
use pm_core::learning::{LearningConfig, Model, OnlineEstimator, Slot};
use pm_core::limits::Section;
use pm_core::nmpc::check_friction;
use pm_core::params::{AxisModel, FrictionParams, HysteresisParams};
use proptest::prelude::*;
use proptest::test_runner::TestRunner;
use std::cell::Cell;

const DT: f64 = 1e-3;
const TS: f64 = 5e-3;

/// The estimator of setting `which` (0..4): the defaults on the datasheet model; the defaults on a model
/// with the rig's friction and a hysteresis; the mass and friction (force map fixed); every slot that
/// may learn together with a forgetting factor `lambda`, no excitation threshold, an update every
/// sample and a filter of time constant `tau` (so that updates come early and often).
fn estimator(which: u8, lambda: f64, tau: f64) -> OnlineEstimator {
    let on = LearningConfig {
        enabled: true,
        ..LearningConfig::OFF
    };
    let bare = Model {
        axis: AxisModel::NOMINAL,
        friction: None,
        hysteresis: None,
    };
    let (cfg, model) = match which {
        0 => (on, bare),
        1 => (
            on,
            Model {
                friction: Some(FrictionParams::RIG),
                hysteresis: Some(HysteresisParams {
                    force: 40.0,
                    ..HysteresisParams::DEFAULT
                }),
                ..bare
            },
        ),
        2 => (
            LearningConfig {
                force_map: false,
                mass: true,
                hysteresis: false,
                ..on
            },
            Model {
                friction: Some(FrictionParams::RIG),
                ..bare
            },
        ),
        _ => (
            LearningConfig {
                forgetting_factor: lambda,
                excitation: 0.0,
                update_interval: DT,
                filter_time_constant: tau,
                ..on
            },
            bare,
        ),
    };
    OnlineEstimator::new(cfg, &model, DT, TS).unwrap()
}

/// The rules that hold after every call, as an error message.
fn check(est: &OnlineEstimator) -> Result<(), String> {
    for s in Slot::ALL {
        let [lo, hi] = est.bounds(s);
        for (what, v) in [
            ("in use", est.values()[s as usize]),
            ("estimate", est.estimate()[s as usize]),
        ] {
            if !(v.is_finite() && lo <= v && v <= hi) {
                return Err(format!("{} ({what}) = {v} outside [{lo}, {hi}]", s.name()));
            }
        }
    }
    let m = est.model();
    m.axis
        .validate(Section::ControllerModel)
        .map_err(|e| format!("model: {e}"))?;
    if let Some(f) = &m.friction {
        check_friction(f, TS, m.axis.mass).map_err(|e| format!("friction: {e}"))?;
    }
    if let Some(h) = &m.hysteresis {
        if !(h.force.is_finite() && h.force >= 0.0) {
            return Err(format!("slip force {}", h.force));
        }
    }
    Ok(())
}

#[test]
fn the_estimator_stays_finite_bounded_and_usable_under_arbitrary_input() {
    // Mostly plausible samples (a non-finite one holds the updates for the filters' settling time), now
    // and then anything.
    let sample = (
        prop_oneof![200 => plausible(), 1 => measurement()],
        prop_oneof![200 => -3000.0..3000.0f64, 1 => wild()],
        prop_oneof![200 => -2.0..2.0f64, 1 => wild()],
        prop_oneof![30 => Just(false), 1 => Just(true)],
    );
    let strategy = (
        0u8..4,
        0.5..=1.0f64,
        1e-3..0.02f64,
        proptest::collection::vec(sample, 1..400),
    );
    let updates = Cell::new(0u64);
    let changed = Cell::new(0u64);
    TestRunner::new(config())
        .run(&strategy, |(which, lambda, tau, steps)| {
            let mut est = estimator(which, lambda, tau);
            prop_assert!(check(&est).is_ok());
            for (i, (meas, force, h, hold)) in steps.into_iter().enumerate() {
                let (before, taken) = (*est.values(), est.counts().updates);
                let moved = est.observe(meas, force, h, 0.0, hold);
                if let Err(e) = check(&est) {
                    prop_assert!(false, "step {i} ({meas:?}, {force}, {h}, {hold}): {e}");
                }
                // The model in use changes only when reported; at most one update a sample.
                prop_assert!(moved || &before == est.values(), "step {}", i);
                prop_assert!(est.counts().updates <= taken + 1, "step {}", i);
                if hold || !meas.iter().chain([&force, &h]).all(|v| v.is_finite()) {
                    prop_assert_eq!(
                        est.counts().updates,
                        taken,
                        "an update on hold or a non-finite sample at step {}",
                        i
                    );
                }
                changed.set(changed.get() + u64::from(moved));
            }
            updates.set(updates.get() + est.counts().updates);
            Ok(())
        })
        .unwrap();
    // The runs reached the update path (not only the holds and the settling).
    assert!(
        updates.get() > 0 && changed.get() > 0,
        "no update in any case"
    );
    println!("updates over all cases: {}", updates.get());
}
