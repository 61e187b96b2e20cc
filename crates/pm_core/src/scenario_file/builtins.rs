//! The built-in scenarios (the keys each sets over the defaults), the controller presets
//! (`controller.preset`) and the trajectory presets (`trajectory.preset`), as scenario trees.

use super::normalise::defaults;
use crate::value::Value;

/// The names of the built-in scenarios.
pub const BUILTIN_NAMES: [&str; 5] = [
    "nominal",
    "rig",
    "rig_no_observer",
    "rig_hard",
    "rig_hard_no_observer",
];

/// The keys a controller preset sets: the settings `pm-axis tune` searches.
pub const PRESET_KEYS: [&str; 7] = [
    "horizon",
    "pressure_bandwidth",
    "pressure_law",
    "initialisation",
    "discretisation",
    "observer_bandwidth",
    "iterations",
];

/// The names of the controller presets.
pub const CONTROLLER_PRESET_NAMES: [&str; 2] = ["paper", "tuned"];

fn f(x: f64) -> Value {
    Value::Float(x)
}

fn s(x: &str) -> Value {
    Value::Str(x.to_string())
}

fn floats(v: &[f64]) -> Value {
    Value::List(v.iter().map(|&x| Value::Float(x)).collect())
}

fn table(members: Vec<(&str, Value)>) -> Value {
    Value::Table(
        members
            .into_iter()
            .map(|(k, v)| (k.to_string(), v))
            .collect(),
    )
}

fn rig(name: &str) -> Value {
    table(vec![
        ("name", s(name)),
        (
            "plant",
            table(vec![
                ("force_map", s("martens")),
                ("friction", defaults("plant.friction")),
                ("valve", table(vec![("time_constant", f(3e-3))])),
            ]),
        ),
        (
            "sensors",
            table(vec![
                ("position_noise", f(2e-6)),
                ("velocity_noise", f(1e-3)),
                ("pressure_noise", f(500.0)),
            ]),
        ),
    ])
}

// rig_hard: rig with every plant and sensor effect at a plausible value for the paper's hardware (the
// values and their reasoning are in docs/effects.md), and a plant that differs from the controller's
// (datasheet) model in volume map and valve as a real part differs from its datasheet. Frozen before any
// tuning.
fn rig_hard(name: &str, observer: bool) -> Value {
    let mut controller = vec![("compute_delay", f(5e-4))];
    if !observer {
        controller.push(("observer", Value::Bool(false)));
    }
    let volume_map = table(vec![
        (
            "a",
            floats(&[4.886e-4 + 2.5e-5, 2.620e-3, -2.822e-3, -3.786e-4]),
        ),
        ("b0", f(0.99)),
        ("b1", f(1.0e-7)),
    ]);
    let hysteresis = table(vec![
        ("force", f(25.0)),
        ("deflection", f(5e-3)),
        ("elements", Value::Int(8)),
        ("reference_pressure", f(5e5)),
    ]);
    let reservoir = table(vec![
        ("volume", f(2e-3)),
        ("line_conductance", f(2.0e-7)),
        ("polytropic_exponent", f(1.26)),
    ]);
    let more = table(vec![
        (
            "plant",
            table(vec![
                (
                    "valve",
                    table(vec![
                        ("sonic_conductance", f(2.5e-8)),
                        ("critical_ratio", f(0.35)),
                    ]),
                ),
                ("volume_map", volume_map),
                ("hysteresis", hysteresis),
                ("supply_reservoir", reservoir),
            ]),
        ),
        (
            "sensors",
            table(vec![
                ("position_delay", f(2e-4)),
                ("pressure_delay", f(1.5e-3)),
                ("position_resolution", f(5e-6)),
                ("pressure_resolution", f(1e6 / 4096.0)),
                ("velocity", s("encoder")),
                ("velocity_filter", f(2e-3)),
            ]),
        ),
        ("controller", table(controller)),
    ]);
    super::merge::merge(&rig(name), &more)
}

/// The keys built-in scenario `name` sets over the defaults (None for an unknown name).
pub fn builtin_overrides(name: &str) -> Option<Value> {
    Some(match name {
        "nominal" => table(vec![("name", s("nominal"))]),
        "rig" => rig("rig"),
        "rig_no_observer" => {
            let mut v = rig("rig_no_observer");
            v.set("controller", table(vec![("observer", Value::Bool(false))]));
            v
        }
        "rig_hard" => rig_hard("rig_hard", true),
        "rig_hard_no_observer" => rig_hard("rig_hard_no_observer", false),
        _ => return None,
    })
}

/// The settings of controller preset `name` (the [`PRESET_KEYS`]): `paper` is the paper's settings
/// (the schema's defaults); `tuned` was found by `pm-axis tune`.
pub fn controller_preset(name: &str) -> Option<Value> {
    match name {
        "paper" => {
            let d = defaults("controller");
            Some(Value::Table(
                PRESET_KEYS
                    .iter()
                    .filter_map(|k| d.get(k).map(|v| (k.to_string(), v.clone())))
                    .collect(),
            ))
        }
        "tuned" => Some(table(vec![
            ("horizon", Value::Int(15)),
            ("pressure_bandwidth", f(300.0)),
            ("pressure_law", s("scalar")),
            ("initialisation", s("shift")),
            ("discretisation", s("heun")),
            ("observer_bandwidth", f(120.0)),
            ("iterations", Value::Int(1)),
        ])),
        _ => None,
    }
}

fn to(start: f64, duration: f64, channel: &str, target: f64) -> Value {
    table(vec![
        ("start", f(start)),
        ("duration", f(duration)),
        (channel, f(target)),
    ])
}

/// The trajectory `{x0, p_mean0, moves}` of preset `name` (`paper`: shaped like the paper's Fig. 4).
pub fn trajectory_preset(name: &str) -> Option<Value> {
    if name != "paper" {
        return None;
    }
    let (x, p) = ("x", "p_mean");
    let moves = vec![
        to(1.0, 1.0, x, 0.02),
        to(3.0, 1.5, x, 0.29),
        to(5.5, 1.5, x, 0.02),
        to(8.0, 1.0, x, 0.155),
        to(10.0, 1.0, p, 5e5),
        to(12.0, 0.3, x, 0.135),
        to(13.0, 0.3, x, 0.115),
        to(14.0, 0.3, x, 0.095),
        to(15.0, 0.6, x, 0.155),
        to(16.6, 1.0, p, 4e5),
        to(18.6, 1.0, x, 0.05),
        to(20.6, 1.0, x, 0.25),
        to(22.6, 1.0, x, 0.08),
        to(24.6, 1.0, x, 0.2),
        to(26.6, 0.8, x, 0.155),
    ];
    Some(table(vec![
        ("x0", f(0.155)),
        ("p_mean0", f(4e5)),
        ("moves", Value::List(moves)),
    ]))
}
