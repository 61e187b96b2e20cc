//! A counting global allocator: with online learning on (`[controller.learning]`, the learned model put
//! in use by the NMPC, the observer and the flat inputs at each update) and with the hysteresis
//! feedforward on (`[controller.model] hysteresis`), `AxisController::step` allocates, reallocates and
//! frees nothing over 5000 closed-loop samples on the rig plant with a hysteresis, model updates
//! included; so does `Supervisor::step` with learning on through a sensor fault (its learning hold).
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic, missing_docs)]

mod alloc_counter;
mod cascade_common;
use cascade_common::{five_seconds, measure, start_plant, DT};
use pm_core::cascade::{AxisController, CascadeConfig};
use pm_core::learning::LearningConfig;
use pm_core::nmpc::Discretisation;
use pm_core::params::{HysteresisParams, PlantEffects, PlantParams};
use pm_core::plant::Plant;
use pm_core::supervisor::{Supervisor, SupervisorConfig};

const SAMPLES: usize = 5000;

/// The rig plant with the muscles' hysteresis (25 N).
fn plant(r: &pm_core::trajectory::Reference) -> Plant {
    start_plant(
        PlantParams {
            effects: PlantEffects {
                hysteresis: Some(HysteresisParams::DEFAULT),
                ..PlantEffects::NONE
            },
            ..PlantParams::RIG
        },
        r,
    )
}

fn learning() -> LearningConfig {
    LearningConfig {
        enabled: true,
        ..LearningConfig::OFF
    }
}

/// The counts of `SAMPLES` controller steps (the plant stepped outside the count), the updates the
/// estimator took meanwhile, and the largest position error after 0.5 s, m.
fn run(cfg: CascadeConfig) -> ((usize, usize, usize), u64, f64) {
    let r = five_seconds();
    let mut plant = plant(&r);
    let mut ctrl = AxisController::new(cfg, r).unwrap();
    ctrl.reset(measure(&plant)).unwrap();
    let mut counts = (0, 0, 0);
    let mut worst: f64 = 0.0;
    for k in 0..SAMPLES {
        let y = measure(&plant);
        let (s, c) = alloc_counter::measure(|| ctrl.step(k as f64 * DT, y).unwrap());
        counts.0 += c.allocs;
        counts.1 += c.reallocs;
        counts.2 += c.frees;
        plant.step(s[0], s[1], DT).unwrap();
        if k >= 500 {
            worst = worst.max((plant.state()[0] - ctrl.reference().at(k + 1).x).abs());
        }
    }
    let updates = ctrl.learning().map_or(0, |e| e.counts().updates);
    (counts, updates, worst)
}

#[test]
fn learning_and_hysteresis_steps_allocate_nothing() {
    let ((), counted) = alloc_counter::measure(alloc_counter::alloc_realloc_free);
    assert_eq!(
        counted.tuple(),
        (1, 1, 1),
        "the counting allocator does not count"
    );
    let hysteresis = Some(HysteresisParams::DEFAULT);
    let general = cascade_common::every_option(Discretisation::Heun);
    let configs = [
        (
            "learning",
            CascadeConfig {
                learning: learning(),
                ..CascadeConfig::default()
            },
        ),
        (
            "hysteresis",
            CascadeConfig {
                hysteresis,
                ..CascadeConfig::default()
            },
        ),
        (
            "learning, hysteresis",
            CascadeConfig {
                learning: learning(),
                hysteresis,
                ..CascadeConfig::default()
            },
        ),
        (
            "mass and friction",
            CascadeConfig {
                learning: LearningConfig {
                    force_map: false,
                    mass: true,
                    ..learning()
                },
                ..CascadeConfig::default()
            },
        ),
        (
            "every NMPC option",
            CascadeConfig {
                learning: learning(),
                hysteresis,
                ..general
            },
        ),
    ];
    for (name, cfg) in configs {
        let learns = cfg.learning.enabled;
        let (counts, updates, worst) = run(cfg);
        println!(
            "{name:20}: {SAMPLES} steps, allocations {}, reallocations {}, frees {}; {updates} model updates; max |ex| {:.3} mm",
            counts.0,
            counts.1,
            counts.2,
            worst * 1e3
        );
        assert_eq!(counts, (0, 0, 0), "{name}");
        if learns {
            assert!(updates > 200, "{name}: {updates} updates");
        }
        assert!(worst < 2e-3, "{name}: the loop lost track, {worst} m");
    }
}

/// The supervisor with learning on, through a position dropout (its hold) and back.
#[test]
fn supervisor_steps_with_learning_allocate_nothing() {
    let r = five_seconds();
    let mut plant = plant(&r);
    let mut sup = Supervisor::new(
        SupervisorConfig::default(),
        CascadeConfig {
            learning: learning(),
            hysteresis: Some(HysteresisParams::DEFAULT),
            ..CascadeConfig::default()
        },
        r,
    )
    .unwrap();
    sup.reset(measure(&plant)).unwrap();
    let (level_max, counts) = alloc_counter::measure(|| {
        let mut level_max = 0;
        for k in 0..SAMPLES {
            let mut y = measure(&plant);
            if (2000..2030).contains(&k) {
                y[0] = f64::NAN;
            }
            let c = sup.step(k as f64 * DT, y).unwrap();
            level_max = level_max.max(sup.level());
            plant.step(c[0], c[1], DT).unwrap();
        }
        level_max
    });
    assert_eq!(counts.tuple(), (0, 0, 0));
    assert_eq!(level_max, 2, "the dropout is replaced (level 2)");
    let updates = sup.controller().learning().unwrap().counts().updates;
    assert!(updates > 200, "{updates} updates");
}
