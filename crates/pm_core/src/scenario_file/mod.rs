//! Scenario files: what a user writes (a TOML document, a Python dict, a built-in name) resolved into the
//! full scenario and the core's configuration ([`ScenarioFile`]). The one implementation of the
//! scenario rules, for Python (`pm_axis.Scenario`) and the C interface alike: a `base` underneath, the
//! controller preset, every key checked against the schema ([`crate::schema`]) with its default filled
//! in, the trajectory (its preset, one target per move, no overlap), the derived duration, the rules
//! that relate several keys (checked by building the controller), and the pressures (47) the trajectory
//! needs on the controller's model. Every error is one line naming the key.

mod builtins;
mod config_error;
mod convert_controller;
mod convert_model;
mod merge;
mod model_out;
mod normalise;
mod resolve;
mod toml_in;
mod toml_out;

pub use builtins::{
    builtin_overrides, controller_preset, trajectory_preset, BUILTIN_NAMES,
    CONTROLLER_PRESET_NAMES, PRESET_KEYS,
};
pub use config_error::ConfigError;
pub use convert_controller::{
    cascade_config, faults_of, moves_of, nmpc_config, penalty_of, sim_config, supervisor_config,
};
pub use convert_model::{controller_model, plant_params, sensor_params};
pub use merge::merge;
pub use model_out::{learned_members, with_learned_model};
pub use normalise::{check_value, defaults, normalise_table, RENAMED};
pub use resolve::{normalise_trajectory, resolve_trajectory, trajectory_end, with_base};
pub use toml_in::{parse_toml, parse_toml_bytes, read_toml};
pub use toml_out::toml_text;

use crate::cascade::AxisController;
use crate::params::AxisModel;
use crate::scenario::SimConfig;
use crate::trajectory::{Moves, Reference};
use crate::value::{g_format, str_repr, Value};
use std::path::Path;

/// A resolved scenario: its full tree (every key, the trajectory preset kept by name) and what the core
/// runs.
#[derive(Debug, Clone)]
pub struct ScenarioFile {
    /// The scenario's name.
    pub name: String,
    /// Every key with its default filled in (`pm_axis.Scenario.to_dict()`).
    pub tree: Value,
    /// The closed-loop configuration.
    pub sim: SimConfig,
    /// The trajectory.
    pub moves: Moves,
}

/// The full tree with its trajectory resolved to `{x0, p_mean0, moves}` (the form the core reads).
pub fn resolved_tree(tree: &Value) -> Value {
    let mut out = tree.clone();
    if let Some(t) = tree.get("trajectory") {
        out.set("trajectory", resolve_trajectory(t));
    }
    out
}

/// An error naming the move if the pressures (47) that `moves` needs (F_U = 0) on `model` leave
/// `limits` on the grid `dt`. `spec` is the resolved trajectory table the moves came from (its moves
/// in the order given) and `key` names it.
pub fn check_pressures(
    spec: &Value,
    moves: &Moves,
    model: &AxisModel,
    limits: [f64; 2],
    dt: f64,
    key: &str,
) -> Result<(), ConfigError> {
    let Some((t, side, value)) = moves.pressure_violation(model, limits, dt)? else {
        return Ok(());
    };
    let given = match spec.get("moves") {
        Some(Value::List(m)) => m.as_slice(),
        _ => &[],
    };
    let num = |m: &Value, k: &str| m.get(k).and_then(Value::as_f64).unwrap_or(0.0);
    // The move responsible: the one running at t, else the last one started before t.
    let active = given
        .iter()
        .rposition(|m| num(m, "start") <= t && t <= num(m, "start") + num(m, "duration"));
    let earlier = given.iter().rposition(|m| num(m, "start") <= t);
    let place = match active.or(earlier) {
        Some(i) => format!("{key}.moves[{i}]"),
        None => format!("{key}.x0"),
    };
    Err(ConfigError::Invalid(format!(
        "{place}: needs {} = {} Pa at t = {t:.3} s (flat inverse model (47)), outside the pressure limits [{}, {}] Pa",
        ["p_l", "p_r"][side.min(1)],
        g_format(value, 4),
        g_format(limits[0], 6),
        g_format(limits[1], 6),
    )))
}

impl ScenarioFile {
    /// The scenario of `data` (a scenario tree as a user wrote it); a file `base` is read relative to
    /// `root` (the working folder without it).
    pub fn from_value(data: &Value, root: Option<&Path>) -> Result<Self, ConfigError> {
        Self::from_tree(resolve::normalise_tree(data, root)?)
    }

    /// The scenario of a full tree (as [`ScenarioFile::tree`] holds it), checked again.
    pub fn from_tree(tree: Value) -> Result<Self, ConfigError> {
        let resolved = resolved_tree(&tree);
        let (sim, moves) = sim_config(&resolved)?;
        // Rules that relate several keys (sample grid, horizon bounds, maps valid on the stroke): the
        // controller checks them when it is built, naming the key.
        let reference = Reference::from_moves(moves.clone(), sim.controller.inner_sample_time)?;
        AxisController::new(sim.controller.clone(), reference)?;
        let spec = resolved
            .get("trajectory")
            .cloned()
            .unwrap_or(Value::table());
        check_pressures(
            &spec,
            &moves,
            &sim.controller.model.axis,
            sim.controller.nmpc.pressure_limits,
            1e-3,
            "trajectory",
        )?;
        let name = tree
            .get("name")
            .and_then(Value::as_str)
            .unwrap_or("")
            .to_string();
        Ok(ScenarioFile {
            name,
            tree,
            sim,
            moves,
        })
    }

    /// The scenario of a TOML document (`base`, if a file, relative to the working folder).
    pub fn from_toml(text: &str) -> Result<Self, ConfigError> {
        Self::from_value(&parse_toml(text, "scenario")?, None)
    }

    /// The scenario of a TOML file (its `base`, if a file, relative to it).
    pub fn from_file(path: &Path) -> Result<Self, ConfigError> {
        Self::from_value(&read_toml(path, None)?, path.parent())
    }

    /// One of the built-in scenarios ([`BUILTIN_NAMES`]).
    pub fn builtin(name: &str) -> Result<Self, ConfigError> {
        match builtin_overrides(name) {
            Some(v) => Self::from_value(&v, None),
            None => Err(ConfigError::Invalid(format!(
                "scenario: unknown built-in {} (known: {})",
                str_repr(name),
                BUILTIN_NAMES.join(", ")
            ))),
        }
    }
}

#[cfg(test)]
mod tests;
