//! Friction feedforward (`[controller.model] friction`): the default (frictionless) controller unchanged
//! bit for bit, the flat inputs (47) with friction equal to the hand-computed ones, the run-time update
//! and its checks.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic, missing_docs)]

mod cascade_common;
use cascade_common::{closed_loop_fingerprint, five_seconds, measure, start_plant, DT};
use pm_core::cascade::{AxisController, CascadeConfig, Inner, Outer};
use pm_core::model::FEEDFORWARD_FRICTION_SMOOTHING;
use pm_core::nmpc::{Discretisation, NmpcConfig};
use pm_core::params::{FrictionParams, ModelParams, PlantParams};
use pm_core::Error;

/// [`closed_loop_fingerprint`] of 5 s of moves with the settings `cfg`.
fn fingerprint(cfg: CascadeConfig) -> u64 {
    closed_loop_fingerprint(AxisController::new(cfg, five_seconds()).unwrap())
}

/// The NMPC paths the default model must leave unchanged: the terminal rows with and without Armijo
/// (Euler), Heun (the general path, `tuned`'s discretisation), and the general Euler path (intermediate
/// points, penalty and mean-pressure rows, inverse-model initialisation).
fn path_configs() -> Vec<(&'static str, CascadeConfig)> {
    let with = |nmpc: NmpcConfig| CascadeConfig {
        nmpc,
        ..CascadeConfig::default()
    };
    vec![
        ("default", CascadeConfig::default()),
        (
            "armijo off",
            with(NmpcConfig {
                armijo: false,
                ..NmpcConfig::default()
            }),
        ),
        (
            "heun",
            with(NmpcConfig {
                discretisation: Discretisation::Heun,
                ..NmpcConfig::default()
            }),
        ),
        (
            "general euler",
            cascade_common::every_option(Discretisation::Euler),
        ),
    ]
}

/// The fingerprints of [`path_configs`] measured on the code before friction feedforward was added
/// (the frictionless controller, which every default scenario runs).
const BEFORE: [(&str, u64); 4] = [
    ("default", 0xa140_5482_6fa8_415f),
    ("armijo off", 0xf2ac_d1b6_272d_1fcf),
    ("heun", 0x105a_a7fa_65b5_0270),
    ("general euler", 0x30a5_d98e_28e9_721d),
];

#[test]
fn the_default_frictionless_model_is_unchanged_bit_for_bit() {
    for ((name, cfg), (before_name, before)) in path_configs().into_iter().zip(BEFORE) {
        assert_eq!(name, before_name);
        let got = fingerprint(cfg);
        assert_eq!(got, before, "{name}: {got:#018x}");
    }
}

/// `cfg` with the controller model's friction `friction`.
fn with_friction(cfg: CascadeConfig, friction: FrictionParams) -> CascadeConfig {
    CascadeConfig {
        model: ModelParams {
            friction: Some(friction),
            ..cfg.model
        },
        ..cfg
    }
}

/// A friction of zero force runs the friction paths of (47), the NMPC (terminal and general, Euler and
/// Heun) and the observer, and gives the frictionless controller's results bit for bit: the friction
/// enters nowhere but through F_R. A controller whose friction is set at run time and one that was built
/// with it agree bit for bit; setting None returns to the frictionless controller.
#[test]
fn friction_enters_only_through_its_force() {
    let zero = FrictionParams {
        coulomb: 0.0,
        static_force: 0.0,
        stribeck_velocity: 0.02,
        viscous: 0.0,
    };
    for (name, cfg) in path_configs() {
        let plain = fingerprint(cfg.clone());
        assert_eq!(
            fingerprint(with_friction(cfg.clone(), zero)),
            plain,
            "{name}"
        );
        let built = fingerprint(with_friction(cfg.clone(), FrictionParams::RIG));
        assert_ne!(built, plain, "{name}: the friction changes nothing");
        let mut set = AxisController::new(cfg.clone(), five_seconds()).unwrap();
        set.set_model_friction(Some(FrictionParams::RIG)).unwrap();
        assert_eq!(set.model_friction(), Some(&FrictionParams::RIG));
        assert_eq!(
            closed_loop_fingerprint(set),
            built,
            "{name}: set at run time"
        );
        let mut unset =
            AxisController::new(with_friction(cfg, FrictionParams::RIG), five_seconds()).unwrap();
        unset.set_model_friction(None).unwrap();
        assert_eq!(closed_loop_fingerprint(unset), plain, "{name}: set to None");
    }
}

/// The friction of the controller's model written out: `d_v v + (F_C + (F_S - F_C) exp(-(v/v_s)^2))
/// tanh(v / 0.01)`.
fn hand_friction(f: &FrictionParams, v: f64) -> f64 {
    let r = v / f.stribeck_velocity;
    f.viscous * v + (f.coulomb + (f.static_force - f.coulomb) * (-r * r).exp()) * (v / 0.003).tanh()
}

/// On the flat path (the supervisor's level without the NMPC), the desired pressures are (47) written out
/// by hand with `m a_d + F_R(v_d) + F_U_hat`: along 5 s of moves on the rig plant, every sample.
#[test]
fn the_flat_inputs_add_the_friction_of_the_reference_velocity() {
    assert_eq!(FEEDFORWARD_FRICTION_SMOOTHING, 0.003);
    let friction = FrictionParams {
        coulomb: 12.0,
        static_force: 21.0,
        stribeck_velocity: 0.03,
        viscous: 40.0,
    };
    let cfg = with_friction(CascadeConfig::default(), friction);
    let r = five_seconds();
    let mut plant = start_plant(PlantParams::RIG, &r);
    let mut ctrl = AxisController::new(cfg, r.clone()).unwrap();
    ctrl.reset(measure(&plant)).unwrap();
    let model = *ctrl.model();
    let [lo, hi] = ctrl.config().nmpc.pressure_limits;
    let (mut checked, mut moving) = (0, 0);
    for k in 0..5000 {
        let s = ctrl
            .step_with(k as f64 * DT, measure(&plant), Outer::Flat, Inner::Loops)
            .unwrap();
        let d = ctrl.diagnostics();
        let rs = ctrl.reference_at(k);
        let (x, dr) = (rs.x, model.dl_max - rs.x);
        let map = &model.force_map;
        let (fbl, fbr) = (map.fbar.eval(x), map.fbar.eval(dr));
        let (fl, fr) = (map.f.eval(x), map.f.eval(dr));
        let f_r = hand_friction(&friction, rs.v);
        let p_l =
            (fl - fr + 2.0 * fbr * rs.p_mean + model.mass * rs.a + f_r + d.f_hat) / (fbl + fbr);
        let p_r = 2.0 * rs.p_mean - p_l;
        for (got, want) in d.p_desired.iter().zip([p_l, p_r]) {
            let want = want.clamp(lo, hi);
            assert!(
                (got - want).abs() <= 1e-9 * want,
                "k = {k}: {got} vs {want}"
            );
        }
        checked += 1;
        moving += usize::from(f_r.abs() > 10.0);
        plant.step(s[0], s[1], DT).unwrap();
    }
    assert_eq!(checked, 5000);
    assert!(moving > 1000, "{moving} samples with |F_R(v_d)| > 10 N");
}

/// What the model's friction does on the rig plant (noise-free): a position move, then a mean-pressure move
/// at rest, where the observer alone lets the carriage creep while the muscles' forces change (0.13 mm)
/// and with the friction feedforward it holds (0.02 mm).
#[test]
fn the_model_friction_holds_the_carriage_through_a_mean_pressure_move() {
    let r = cascade_common::reference(
        0.155,
        4e5,
        &[
            cascade_common::mv_x(0.5, 1.0, 0.10),
            cascade_common::mv_p(2.0, 1.0, 5e5),
        ],
        4.0,
    );
    let run = |cfg: CascadeConfig| {
        let mut plant = start_plant(PlantParams::RIG, &r);
        let mut ctrl = AxisController::new(cfg, r.clone()).unwrap();
        ctrl.reset(measure(&plant)).unwrap();
        let mut hold: f64 = 0.0;
        for k in 0..r.samples().unwrap() - 1 {
            let s = ctrl.step(k as f64 * DT, measure(&plant)).unwrap();
            plant.step(s[0], s[1], DT).unwrap();
            if k >= 2000 {
                hold = hold.max((plant.state()[0] - ctrl.reference_at(k + 1).x).abs());
            }
        }
        hold
    };
    let without = run(CascadeConfig::default());
    let with = run(with_friction(CascadeConfig::default(), FrictionParams::RIG));
    println!(
        "max |e_x| from 2 s: without {:.4} mm, with {:.4} mm",
        without * 1e3,
        with * 1e3
    );
    assert!(with < 0.25 * without, "{with} vs {without}");
}

/// A friction out of range or too steep for the NMPC's sample time is `InvalidInput` naming the key,
/// from the configuration and at run time, and a refused update changes nothing.
#[test]
fn bad_model_friction_is_refused_naming_the_key() {
    let field = |e: Error| match e {
        Error::InvalidInput { field, .. } => field,
        other => panic!("not InvalidInput: {other:?}"),
    };
    let rig = FrictionParams::RIG;
    let cases = [
        (
            FrictionParams {
                coulomb: -1.0,
                ..rig
            },
            "controller.model.friction.coulomb",
        ),
        (
            FrictionParams {
                static_force: f64::NAN,
                ..rig
            },
            "controller.model.friction.static",
        ),
        (
            FrictionParams {
                stribeck_velocity: 0.0,
                ..rig
            },
            "controller.model.friction.stribeck_velocity",
        ),
        (
            FrictionParams {
                viscous: 2e5,
                ..rig
            },
            "controller.model.friction.viscous",
        ),
        // In range, but one Euler step of the friction alone would reverse the velocity.
        (
            FrictionParams {
                static_force: 200.0,
                ..rig
            },
            "controller.model.friction",
        ),
        (
            FrictionParams {
                viscous: 1e4,
                ..rig
            },
            "controller.model.friction",
        ),
    ];
    let mut ctrl = AxisController::new(CascadeConfig::default(), five_seconds()).unwrap();
    for (bad, key) in cases {
        let cfg = with_friction(CascadeConfig::default(), bad);
        assert_eq!(field(cfg.validate().unwrap_err()), key, "{bad:?}");
        assert_eq!(
            field(AxisController::new(cfg, five_seconds()).unwrap_err()),
            key
        );
        assert_eq!(field(ctrl.set_model_friction(Some(bad)).unwrap_err()), key);
        assert_eq!(ctrl.model_friction(), None);
    }
    // Twice the default friction passes (the robustness check of docs/effects.md).
    let doubled = FrictionParams {
        coulomb: 30.0,
        static_force: 40.0,
        stribeck_velocity: 0.02,
        viscous: 100.0,
    };
    ctrl.set_model_friction(Some(doubled)).unwrap();
    assert_eq!(ctrl.model_friction(), Some(&doubled));
}
