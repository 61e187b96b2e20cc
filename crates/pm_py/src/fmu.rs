//! The FMUs' model description and variable table (`pm_fmu`), for `pm_axis.fmu`: the export writes the
//! model description next to the FMU binary, docs/fmu.md shows the table.

use crate::errors::invalid;
use pm_axis_fmu::variables::{Causality, Kind, Start, VR_FIRST};
use pyo3::prelude::*;

/// A row of `fmu_variables`.
type VarRow = (String, u32, String, String, String, String, String);

fn kind_of(kind: &str) -> PyResult<Kind> {
    Kind::from_name(kind)
        .ok_or_else(|| invalid(format!("kind: must be 'controller' or 'rig', got {kind:?}")))
}

/// The `modelDescription.xml` of the `kind` FMU (`controller`, `rig`) for the scenario `toml` (the exact
/// text of the FMU's `resources/scenario.toml`).
#[pyfunction]
pub fn fmu_model_description(py: Python<'_>, kind: &str, toml: &str) -> PyResult<String> {
    let kind = kind_of(kind)?;
    let toml = toml.to_string();
    py.detach(move || pm_axis_fmu::model_description(kind, &toml))
        .map_err(invalid)
}

/// The Float64 variables of the `kind` FMU after `time`: `(name, value reference, causality, unit,
/// display unit, start, description)`, start being "" (an output), "0" or "start state".
#[pyfunction]
pub fn fmu_variables(kind: &str) -> PyResult<Vec<VarRow>> {
    let kind = kind_of(kind)?;
    Ok((VR_FIRST..)
        .zip(kind.variables())
        .map(|(vr, v)| {
            let start = match v.start {
                Start::None => "",
                Start::Zero => "0",
                Start::StartState(_) => "start state",
            };
            let causality = match v.causality {
                Causality::Input => "input",
                Causality::Output => "output",
            };
            (
                v.name.to_string(),
                vr,
                causality.to_string(),
                v.unit.to_string(),
                v.display_unit.to_string(),
                start.to_string(),
                v.description.to_string(),
            )
        })
        .collect())
}
