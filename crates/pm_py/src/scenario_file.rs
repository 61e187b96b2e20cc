//! Python access to the scenario rules of `pm_core::scenario_file` (`pm_axis.Scenario`,
//! `pm_axis.schema`, `pm_axis.trajectory` call them): normalising a scenario, a table, a value or a
//! trajectory, `base`, merging, the built-ins and presets, reading TOML, the pressures (47) a trajectory
//! needs.

use crate::config::{controller_model, moves_of, ConfigResult};
use crate::value::{to_py, to_value};
use pm_core::scenario_file::{self as sf, ScenarioFile};
use pm_core::value::Value;
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict};
use std::path::PathBuf;

/// The full scenario (every key, defaults filled in, the trajectory preset kept by name) of a dict as a
/// user wrote it, checked as `pm_axis.Scenario` checks it; a file `base` relative to `root`.
#[pyfunction]
#[pyo3(signature = (data, root=None))]
pub fn normalise_scenario<'py>(
    py: Python<'py>,
    data: &Bound<'py, PyAny>,
    root: Option<PathBuf>,
) -> PyResult<Bound<'py, PyAny>> {
    let s = ScenarioFile::from_value(&to_value(data)?, root.as_deref()).cfg_err()?;
    to_py(py, &s.tree)
}

/// The full scenario of a TOML file (its `base`, if a file, relative to it).
#[pyfunction]
pub fn scenario_file(py: Python<'_>, path: PathBuf) -> PyResult<Bound<'_, PyAny>> {
    let s = ScenarioFile::from_file(&path).cfg_err()?;
    to_py(py, &s.tree)
}

/// The table at schema `path` checked key by key with every default filled in (`shown` names it in
/// errors; members whose paths are in `skip` are left out).
#[pyfunction]
#[pyo3(signature = (v, path, shown=None, skip=Vec::new()))]
pub fn normalise_table<'py>(
    py: Python<'py>,
    v: &Bound<'py, PyAny>,
    path: &str,
    shown: Option<&str>,
    skip: Vec<String>,
) -> PyResult<Bound<'py, PyAny>> {
    let skip: Vec<&str> = skip.iter().map(String::as_str).collect();
    let t = sf::normalise_table(&to_value(v)?, path, shown.unwrap_or(path), &skip).cfg_err()?;
    to_py(py, &t)
}

/// `v` checked and normalised as the key at schema `path` (`shown` names it in errors).
#[pyfunction]
#[pyo3(signature = (path, v, shown=None))]
pub fn check_value<'py>(
    py: Python<'py>,
    path: &str,
    v: &Bound<'py, PyAny>,
    shown: Option<&str>,
) -> PyResult<Bound<'py, PyAny>> {
    let out = sf::check_value(path, &to_value(v)?, shown.unwrap_or(path)).cfg_err()?;
    to_py(py, &out)
}

/// The table at schema `path` with every member that has a default.
#[pyfunction]
pub fn defaults<'py>(py: Python<'py>, path: &str) -> PyResult<Bound<'py, PyAny>> {
    to_py(py, &sf::defaults(path))
}

/// A trajectory table checked by the schema (a preset stays `{"preset": name}`); `key` names it.
#[pyfunction]
#[pyo3(signature = (v, key="trajectory"))]
pub fn normalise_trajectory<'py>(
    py: Python<'py>,
    v: &Bound<'py, PyAny>,
    key: &str,
) -> PyResult<Bound<'py, PyAny>> {
    to_py(py, &sf::normalise_trajectory(&to_value(v)?, key).cfg_err()?)
}

/// The trajectory `{x0, p_mean0, moves}` of a normalised trajectory table (a preset replaced by its
/// moves).
#[pyfunction]
pub fn resolve_trajectory<'py>(
    py: Python<'py>,
    spec: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyAny>> {
    to_py(py, &sf::resolve_trajectory(&to_value(spec)?))
}

/// End of the last move of a normalised trajectory table, s (0 without moves).
#[pyfunction]
pub fn trajectory_end(spec: &Bound<'_, PyAny>) -> PyResult<f64> {
    Ok(sf::trajectory_end(&to_value(spec)?))
}

/// `data` over the keys of its `base` (a built-in name or a file relative to `root`).
#[pyfunction]
#[pyo3(signature = (data, root=None))]
pub fn with_base<'py>(
    py: Python<'py>,
    data: &Bound<'py, PyAny>,
    root: Option<PathBuf>,
) -> PyResult<Bound<'py, PyAny>> {
    to_py(
        py,
        &sf::with_base(&to_value(data)?, root.as_deref(), &[]).cfg_err()?,
    )
}

/// `new` over `base`, tables merged key by key (trajectory, force_map and volume_map replaced whole).
#[pyfunction]
pub fn merge<'py>(
    py: Python<'py>,
    base: &Bound<'py, PyAny>,
    new: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyAny>> {
    to_py(py, &sf::merge(&to_value(base)?, &to_value(new)?))
}

/// A scenario tree (a normalised scenario's dict) as TOML text, keys in order, numbers exact.
#[pyfunction]
pub fn scenario_toml(tree: &Bound<'_, PyAny>) -> PyResult<String> {
    Ok(sf::toml_text(&to_value(tree)?))
}

/// The scenario `tree` with `[controller.model]` updated by the learned `members` and no `base`: one
/// self-contained scenario (`pm_core::scenario_file::with_learned_model`, also the C ABI's).
#[pyfunction]
pub fn with_learned_model<'py>(
    py: Python<'py>,
    tree: &Bound<'py, PyAny>,
    members: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyAny>> {
    to_py(
        py,
        &sf::with_learned_model(&to_value(tree)?, &to_value(members)?),
    )
}

fn named<'py>(
    py: Python<'py>,
    names: &[&str],
    f: impl Fn(&str) -> Option<Value>,
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for n in names {
        if let Some(v) = f(n) {
            d.set_item(n, to_py(py, &v)?)?;
        }
    }
    Ok(d)
}

/// The built-in scenarios: name to the keys it sets over the defaults.
#[pyfunction]
pub fn builtin_scenarios(py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
    named(py, &sf::BUILTIN_NAMES, sf::builtin_overrides)
}

/// The controller presets: name to the settings it sets.
#[pyfunction]
pub fn controller_presets(py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
    named(py, &sf::CONTROLLER_PRESET_NAMES, sf::controller_preset)
}

/// The trajectory presets: name to `{x0, p_mean0, moves}`.
#[pyfunction]
pub fn trajectory_presets(py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
    named(py, &["paper"], sf::trajectory_preset)
}

/// The TOML document in `raw` (UTF-8); `InvalidInput` starting with `label` if it is not.
#[pyfunction]
pub fn parse_toml<'py>(
    py: Python<'py>,
    raw: &Bound<'py, PyBytes>,
    label: &str,
) -> PyResult<Bound<'py, PyAny>> {
    to_py(py, &sf::parse_toml_bytes(raw.as_bytes(), label).cfg_err()?)
}

/// The TOML file at `path`; `InvalidInput` naming it (or `label`) if it cannot be read or parsed.
#[pyfunction]
#[pyo3(signature = (path, label=None))]
pub fn read_toml<'py>(
    py: Python<'py>,
    path: PathBuf,
    label: Option<&str>,
) -> PyResult<Bound<'py, PyAny>> {
    to_py(py, &sf::read_toml(&path, label).cfg_err()?)
}

/// Raises `InvalidInput` naming the move if the pressures (47) that the resolved `trajectory` needs
/// (F_U = 0) on the controller's `model` (a normalised `[controller.model]` table) leave `limits`,
/// checked on the grid `dt`; `key` names the trajectory.
#[pyfunction]
pub fn check_pressures(
    trajectory: &Bound<'_, PyDict>,
    model: &Bound<'_, PyDict>,
    limits: (f64, f64),
    dt: f64,
    key: &str,
) -> PyResult<()> {
    let moves = moves_of(trajectory)?;
    let m = controller_model(model)?;
    sf::check_pressures(
        &to_value(trajectory)?,
        &moves,
        &m.axis,
        [limits.0, limits.1],
        dt,
        key,
    )
    .cfg_err()
}
