//! Normalised scenario tables (dicts made by `pm_axis.Scenario`) into the core's configurations: the
//! dict becomes a scenario tree and `pm_core::scenario_file` converts it (the one implementation, shared
//! with the C interface); errors become `InvalidInput` / `SolverError` naming the key.

use crate::errors::{invalid, to_py};
use crate::value::to_value;
use pm_core::cascade::CascadeConfig;
use pm_core::params::{ModelParams, PlantParams, SensorParams};
use pm_core::scenario::SimConfig;
use pm_core::scenario_file::{self as sf, ConfigError};
use pm_core::supervisor::SupervisorConfig;
use pm_core::trajectory::Moves;
use pm_core::value::Value;
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// A scenario error as the Python exception of its kind.
pub fn config_err(e: ConfigError) -> PyErr {
    match e {
        ConfigError::Invalid(m) => invalid(m),
        ConfigError::Core(e) => to_py(e),
    }
}

/// `Result` extension: map a scenario error to Python.
pub trait ConfigResult<T> {
    /// Converts the error side.
    fn cfg_err(self) -> PyResult<T>;
}

impl<T> ConfigResult<T> for Result<T, ConfigError> {
    fn cfg_err(self) -> PyResult<T> {
        self.map_err(config_err)
    }
}

fn tree(d: &Bound<'_, PyAny>) -> PyResult<Value> {
    to_value(d)
}

/// Plant parameters from the normalised `[plant]` table, validated.
pub fn plant_params(d: &Bound<'_, PyDict>) -> PyResult<PlantParams> {
    sf::plant_params(&tree(d)?).cfg_err()
}

/// The controller's model from a normalised `[controller.model]` table, validated.
pub fn controller_model(d: &Bound<'_, PyDict>) -> PyResult<ModelParams> {
    sf::controller_model(&tree(d)?).cfg_err()
}

/// Sensor parameters from the normalised `[sensors]` table, validated.
pub fn sensor_params(d: &Bound<'_, PyDict>) -> PyResult<SensorParams> {
    sf::sensor_params(&tree(d)?).cfg_err()
}

/// Cascade settings from the normalised `[controller]` table, validated.
pub fn cascade_config(d: &Bound<'_, PyDict>) -> PyResult<CascadeConfig> {
    sf::cascade_config(&tree(d)?).cfg_err()
}

/// The trajectory of a normalised, resolved `trajectory` table `{x0, p_mean0, moves}`.
pub fn moves_of(t: &Bound<'_, PyDict>) -> PyResult<Moves> {
    sf::moves_of(&tree(t)?).cfg_err()
}

/// The supervisor's settings from the normalised `[supervisor]` table.
pub fn supervisor_config(d: &Bound<'_, PyDict>) -> PyResult<SupervisorConfig> {
    sf::supervisor_config(&tree(d)?).cfg_err()
}

/// The `constraint_penalty` value: None/`false` (off) or a weight.
pub fn penalty_of(v: &Bound<'_, PyAny>) -> PyResult<Option<f64>> {
    sf::penalty_of(&tree(v)?).cfg_err()
}

/// The whole closed-loop configuration and the trajectory from a normalised scenario dict (its
/// trajectory resolved to `{x0, p_mean0, moves}`).
pub fn sim_config(scenario: &Bound<'_, PyDict>) -> PyResult<(SimConfig, Moves)> {
    sf::sim_config(&tree(scenario)?).cfg_err()
}

/// Table `key` of `d` (`InvalidInput` naming `path` when missing or no table).
pub fn table_of<'py>(
    d: &Bound<'py, PyDict>,
    key: &str,
    path: &str,
) -> PyResult<Bound<'py, PyDict>> {
    match d.get_item(key)? {
        Some(v) => v
            .cast_into::<PyDict>()
            .map_err(|_| invalid(format!("{path}: must be a table"))),
        None => Err(invalid(format!("{path}: missing"))),
    }
}
