//! A controller model as the members of a `[controller.model]` table, the inverse of what
//! `convert_model` reads from them: what a learned model is written as.

use crate::params::{AxisModel, FrictionParams, HysteresisParams};
use crate::value::Value;

fn floats(c: &[f64]) -> Value {
    Value::List(c.iter().map(|&x| Value::Float(x)).collect())
}

/// `{force_map = {fbar, f}, mass, friction, hysteresis}` of a model (friction and hysteresis `false`
/// without): the members of `[controller.model]` that online learning changes.
pub fn learned_members(
    axis: &AxisModel,
    friction: Option<&FrictionParams>,
    hysteresis: Option<&HysteresisParams>,
) -> Value {
    let mut fm = Value::table();
    fm.set("fbar", floats(&axis.force_map.fbar.0));
    fm.set("f", floats(&axis.force_map.f.0));
    let mut d = Value::table();
    d.set("force_map", fm);
    d.set("mass", Value::Float(axis.mass));
    d.set(
        "friction",
        friction.map_or(Value::Bool(false), |f| {
            let mut t = Value::table();
            t.set("coulomb", Value::Float(f.coulomb));
            t.set("static", Value::Float(f.static_force));
            t.set("stribeck_velocity", Value::Float(f.stribeck_velocity));
            t.set("viscous", Value::Float(f.viscous));
            t
        }),
    );
    d.set(
        "hysteresis",
        hysteresis.map_or(Value::Bool(false), |h| {
            let mut t = Value::table();
            t.set("force", Value::Float(h.force));
            t.set("deflection", Value::Float(h.deflection));
            t.set("elements", Value::Int(h.elements as i64));
            t.set("reference_pressure", Value::Float(h.reference_pressure));
            t
        }),
    );
    d
}

/// The scenario `tree` (every key, as `ScenarioFile::tree`) with `[controller.model]` updated by the
/// learned `members` (from [`learned_members`]) and no `base`: one self-contained scenario that runs the
/// next run from the learned model wherever it is copied (`pm-axis simulate --save-model`,
/// `pmx_runner_learned_toml`).
pub fn with_learned_model(tree: &Value, members: &Value) -> Value {
    let mut out = tree.clone();
    out.remove("base");
    let mut model = tree
        .get("controller")
        .and_then(|c| c.get("model"))
        .cloned()
        .unwrap_or_else(Value::table);
    if let Value::Table(m) = members {
        for (k, v) in m {
            model.set(k, v.clone());
        }
    }
    let mut controller = tree.get("controller").cloned().unwrap_or_else(Value::table);
    controller.set("model", model);
    out.set("controller", controller);
    out
}
