//! The scenario rules as a user meets them: built-ins, `base`, presets, defaults and one-line errors
//! naming the key.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use super::*;

fn err(text: &str) -> String {
    match ScenarioFile::from_toml(text) {
        Ok(_) => panic!("accepted: {text}"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn every_builtin_resolves_and_rig_is_rig() {
    for name in BUILTIN_NAMES {
        let s = ScenarioFile::builtin(name).unwrap();
        assert_eq!(s.name, name);
    }
    let rig = ScenarioFile::builtin("rig").unwrap();
    assert_eq!(rig.sim.sensors.position_noise, 2e-6);
    assert!(rig.sim.plant.model().friction.is_some());
    assert_eq!(rig.sim.duration, 29.4);
    assert_eq!(rig.moves.moves().len(), 15);
    let e = ScenarioFile::builtin("rigg").unwrap_err().to_string();
    assert!(
        e.starts_with("scenario: unknown built-in 'rigg' (known: nominal, rig,"),
        "{e}"
    );
}

#[test]
fn a_file_over_its_base_is_the_base_with_the_keys_changed() {
    let s = ScenarioFile::from_toml("base = \"rig\"\n[controller]\nhorizon = 8\n").unwrap();
    assert_eq!(s.name, "rig");
    assert_eq!(s.sim.controller.nmpc.horizon, 8);
    assert_eq!(s.sim.sensors.position_noise, 2e-6);
    let tuned = ScenarioFile::from_toml("[controller]\npreset = \"tuned\"\nhorizon = 9\n").unwrap();
    assert_eq!(tuned.sim.controller.nmpc.horizon, 9);
    assert_eq!(tuned.sim.controller.observer_bandwidth, 120.0);
}

#[test]
fn errors_name_the_key_as_python_does() {
    assert_eq!(
        err("[plant.valve]\ntime_constant = -0.001\n"),
        "plant.valve.time_constant: must be within [0, 1], got -0.001"
    );
    assert!(err("[plant]\nmas = 3\n")
        .starts_with("plant.mas: unknown key (known: integration_step, hysteresis,"));
    assert_eq!(
        err("[controller]\nhorizon = \"8\"\n"),
        "controller.horizon: must be an integer, got str '8'"
    );
    assert_eq!(
        err("[controller]\nmodel_mass = 3.0\n"),
        "controller.model_mass: was replaced by controller.model.mass"
    );
    assert_eq!(
        err("base = \"nope\"\n"),
        "base: 'nope' is neither a built-in scenario (nominal, rig, rig_no_observer, rig_hard, rig_hard_no_observer) nor a file"
    );
    assert!(
        err("a = [1,\n").starts_with("scenario: not valid TOML ("),
        "{}",
        err("a = [1,\n")
    );
    assert_eq!(
        err("[[trajectory.moves]]\nstart = 1.0\nduration = 1.0\n"),
        "trajectory.moves[0]: a move takes exactly one target, x or p_mean"
    );
}

#[test]
fn defaults_fill_every_table() {
    let s = ScenarioFile::from_toml("").unwrap();
    assert_eq!(s.name, "nominal");
    let c = s.tree.get("controller").unwrap();
    assert_eq!(c.get("horizon"), Some(&Value::Int(15)));
    assert_eq!(c.get("preset"), Some(&Value::Str("paper".into())));
    assert_eq!(s.tree.get("duration"), Some(&Value::Float(29.4)));
    let traj = s.tree.get("trajectory").unwrap();
    assert_eq!(traj.get("preset"), Some(&Value::Str("paper".into())));
}

/// The tree with every table's keys sorted (TOML puts a table's plain keys before its sub-tables).
fn sorted(v: &Value) -> Value {
    match v {
        Value::Table(m) => {
            let mut m: Vec<_> = m.iter().map(|(k, v)| (k.clone(), sorted(v))).collect();
            m.sort_by(|a, b| a.0.cmp(&b.0));
            Value::Table(m)
        }
        Value::List(l) => Value::List(l.iter().map(sorted).collect()),
        other => other.clone(),
    }
}

#[test]
fn every_builtin_written_as_toml_reads_back_as_the_same_tree() {
    for name in ["nominal", "rig", "rig_hard"] {
        let tree = ScenarioFile::builtin(name).unwrap().tree;
        let text = toml_text(&tree);
        let back = parse_toml(&text, "back").unwrap();
        assert_eq!(sorted(&back), sorted(&tree), "{name}:\n{text}");
    }
}

/// A learned model written as `[controller.model]` members reads back as the same model: force map, mass,
/// friction and hysteresis, into a scenario over `rig`.
#[test]
fn learned_members_read_back_as_the_same_model() {
    use crate::params::{AxisModel, ForceMap, FrictionParams, HysteresisParams};
    let mut axis = AxisModel::NOMINAL;
    axis.force_map = ForceMap::MARTENS;
    axis.mass = 31.5;
    let friction = FrictionParams {
        coulomb: 14.0,
        static_force: 19.5,
        stribeck_velocity: 0.02,
        viscous: 47.25,
    };
    let hysteresis = HysteresisParams {
        force: 24.5,
        ..HysteresisParams::DEFAULT
    };
    for (f, h) in [(Some(friction), Some(hysteresis)), (None, None)] {
        let mut data = Value::table();
        data.set("base", Value::Str("rig".into()));
        let mut controller = Value::table();
        controller.set("model", learned_members(&axis, f.as_ref(), h.as_ref()));
        data.set("controller", controller);
        let c = ScenarioFile::from_value(&data, None)
            .unwrap()
            .sim
            .controller;
        assert_eq!(c.model.axis.force_map, axis.force_map);
        assert_eq!(c.model.axis.mass, axis.mass);
        assert_eq!(c.model.friction, f);
        assert_eq!(c.hysteresis, h);
    }
}
