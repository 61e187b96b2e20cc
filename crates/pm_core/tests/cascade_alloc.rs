//! A counting global allocator: 100,000 closed-loop samples of `AxisController::step` (and of the plant
//! stepped alongside) allocate, reallocate and free nothing, with the default settings and with every
//! NMPC option on, each also with friction in the controller's model and with the model's friction
//! replaced at run time every NMPC sample (real-time rule: no heap allocation in a controller step).
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic, missing_docs)]

mod alloc_counter;
mod cascade_common;
use cascade_common::{measure, mv_p, mv_x, reference, start_plant, Move, DT};
use pm_core::cascade::{AxisController, CascadeConfig};
use pm_core::nmpc::{Discretisation, Initialisation, NmpcConfig};
use pm_core::params::{FrictionParams, ModelParams, PlantParams};
use pm_core::pressure::{PressureOptions, PressureTuning};
use pm_core::trajectory::Reference;
const SAMPLES: usize = 100_000;

/// 100 s of work: a position move every 2 s between 0.06 and 0.24 m, and mean-pressure moves between
/// 4 and 4.6 bar every 10 s, so that every part of the controller is busy all along.
fn busy_reference() -> Reference {
    let mut moves: Vec<Move> = Vec::new();
    for i in 0..50 {
        let target = if i % 2 == 0 { 0.06 } else { 0.24 };
        moves.push(mv_x(2.0 * i as f64 + 0.5, 1.0, target));
    }
    for i in 0..10 {
        let target = if i % 2 == 0 { 4.6e5 } else { 4e5 };
        moves.push(mv_p(10.0 * i as f64 + 1.0, 1.5, target));
    }
    reference(0.155, 4e5, &moves, SAMPLES as f64 * DT)
}

/// Runs `SAMPLES` closed-loop samples on the rig plant; returns the counts of the loop (controller step
/// and plant step) and the largest position error after 0.5 s, m.
fn run(cfg: CascadeConfig, r: &Reference, update_friction: bool) -> ((usize, usize, usize), f64) {
    let mut plant = start_plant(PlantParams::RIG, r);
    let mut ctrl = AxisController::new(cfg, r.clone()).unwrap();
    ctrl.reset(measure(&plant)).unwrap();
    let ((worst, nmpc_samples), counts) = alloc_counter::measure(|| {
        let mut worst: f64 = 0.0;
        let mut nmpc_samples = 0usize;
        for k in 0..SAMPLES {
            if update_friction && k % 5 == 0 {
                // What an online estimator does: a new friction of the model every NMPC sample.
                let scale = 0.9 + 0.2 * ((k / 5) % 3) as f64 / 2.0;
                let f = FrictionParams {
                    coulomb: FrictionParams::RIG.coulomb * scale,
                    ..FrictionParams::RIG
                };
                ctrl.set_model_friction(Some(f)).unwrap();
            }
            let s = ctrl.step(k as f64 * DT, measure(&plant)).unwrap();
            nmpc_samples += usize::from(ctrl.diagnostics().nmpc_ran);
            plant.step(s[0], s[1], DT).unwrap();
            if k >= 500 {
                worst = worst.max((plant.state()[0] - ctrl.reference().at(k + 1).x).abs());
            }
        }
        (worst, nmpc_samples)
    });
    assert_eq!(nmpc_samples, SAMPLES / 5);
    (counts.tuple(), worst)
}

#[test]
fn no_allocation_in_closed_loop_steps() {
    // Control: the counter does see an allocation, a reallocation and a free.
    let ((), counted) = alloc_counter::measure(alloc_counter::alloc_realloc_free);
    assert_eq!(
        counted.tuple(),
        (1, 1, 1),
        "the counting allocator does not count"
    );

    let r = busy_reference();
    let every_option = NmpcConfig {
        constraint_penalty: Some(1e-6),
        intermediate_points: vec![5, 10],
        discretisation: Discretisation::Heun,
        initialisation: Initialisation::InverseModel,
        mean_pressure_weight: 1e-7,
        iterations: 3,
        ..NmpcConfig::default()
    };
    // With intermediate error points the default 80 1/s pressure loops let the cascade go unstable
    // (reported separately); at 400 1/s the same NMPC options track. Both are counted: the unstable run
    // drives every saturation, clamp and the end stops, which must not allocate either.
    let fast_loops = PressureOptions {
        tuning: PressureTuning::Bandwidth(400.0),
        ..PressureOptions::default()
    };
    let friction = |cfg: CascadeConfig| CascadeConfig {
        model: ModelParams {
            friction: Some(FrictionParams::RIG),
            ..cfg.model
        },
        ..cfg
    };
    let every_fast = CascadeConfig {
        nmpc: every_option.clone(),
        pressure: fast_loops,
        ..CascadeConfig::default()
    };
    let configs = [
        ("default", CascadeConfig::default(), true, false),
        (
            "default, friction",
            friction(CascadeConfig::default()),
            true,
            false,
        ),
        (
            "friction updated",
            friction(CascadeConfig::default()),
            true,
            true,
        ),
        ("every, friction", friction(every_fast.clone()), true, true),
        ("every NMPC option", every_fast, true, false),
        (
            "every option, 80/s",
            CascadeConfig {
                nmpc: every_option,
                ..CascadeConfig::default()
            },
            false,
            false,
        ),
    ];
    for (name, cfg, tracks, update) in configs {
        cfg.validate().unwrap();
        let (counts, worst) = run(cfg, &r, update);
        println!(
            "{name:18}: {SAMPLES} steps, allocations {}, reallocations {}, frees {}; max |ex| {:.3} mm",
            counts.0,
            counts.1,
            counts.2,
            worst * 1e3
        );
        assert_eq!(counts, (0, 0, 0), "{name}");
        if tracks {
            // The loop really ran the controller: it tracked the busy reference.
            assert!(worst < 2e-3, "{name}: closed loop lost track, {worst} m");
        }
    }
}
