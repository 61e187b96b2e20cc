//! Conversion of the normalised scenario tables (dicts made by `pm_axis.Scenario`, which checks keys,
//! types and ranges by the schema) into core parameter structs; the core validates the values again and
//! names the offending key.

use crate::errors::{invalid, to_py};
use pm_core::consts::GAS_CONSTANT;
use pm_core::limits::Section;
use pm_core::params::SensorParams;
use pm_core::params::{ForceMap, FrictionParams, ModelParams, PlantParams, ValveParams, VolumeMap};
use pm_core::params::{
    HysteresisParams, LoopEffects, PlantEffects, ReservoirParams, VelocitySource,
};
use pm_core::poly::Cubic;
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

/// The force map of a `force_map` value: a preset name or `{fbar, f}` (`path` names the key).
pub fn force_map_of(v: &Bound<'_, PyAny>, path: &str) -> PyResult<ForceMap> {
    if let Ok(name) = v.extract::<String>() {
        return match name.as_str() {
            "datasheet" => Ok(ForceMap::DATASHEET),
            "martens" => Ok(ForceMap::MARTENS),
            _ => Err(invalid(format!(
                "{path}: unknown map {name:?} (datasheet | martens | {{fbar, f}})"
            ))),
        };
    }
    let d = v
        .cast::<PyDict>()
        .map_err(|_| invalid(format!("{path}: must be a name or a table {{fbar, f}}")))?;
    Ok(ForceMap {
        fbar: cubic_of(d, "fbar", &format!("{path}.fbar"))?,
        f: cubic_of(d, "f", &format!("{path}.f"))?,
    })
}

/// The volume map of a `volume_map` value: `"nominal"` or `{a, b0, b1}`.
fn volume_map_of(v: &Bound<'_, PyAny>, path: &str) -> PyResult<VolumeMap> {
    if let Ok(name) = v.extract::<String>() {
        return match name.as_str() {
            "nominal" => Ok(VolumeMap::NOMINAL),
            _ => Err(invalid(format!(
                "{path}: unknown map {name:?} (nominal | {{a, b0, b1}})"
            ))),
        };
    }
    let d = v
        .cast::<PyDict>()
        .map_err(|_| invalid(format!("{path}: must be a name or a table {{a, b0, b1}}")))?;
    Ok(VolumeMap {
        a: cubic_of(d, "a", &format!("{path}.a"))?,
        b0: f64_of(d, "b0", &format!("{path}.b0"))?,
        b1: f64_of(d, "b1", &format!("{path}.b1"))?,
    })
}

/// The model keys of a normalised `[plant]` or `[controller.model]` table (not yet validated).
pub fn model_params(d: &Bound<'_, PyDict>, section: Section) -> PyResult<ModelParams> {
    let pre = section.prefix();
    let path = |k: &str| format!("{pre}{k}");
    let mut m = ModelParams::NOMINAL;
    if let Some(fm) = d.get_item("force_map")? {
        m.axis.force_map = force_map_of(&fm, &path("force_map"))?;
    }
    if let Some(vm) = d.get_item("volume_map")? {
        m.axis.volume = volume_map_of(&vm, &path("volume_map"))?;
    }
    m.axis.mass = f64_of(d, "mass", &path("mass"))?;
    if d.contains("polytropic_exponent")? {
        m.axis.n = f64_of(d, "polytropic_exponent", &path("polytropic_exponent"))?;
    }
    if d.contains("temperature")? {
        m.axis.rt0 = GAS_CONSTANT * f64_of(d, "temperature", &path("temperature"))?;
    }
    m.supply_pressure = f64_of(d, "supply_pressure", &path("supply_pressure"))?;
    let v = table_of(d, "valve", &path("valve"))?;
    m.valve = ValveParams {
        sonic_conductance: f64_of(&v, "sonic_conductance", &path("valve.sonic_conductance"))?,
        critical_ratio: f64_of(&v, "critical_ratio", &path("valve.critical_ratio"))?,
        time_constant: f64_of(&v, "time_constant", &path("valve.time_constant"))?,
    };
    m.friction = match d.get_item("friction")? {
        None => None,
        Some(f) if f.extract::<bool>().is_ok_and(|b| !b) => None,
        Some(f) => {
            let f = f
                .cast_into::<PyDict>()
                .map_err(|_| invalid(format!("{}: must be false or a table", path("friction"))))?;
            Some(FrictionParams {
                coulomb: f64_of(&f, "coulomb", &path("friction.coulomb"))?,
                static_force: f64_of(&f, "static", &path("friction.static"))?,
                stribeck_velocity: f64_of(
                    &f,
                    "stribeck_velocity",
                    &path("friction.stribeck_velocity"),
                )?,
                viscous: f64_of(&f, "viscous", &path("friction.viscous"))?,
            })
        }
    };
    Ok(m)
}

/// Table `key` of `d` if it is a table (`None` when absent or `false`; `true` is normalised to the
/// members' defaults before it gets here).
fn optional_table<'py>(
    d: &Bound<'py, PyDict>,
    key: &str,
    path: &str,
) -> PyResult<Option<Bound<'py, PyDict>>> {
    match d.get_item(key)? {
        None => Ok(None),
        Some(v) if v.extract::<bool>().is_ok_and(|b| !b) => Ok(None),
        Some(v) => v
            .cast_into::<PyDict>()
            .map(Some)
            .map_err(|_| invalid(format!("{path}: must be false or a table"))),
    }
}

/// The plant's effects from the normalised `[plant]` table (`hysteresis`, `supply_reservoir`).
fn plant_effects(d: &Bound<'_, PyDict>) -> PyResult<PlantEffects> {
    let hysteresis = match optional_table(d, "hysteresis", "plant.hysteresis")? {
        None => None,
        Some(h) => Some(HysteresisParams {
            force: f64_of(&h, "force", "plant.hysteresis.force")?,
            deflection: f64_of(&h, "deflection", "plant.hysteresis.deflection")?,
            elements: usize_of(&h, "elements", "plant.hysteresis.elements")?,
            reference_pressure: f64_of(
                &h,
                "reference_pressure",
                "plant.hysteresis.reference_pressure",
            )?,
        }),
    };
    let reservoir = match optional_table(d, "supply_reservoir", "plant.supply_reservoir")? {
        None => None,
        Some(r) => Some(ReservoirParams {
            volume: f64_of(&r, "volume", "plant.supply_reservoir.volume")?,
            line_conductance: f64_of(
                &r,
                "line_conductance",
                "plant.supply_reservoir.line_conductance",
            )?,
            polytropic_exponent: f64_of(
                &r,
                "polytropic_exponent",
                "plant.supply_reservoir.polytropic_exponent",
            )?,
        }),
    };
    Ok(PlantEffects {
        hysteresis,
        reservoir,
    })
}

/// Plant parameters from the normalised `[plant]` table, validated.
pub fn plant_params(d: &Bound<'_, PyDict>) -> PyResult<PlantParams> {
    let mut p = PlantParams::with_model(model_params(d, Section::Plant)?);
    p.integration_step = f64_of(d, "integration_step", "plant.integration_step")?;
    p.effects = plant_effects(d)?;
    p.validated().map_err(crate::errors::to_py)
}

/// The measuring chain's effects from the normalised `[sensors]` table and the computation delay from
/// `[controller]`, validated.
pub fn loop_effects(s: &Bound<'_, PyDict>, c: &Bound<'_, PyDict>) -> PyResult<LoopEffects> {
    let or_zero = |d: &Bound<'_, PyDict>, key: &str, path: &str| -> PyResult<f64> {
        if d.contains(key)? {
            f64_of(d, key, path)
        } else {
            Ok(0.0)
        }
    };
    LoopEffects {
        position_delay: or_zero(s, "position_delay", "sensors.position_delay")?,
        pressure_delay: or_zero(s, "pressure_delay", "sensors.pressure_delay")?,
        position_resolution: or_zero(s, "position_resolution", "sensors.position_resolution")?,
        pressure_resolution: or_zero(s, "pressure_resolution", "sensors.pressure_resolution")?,
        velocity: match s.get_item("velocity")? {
            None => VelocitySource::Measured,
            Some(_) => VelocitySource::from_name(&str_of(s, "velocity", "sensors.velocity")?)
                .map_err(to_py)?,
        },
        velocity_filter: or_zero(s, "velocity_filter", "sensors.velocity_filter")?,
        compute_delay: or_zero(c, "compute_delay", "controller.compute_delay")?,
    }
    .validated()
    .map_err(to_py)
}

/// The controller's model from a normalised `[controller.model]` table, validated.
pub fn controller_model(d: &Bound<'_, PyDict>) -> PyResult<ModelParams> {
    let m = model_params(d, Section::ControllerModel)?;
    m.validate(Section::ControllerModel).map_err(to_py)?;
    Ok(m)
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

pub fn str_of(d: &Bound<'_, PyDict>, key: &str, path: &str) -> PyResult<String> {
    match d.get_item(key)? {
        Some(v) => v
            .extract::<String>()
            .map_err(|_| invalid(format!("{path}: must be a string"))),
        None => Err(invalid(format!("{path}: missing"))),
    }
}

pub fn usize_of(d: &Bound<'_, PyDict>, key: &str, path: &str) -> PyResult<usize> {
    match d.get_item(key)? {
        Some(v) => v
            .extract::<usize>()
            .map_err(|_| invalid(format!("{path}: must be a non-negative integer"))),
        None => Err(invalid(format!("{path}: missing"))),
    }
}

pub fn bool_of(d: &Bound<'_, PyDict>, key: &str, path: &str) -> PyResult<bool> {
    match d.get_item(key)? {
        Some(v) => v
            .extract::<bool>()
            .map_err(|_| invalid(format!("{path}: must be true or false"))),
        None => Err(invalid(format!("{path}: missing"))),
    }
}
