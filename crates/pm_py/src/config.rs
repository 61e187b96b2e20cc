//! Conversion of the normalised scenario tables (dicts made by `pm_axis.Scenario`) into core parameter
//! structs. Python checks keys and types; the core validates values and names the offending key.

use crate::errors::invalid;
use pm_core::params::{ForceMap, FrictionParams, PlantParams, ValveParams};
use pm_core::poly::Cubic;
use pm_core::sensors::SensorParams;
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// Required float `key` of table `d` (error names `path`).
pub fn f64_of(d: &Bound<'_, PyDict>, key: &str, path: &str) -> PyResult<f64> {
    match d.get_item(key)? {
        Some(v) => v
            .extract::<f64>()
            .map_err(|_| invalid(format!("{path}: must be a number"))),
        None => Err(invalid(format!("{path}: missing"))),
    }
}

/// Required sub-table `key` of `d`.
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

fn cubic_of(d: &Bound<'_, PyDict>, key: &str, path: &str) -> PyResult<Cubic> {
    let v: Vec<f64> = match d.get_item(key)? {
        Some(v) => v
            .extract()
            .map_err(|_| invalid(format!("{path}: must be a list of 4 numbers")))?,
        None => return Err(invalid(format!("{path}: missing"))),
    };
    let c: [f64; 4] = v
        .try_into()
        .map_err(|_| invalid(format!("{path}: must be a list of 4 numbers")))?;
    Ok(Cubic(c))
}

/// The force map of a `plant.force_map` value: a name or `{fbar, f}`.
pub fn force_map_of(v: &Bound<'_, PyAny>) -> PyResult<ForceMap> {
    if let Ok(name) = v.extract::<String>() {
        return match name.as_str() {
            "datasheet" => Ok(ForceMap::DATASHEET),
            "martens" => Ok(ForceMap::MARTENS),
            _ => Err(invalid(format!(
                "plant.force_map: unknown map {name:?} (datasheet | martens | {{fbar, f}})"
            ))),
        };
    }
    let d = v
        .cast::<PyDict>()
        .map_err(|_| invalid("plant.force_map: must be a name or a table {fbar, f}"))?;
    Ok(ForceMap {
        fbar: cubic_of(d, "fbar", "plant.force_map.fbar")?,
        f: cubic_of(d, "f", "plant.force_map.f")?,
    })
}

/// Plant parameters from the normalised `[plant]` table, validated.
pub fn plant_params(d: &Bound<'_, PyDict>) -> PyResult<PlantParams> {
    let mut p = PlantParams::NOMINAL;
    if let Some(fm) = d.get_item("force_map")? {
        p.axis.force_map = force_map_of(&fm)?;
    }
    p.axis.mass = f64_of(d, "mass", "plant.mass")?;
    p.supply_pressure = f64_of(d, "supply_pressure", "plant.supply_pressure")?;
    p.integration_step = f64_of(d, "integration_step", "plant.integration_step")?;
    let v = table_of(d, "valve", "plant.valve")?;
    p.valve = ValveParams {
        sonic_conductance: f64_of(&v, "sonic_conductance", "plant.valve.sonic_conductance")?,
        critical_ratio: f64_of(&v, "critical_ratio", "plant.valve.critical_ratio")?,
        time_constant: f64_of(&v, "time_constant", "plant.valve.time_constant")?,
    };
    p.friction = match d.get_item("friction")? {
        None => None,
        Some(f) if f.extract::<bool>().is_ok_and(|b| !b) => None,
        Some(f) => {
            let f = f
                .cast_into::<PyDict>()
                .map_err(|_| invalid("plant.friction: must be false or a table"))?;
            Some(FrictionParams {
                coulomb: f64_of(&f, "coulomb", "plant.friction.coulomb")?,
                static_force: f64_of(&f, "static", "plant.friction.static")?,
                stribeck_velocity: f64_of(
                    &f,
                    "stribeck_velocity",
                    "plant.friction.stribeck_velocity",
                )?,
                viscous: f64_of(&f, "viscous", "plant.friction.viscous")?,
            })
        }
    };
    p.validated().map_err(crate::errors::to_py)
}

/// Sensor parameters from the normalised `[sensors]` table, validated.
pub fn sensor_params(d: &Bound<'_, PyDict>) -> PyResult<SensorParams> {
    let seed: i64 = match d.get_item("seed")? {
        Some(s) => s
            .extract()
            .map_err(|_| invalid("sensors.seed: must be an integer"))?,
        None => 0,
    };
    if seed < 0 {
        return Err(invalid(format!("sensors.seed: must be >= 0 (got {seed})")));
    }
    SensorParams {
        position_noise: f64_of(d, "position_noise", "sensors.position_noise")?,
        velocity_noise: f64_of(d, "velocity_noise", "sensors.velocity_noise")?,
        pressure_noise: f64_of(d, "pressure_noise", "sensors.pressure_noise")?,
        seed: seed as u64,
    }
    .validated()
    .map_err(crate::errors::to_py)
}
