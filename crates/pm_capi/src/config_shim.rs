//! TEMPORARY SHIM of `pm_core::scenario_file` (the port of the Python scenario normalisation, coming on
//! main): the same names and signatures, but it knows only the built-in `nominal`, made from the core's
//! defaults and the `paper` trajectory preset; every other built-in and every TOML text is a
//! `ConfigError` saying so. Delete this file and point `crate::config::scenario_file` at
//! `pm_core::scenario_file` when the module lands.

use pm_core::cascade::CascadeConfig;
use pm_core::params::{LoopEffects, PlantParams, SensorParams};
use pm_core::scenario::SimConfig;
use pm_core::supervisor::SupervisorConfig;
use pm_core::trajectory::{Move, Moves};
use std::fmt;

/// A scenario error: its message as Python words it.
#[derive(Debug, Clone, PartialEq)]
pub struct ConfigError(pub String);

impl fmt::Display for ConfigError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

/// A resolved scenario.
#[derive(Debug, Clone)]
pub struct ScenarioFile {
    /// Its name.
    pub name: String,
    /// The closed-loop configuration.
    pub sim: SimConfig,
    /// The trajectory.
    pub moves: Moves,
}

/// The shim's message for what it cannot do yet.
const NOT_YET: &str = "is not available yet: libpm_axis was built with the temporary configuration shim (only the built-in \"nominal\"); pm_core::scenario_file is not merged";

/// A scenario from its TOML text: not in the shim.
pub fn from_toml(_text: &str) -> Result<ScenarioFile, ConfigError> {
    Err(ConfigError(format!("scenario TOML {NOT_YET}")))
}

/// A built-in scenario: only `nominal` in the shim.
pub fn builtin(name: &str) -> Result<ScenarioFile, ConfigError> {
    match name {
        "nominal" => nominal(),
        "rig" | "rig_no_observer" | "rig_hard" | "rig_hard_no_observer" => {
            Err(ConfigError(format!("scenario {name:?} {NOT_YET}")))
        }
        _ => Err(ConfigError(format!(
            "scenario: unknown built-in {name:?} (known: nominal, rig, rig_no_observer, rig_hard, rig_hard_no_observer)"
        ))),
    }
}

/// `nominal`: the defaults, the `paper` trajectory, 2 s after its last move.
fn nominal() -> Result<ScenarioFile, ConfigError> {
    let x = Move::position;
    let p = Move::mean_pressure;
    let moves = vec![
        x(1.0, 1.0, 0.02),
        x(3.0, 1.5, 0.29),
        x(5.5, 1.5, 0.02),
        x(8.0, 1.0, 0.155),
        p(10.0, 1.0, 5e5),
        x(12.0, 0.3, 0.135),
        x(13.0, 0.3, 0.115),
        x(14.0, 0.3, 0.095),
        x(15.0, 0.6, 0.155),
        p(16.6, 1.0, 4e5),
        x(18.6, 1.0, 0.05),
        x(20.6, 1.0, 0.25),
        x(22.6, 1.0, 0.08),
        x(24.6, 1.0, 0.2),
        x(26.6, 0.8, 0.155),
    ];
    let moves = Moves::new(0.155, 4e5, moves).map_err(|e| ConfigError(e.to_string()))?;
    Ok(ScenarioFile {
        name: "nominal".to_string(),
        sim: SimConfig {
            plant: PlantParams::NOMINAL,
            sensors: SensorParams::NONE,
            controller: CascadeConfig::default(),
            duration: 27.4 + 2.0,
            record_interval: 5e-3,
            effects: LoopEffects::NONE,
            supervisor: SupervisorConfig::default(),
            faults: Vec::new(),
        },
        moves,
    })
}
