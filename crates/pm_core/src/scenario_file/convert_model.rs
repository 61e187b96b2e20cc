//! Normalised `[plant]`, `[controller.model]` and `[sensors]` tables into the core's parameter structs,
//! validated (the core names the offending key); the members read by name, an error naming the key.

use super::config_error::ConfigError;
use crate::consts::GAS_CONSTANT;
use crate::limits::Section;
use crate::params::{
    ForceMap, FrictionParams, HysteresisKeys, HysteresisParams, LoopEffects, ModelParams,
    PlantEffects, PlantParams, ReservoirParams, SensorParams, ValveParams, VelocitySource,
    VolumeMap, PLANT_HYSTERESIS,
};
use crate::poly::Cubic;
use crate::value::Value;

pub(super) fn bad<T>(msg: String) -> Result<T, ConfigError> {
    Err(ConfigError::Invalid(msg))
}

fn member<'a>(d: &'a Value, key: &str, path: &str) -> Result<&'a Value, ConfigError> {
    d.get(key)
        .ok_or_else(|| ConfigError::Invalid(format!("{path}: missing")))
}

/// Number `key` of table `d` (the error names `path`).
pub fn f64_of(d: &Value, key: &str, path: &str) -> Result<f64, ConfigError> {
    member(d, key, path)?
        .as_f64()
        .ok_or_else(|| ConfigError::Invalid(format!("{path}: must be a number")))
}

/// Number `key` of table `d`, 0 when absent.
fn f64_or_zero(d: &Value, key: &str, path: &str) -> Result<f64, ConfigError> {
    if d.contains(key) {
        f64_of(d, key, path)
    } else {
        Ok(0.0)
    }
}

/// Whole number >= 0 `key` of table `d`.
pub fn usize_of(d: &Value, key: &str, path: &str) -> Result<usize, ConfigError> {
    match member(d, key, path)? {
        Value::Int(i) if *i >= 0 => Ok(*i as usize),
        _ => bad(format!("{path}: must be a non-negative integer")),
    }
}

/// Flag `key` of table `d`.
pub fn bool_of(d: &Value, key: &str, path: &str) -> Result<bool, ConfigError> {
    match member(d, key, path)? {
        Value::Bool(b) => Ok(*b),
        _ => bad(format!("{path}: must be true or false")),
    }
}

/// Text `key` of table `d`.
pub fn str_of<'a>(d: &'a Value, key: &str, path: &str) -> Result<&'a str, ConfigError> {
    member(d, key, path)?
        .as_str()
        .ok_or_else(|| ConfigError::Invalid(format!("{path}: must be a string")))
}

/// Table `key` of table `d`.
pub fn table_of<'a>(d: &'a Value, key: &str, path: &str) -> Result<&'a Value, ConfigError> {
    let v = member(d, key, path)?;
    if v.is_table() {
        Ok(v)
    } else {
        bad(format!("{path}: must be a table"))
    }
}

/// A list of numbers `key` of table `d`.
pub fn floats_of(d: &Value, key: &str, path: &str) -> Result<Vec<f64>, ConfigError> {
    match member(d, key, path)? {
        Value::List(items) => items
            .iter()
            .map(|x| x.as_f64())
            .collect::<Option<Vec<f64>>>()
            .ok_or_else(|| ConfigError::Invalid(format!("{path}: must be a list of numbers"))),
        _ => bad(format!("{path}: must be a list of numbers")),
    }
}

fn cubic_of(d: &Value, key: &str, path: &str) -> Result<Cubic, ConfigError> {
    let c: [f64; 4] = floats_of(d, key, path)?
        .try_into()
        .map_err(|_| ConfigError::Invalid(format!("{path}: must be a list of 4 numbers")))?;
    Ok(Cubic(c))
}

/// Table `key` of `d` if it is a table (None when absent or `false`).
fn optional_table<'a>(
    d: &'a Value,
    key: &str,
    path: &str,
) -> Result<Option<&'a Value>, ConfigError> {
    match d.get(key) {
        None | Some(Value::Bool(false)) => Ok(None),
        Some(v) if v.is_table() => Ok(Some(v)),
        Some(_) => bad(format!("{path}: must be false or a table")),
    }
}

/// The force map of a `force_map` value: a preset name or `{fbar, f}` (`path` names the key).
pub fn force_map_of(v: &Value, path: &str) -> Result<ForceMap, ConfigError> {
    match v {
        Value::Str(name) => match name.as_str() {
            "datasheet" => Ok(ForceMap::DATASHEET),
            "martens" => Ok(ForceMap::MARTENS),
            _ => bad(format!(
                "{path}: unknown map {name:?} (datasheet | martens | {{fbar, f}})"
            )),
        },
        Value::Table(_) => Ok(ForceMap {
            fbar: cubic_of(v, "fbar", &format!("{path}.fbar"))?,
            f: cubic_of(v, "f", &format!("{path}.f"))?,
        }),
        _ => bad(format!("{path}: must be a name or a table {{fbar, f}}")),
    }
}

fn volume_map_of(v: &Value, path: &str) -> Result<VolumeMap, ConfigError> {
    match v {
        Value::Str(name) if name == "nominal" => Ok(VolumeMap::NOMINAL),
        Value::Str(name) => bad(format!(
            "{path}: unknown map {name:?} (nominal | {{a, b0, b1}})"
        )),
        Value::Table(_) => Ok(VolumeMap {
            a: cubic_of(v, "a", &format!("{path}.a"))?,
            b0: f64_of(v, "b0", &format!("{path}.b0"))?,
            b1: f64_of(v, "b1", &format!("{path}.b1"))?,
        }),
        _ => bad(format!("{path}: must be a name or a table {{a, b0, b1}}")),
    }
}

fn friction_of(f: &Value, pre: &str) -> Result<FrictionParams, ConfigError> {
    let path = |k: &str| format!("{pre}friction.{k}");
    Ok(FrictionParams {
        coulomb: f64_of(f, "coulomb", &path("coulomb"))?,
        static_force: f64_of(f, "static", &path("static"))?,
        stribeck_velocity: f64_of(f, "stribeck_velocity", &path("stribeck_velocity"))?,
        viscous: f64_of(f, "viscous", &path("viscous"))?,
    })
}

/// The model keys of a normalised `[plant]` or `[controller.model]` table (not yet validated).
pub fn model_params(d: &Value, section: Section) -> Result<ModelParams, ConfigError> {
    let pre = section.prefix();
    let path = |k: &str| format!("{pre}{k}");
    let mut m = ModelParams::NOMINAL;
    if let Some(fm) = d.get("force_map") {
        m.axis.force_map = force_map_of(fm, &path("force_map"))?;
    }
    if let Some(vm) = d.get("volume_map") {
        m.axis.volume = volume_map_of(vm, &path("volume_map"))?;
    }
    m.axis.mass = f64_of(d, "mass", &path("mass"))?;
    if d.contains("polytropic_exponent") {
        m.axis.n = f64_of(d, "polytropic_exponent", &path("polytropic_exponent"))?;
    }
    if d.contains("temperature") {
        m.axis.rt0 = GAS_CONSTANT * f64_of(d, "temperature", &path("temperature"))?;
    }
    m.supply_pressure = f64_of(d, "supply_pressure", &path("supply_pressure"))?;
    let v = table_of(d, "valve", &path("valve"))?;
    m.valve = ValveParams {
        sonic_conductance: f64_of(v, "sonic_conductance", &path("valve.sonic_conductance"))?,
        critical_ratio: f64_of(v, "critical_ratio", &path("valve.critical_ratio"))?,
        time_constant: f64_of(v, "time_constant", &path("valve.time_constant"))?,
    };
    m.friction = match optional_table(d, "friction", &path("friction"))? {
        None => None,
        Some(f) => Some(friction_of(f, pre)?),
    };
    Ok(m)
}

/// The `hysteresis` member of table `d` (false: none) with the keys `keys`, validated.
pub fn hysteresis_of(
    d: &Value,
    keys: &HysteresisKeys,
) -> Result<Option<HysteresisParams>, ConfigError> {
    let table = keys.force.trim_end_matches(".force");
    match optional_table(d, "hysteresis", table)? {
        None => Ok(None),
        Some(h) => Ok(Some(
            HysteresisParams {
                force: f64_of(h, "force", keys.force)?,
                deflection: f64_of(h, "deflection", keys.deflection)?,
                elements: usize_of(h, "elements", keys.elements)?,
                reference_pressure: f64_of(h, "reference_pressure", keys.reference_pressure)?,
            }
            .validated_at(keys)?,
        )),
    }
}

fn plant_effects(d: &Value) -> Result<PlantEffects, ConfigError> {
    let hysteresis = hysteresis_of(d, &PLANT_HYSTERESIS)?;
    let reservoir = match optional_table(d, "supply_reservoir", "plant.supply_reservoir")? {
        None => None,
        Some(r) => {
            let path = |k: &str| format!("plant.supply_reservoir.{k}");
            Some(ReservoirParams {
                volume: f64_of(r, "volume", &path("volume"))?,
                line_conductance: f64_of(r, "line_conductance", &path("line_conductance"))?,
                polytropic_exponent: f64_of(
                    r,
                    "polytropic_exponent",
                    &path("polytropic_exponent"),
                )?,
            })
        }
    };
    Ok(PlantEffects {
        hysteresis,
        reservoir,
    })
}

/// Plant parameters from the normalised `[plant]` table, validated.
pub fn plant_params(d: &Value) -> Result<PlantParams, ConfigError> {
    let mut p = PlantParams::with_model(model_params(d, Section::Plant)?);
    p.integration_step = f64_of(d, "integration_step", "plant.integration_step")?;
    p.effects = plant_effects(d)?;
    Ok(p.validated()?)
}

/// The controller's model from a normalised `[controller.model]` table, validated.
pub fn controller_model(d: &Value) -> Result<ModelParams, ConfigError> {
    let m = model_params(d, Section::ControllerModel)?;
    m.validate(Section::ControllerModel)?;
    Ok(m)
}

/// The measuring chain's effects from the normalised `[sensors]` table and the computation delay from
/// `[controller]`, validated.
pub fn loop_effects(s: &Value, c: &Value) -> Result<LoopEffects, ConfigError> {
    Ok(LoopEffects {
        position_delay: f64_or_zero(s, "position_delay", "sensors.position_delay")?,
        pressure_delay: f64_or_zero(s, "pressure_delay", "sensors.pressure_delay")?,
        position_resolution: f64_or_zero(s, "position_resolution", "sensors.position_resolution")?,
        pressure_resolution: f64_or_zero(s, "pressure_resolution", "sensors.pressure_resolution")?,
        velocity: match s.get("velocity") {
            None => VelocitySource::Measured,
            Some(_) => VelocitySource::from_name(str_of(s, "velocity", "sensors.velocity")?)?,
        },
        velocity_filter: f64_or_zero(s, "velocity_filter", "sensors.velocity_filter")?,
        compute_delay: f64_or_zero(c, "compute_delay", "controller.compute_delay")?,
    }
    .validated()?)
}

/// Sensor parameters from the normalised `[sensors]` table, validated.
pub fn sensor_params(d: &Value) -> Result<SensorParams, ConfigError> {
    let seed = match d.get("seed") {
        None => 0,
        Some(Value::Int(i)) if *i >= 0 => *i as u64,
        Some(Value::Int(i)) => return bad(format!("sensors.seed: must be >= 0 (got {i})")),
        Some(_) => return bad("sensors.seed: must be an integer".into()),
    };
    Ok(SensorParams {
        position_noise: f64_of(d, "position_noise", "sensors.position_noise")?,
        velocity_noise: f64_of(d, "velocity_noise", "sensors.velocity_noise")?,
        pressure_noise: f64_of(d, "pressure_noise", "sensors.pressure_noise")?,
        seed,
    }
    .validated()?)
}
