//! The hysteresis feedforward (`[controller.model] hysteresis`, `cascade::HysteresisModel`): with the
//! plant's hysteresis in the controller's model the paper's settings on `rig_hard` with a 75 N slip
//! force reach at most half the position error of the same run without it; the controller's model is
//! the plant's Maxwell-slip model (its F_H,l - F_H,r along a closed-loop run equal to the plant's); and
//! with it off the controller is the one before the feedforward existed, bit for bit (fingerprints
//! measured on the code before it, commit 286b767), as it is with a slip force of 0 N.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic, missing_docs)]

mod cascade_common;
use cascade_common::{closed_loop_fingerprint, five_seconds, measure, start_plant, Fnv, DT};
use pm_core::cascade::{AxisController, CascadeConfig, HysteresisModel};
use pm_core::consts::DL_MAX;
use pm_core::nmpc::{Discretisation, NmpcConfig};
use pm_core::params::{FrictionParams, HysteresisParams, ModelParams, PlantEffects, PlantParams};
use pm_core::pressure::{PressureOptions, PressureTuning};
use pm_core::scenario_file::ScenarioFile;
use pm_core::simulation::{simulate, SimOutput};
use pm_core::trajectory::Reference;

fn run_toml(toml: &str) -> SimOutput {
    let s = ScenarioFile::from_toml(toml).unwrap_or_else(|e| panic!("{e}\n{toml}"));
    let r = Reference::from_moves(s.moves, s.sim.controller.inner_sample_time).unwrap();
    simulate(&s.sim, r).unwrap()
}

/// `rig_hard` with a slip force of 75 N in the plant (30 s of the paper's trajectory, the paper's
/// settings): with the plant's hysteresis in the controller's model the largest |e_x| is at most half
/// of the run without it (measured 4.44 -> 1.43 mm).
#[test]
fn the_plants_hysteresis_in_the_model_halves_the_error_on_rig_hard() {
    let base = "base = \"rig_hard\"\n[plant.hysteresis]\nforce = 75.0\n";
    let without = run_toml(base);
    let with = run_toml(&format!(
        "{base}[controller.model.hysteresis]\nforce = 75.0\n"
    ));
    // The members not given are the schema's defaults, which are rig_hard's plant's.
    let s = ScenarioFile::from_toml(&format!(
        "{base}[controller.model.hysteresis]\nforce = 75.0\n"
    ))
    .unwrap();
    assert_eq!(
        s.sim.controller.hysteresis, s.sim.plant.effects.hysteresis,
        "the controller's hysteresis is not the plant's"
    );
    let (a, b) = (without.metrics.max_abs_ex_mm, with.metrics.max_abs_ex_mm);
    println!("rig_hard, 75 N: max |e_x| without {a:.3} mm, with the feedforward {b:.3} mm");
    assert!(b <= 0.5 * a, "{a} -> {b} mm");
    assert!(a > 3.0, "the hysteresis does not show: {a} mm");
}

/// The controller's hysteresis model with the plant's parameters is the plant's: relaxed where the plant
/// starts, moved along the measured contraction after each sample, its `F_H,l - F_H,r` equals the plant's
/// at every sample of 5 s of closed loop (to rounding: it runs at unit slip force), and its unit force
/// times the slip force is its force.
#[test]
fn the_controllers_hysteresis_model_is_the_plants() {
    let h = HysteresisParams {
        force: 60.0,
        ..HysteresisParams::DEFAULT
    };
    let r = five_seconds();
    let mut plant = start_plant(
        PlantParams {
            effects: PlantEffects {
                hysteresis: Some(h),
                ..PlantEffects::NONE
            },
            ..PlantParams::RIG
        },
        &r,
    );
    let cfg = CascadeConfig {
        hysteresis: Some(h),
        ..CascadeConfig::default()
    };
    let mut ctrl = AxisController::new(cfg, r).unwrap();
    let mut model = HysteresisModel::new(h, DL_MAX);
    let y0 = measure(&plant);
    ctrl.reset(y0).unwrap();
    model.relax(y0[0], DL_MAX);
    assert_eq!(ctrl.model_hysteresis(), Some(&h));
    let mut largest: f64 = 0.0;
    for k in 0..5000 {
        let [x, _, p_l, p_r] = measure(&plant);
        let [fl, fr] = plant.hysteresis_forces();
        let net = model.net(x, p_l, p_r, DL_MAX);
        assert!(
            (net - (fl - fr)).abs() <= 1e-12 * h.force,
            "sample {k}: {net} vs {}",
            fl - fr
        );
        assert_eq!(net, h.force * model.unit_net(x, p_l, p_r, DL_MAX));
        largest = largest.max(net.abs());
        let s = ctrl.step(k as f64 * DT, measure(&plant)).unwrap();
        plant.step(s[0], s[1], DT).unwrap();
        model.update(x, DL_MAX);
    }
    // The run did sweep the loops (more than half the slip force).
    assert!(largest > 0.5 * h.force, "{largest}");
}

/// [`closed_loop_fingerprint`] of 5 s of moves with the settings `cfg`.
fn fingerprint(cfg: CascadeConfig) -> u64 {
    closed_loop_fingerprint(AxisController::new(cfg, five_seconds()).unwrap())
}

/// FNV-1a over the recorded arrays and the metrics of 6 s of built-in scenario `toml`.
fn sim_fingerprint(toml: &str) -> u64 {
    let mut s = ScenarioFile::from_toml(toml).unwrap();
    s.sim.duration = 6.0;
    let r = Reference::from_moves(s.moves, s.sim.controller.inner_sample_time).unwrap();
    let out = simulate(&s.sim, r).unwrap();
    let mut h = Fnv::new();
    for a in [
        &out.x,
        &out.v,
        &out.p_l,
        &out.p_r,
        &out.valve_l,
        &out.valve_r,
        &out.f_hat,
        &out.p_l_des,
    ] {
        for &x in a.iter() {
            h.eat(x);
        }
    }
    let m = out.metrics;
    for x in [
        m.max_abs_ex_mm,
        m.rms_ex_mm,
        m.max_abs_ep_bar,
        m.ss_abs_ex_mm,
        m.ss_abs_ep_bar,
    ] {
        h.eat(x);
    }
    h.0
}

/// The controllers of the fingerprints: the default, with the rig's friction in the model, `tuned`'s
/// settings (Heun) with and without it, and the general Euler path (intermediate points, penalty and
/// mean-pressure rows, inverse-model initialisation) with it.
fn configs() -> Vec<(&'static str, CascadeConfig)> {
    let friction = |cfg: CascadeConfig| CascadeConfig {
        model: ModelParams {
            friction: Some(FrictionParams::RIG),
            ..cfg.model
        },
        ..cfg
    };
    let tuned = CascadeConfig {
        nmpc: NmpcConfig {
            horizon: 15,
            discretisation: Discretisation::Heun,
            iterations: 1,
            ..NmpcConfig::default()
        },
        pressure: PressureOptions {
            tuning: PressureTuning::Bandwidth(300.0),
            ..PressureOptions::default()
        },
        observer_bandwidth: 120.0,
        ..CascadeConfig::default()
    };
    let general = cascade_common::every_option(Discretisation::Euler);
    vec![
        ("default", CascadeConfig::default()),
        ("default, friction", friction(CascadeConfig::default())),
        ("tuned", tuned.clone()),
        ("tuned, friction", friction(tuned)),
        ("general, friction", friction(general)),
    ]
}

/// [`configs`]' fingerprints measured on commit 286b767, before the hysteresis feedforward.
const BEFORE: [(&str, u64); 5] = [
    ("default", 0xa140_5482_6fa8_415f),
    ("default, friction", 0x5fe9_c0b8_d612_07f3),
    ("tuned", 0x2e7c_d19e_88fb_c2a6),
    ("tuned, friction", 0xa018_9f7b_909f_a347),
    ("general, friction", 0x2080_0315_df84_9415),
];

/// [`sim_fingerprint`] of the built-ins `rig` and `rig_hard` (whose plant has a hysteresis, the
/// controller none) measured on commit 286b767.
const SIM_BEFORE: [(&str, u64); 2] = [
    ("rig", 0x3d95_3b4f_6f7f_d436),
    ("rig_hard", 0x7ed7_49cd_7250_3e3e),
];

/// With the hysteresis off the controller runs as before the feedforward was added, bit for bit: the
/// cascade on every NMPC path, with and without friction, and `simulate` of `rig` and `rig_hard` (also
/// with `[controller.model] hysteresis = false` written out). A hysteresis of slip force 0 N runs every
/// path of the feedforward and changes nothing either; one of 25 N does change the run (the default).
#[test]
fn with_the_hysteresis_off_the_controller_is_unchanged_bit_for_bit() {
    for ((name, cfg), (before_name, before)) in configs().into_iter().zip(BEFORE) {
        assert_eq!(name, before_name);
        let got = fingerprint(cfg.clone());
        assert_eq!(got, before, "{name}: {got:#018x}");
        let zero = CascadeConfig {
            hysteresis: Some(HysteresisParams {
                force: 0.0,
                ..HysteresisParams::DEFAULT
            }),
            ..cfg.clone()
        };
        assert_eq!(fingerprint(zero), before, "{name}: a slip force of 0 N");
        if name == "default" {
            let some = CascadeConfig {
                hysteresis: Some(HysteresisParams::DEFAULT),
                ..cfg
            };
            assert_ne!(fingerprint(some), before, "{name}: 25 N changes nothing");
        }
    }
    for (name, before) in SIM_BEFORE {
        let base = format!("base = \"{name}\"\n");
        let got = sim_fingerprint(&base);
        assert_eq!(got, before, "{name}: {got:#018x}");
        let off = sim_fingerprint(&format!("{base}[controller.model]\nhysteresis = false\n"));
        assert_eq!(off, before, "{name} with hysteresis = false");
    }
}
