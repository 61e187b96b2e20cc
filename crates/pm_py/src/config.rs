//! Conversion of the normalised scenario tables (dicts made by `pm_axis.Scenario`) into core parameter
//! structs. Python checks keys and types; the core validates values and names the offending key.

use crate::errors::{invalid, to_py};
use pm_core::cascade::{CascadeConfig, PressureReference};
use pm_core::nmpc::{Discretisation, Initialisation, NmpcConfig};
use pm_core::params::{ForceMap, FrictionParams, PlantParams, ValveParams};
use pm_core::poly::Cubic;
use pm_core::pressure::{PressureOptions, PressureTuning};
use pm_core::sensors::SensorParams;
use pm_core::simulation::SimConfig;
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

fn str_of(d: &Bound<'_, PyDict>, key: &str, path: &str) -> PyResult<String> {
    match d.get_item(key)? {
        Some(v) => v
            .extract::<String>()
            .map_err(|_| invalid(format!("{path}: must be a string"))),
        None => Err(invalid(format!("{path}: missing"))),
    }
}

fn usize_of(d: &Bound<'_, PyDict>, key: &str, path: &str) -> PyResult<usize> {
    match d.get_item(key)? {
        Some(v) => v
            .extract::<usize>()
            .map_err(|_| invalid(format!("{path}: must be a non-negative integer"))),
        None => Err(invalid(format!("{path}: missing"))),
    }
}

fn bool_of(d: &Bound<'_, PyDict>, key: &str, path: &str) -> PyResult<bool> {
    match d.get_item(key)? {
        Some(v) => v
            .extract::<bool>()
            .map_err(|_| invalid(format!("{path}: must be true or false"))),
        None => Err(invalid(format!("{path}: missing"))),
    }
}

/// The `constraint_penalty` value: `None`/`false` (off) or a weight; `true` is an error (no weight).
pub fn penalty_of(v: &Bound<'_, PyAny>) -> PyResult<Option<f64>> {
    if v.is_none() {
        return Ok(None);
    }
    if let Ok(b) = v.extract::<bool>() {
        if b {
            return Err(invalid(
                "controller.constraint_penalty: must be None/false or a weight, not true",
            ));
        }
        return Ok(None);
    }
    v.extract::<f64>().map(Some).map_err(|_| {
        invalid("controller.constraint_penalty: must be None/false or a weight (float)")
    })
}

/// NMPC settings from the normalised `[controller]` table (not yet validated).
pub fn nmpc_config(d: &Bound<'_, PyDict>) -> PyResult<NmpcConfig> {
    let limits: Vec<f64> = d
        .get_item("pressure_limits")?
        .ok_or_else(|| invalid("controller.pressure_limits: missing"))?
        .extract()
        .map_err(|_| invalid("controller.pressure_limits: must be [p_min, p_max]"))?;
    let limits: [f64; 2] = limits
        .try_into()
        .map_err(|_| invalid("controller.pressure_limits: must be [p_min, p_max]"))?;
    let penalty = match d.get_item("constraint_penalty")? {
        None => None,
        Some(v) => penalty_of(&v)?,
    };
    let points: Vec<usize> = match d.get_item("intermediate_points")? {
        None => Vec::new(),
        Some(v) => v.extract().map_err(|_| {
            invalid("controller.intermediate_points: must be a list of horizon indices")
        })?,
    };
    Ok(NmpcConfig {
        horizon: usize_of(d, "horizon", "controller.horizon")?,
        sample_time: f64_of(d, "sample_time", "controller.sample_time")?,
        discretisation: Discretisation::from_name(&str_of(
            d,
            "discretisation",
            "controller.discretisation",
        )?)
        .map_err(to_py)?,
        iterations: usize_of(d, "iterations", "controller.iterations")?,
        mu_relative: f64_of(d, "mu_relative", "controller.mu_relative")?,
        armijo: bool_of(d, "armijo", "controller.armijo")?,
        pressure_limits: limits,
        constraint_penalty: penalty,
        intermediate_points: points,
        mean_pressure_weight: f64_of(d, "mean_pressure_weight", "controller.mean_pressure_weight")?,
        initialisation: Initialisation::from_name(&str_of(
            d,
            "initialisation",
            "controller.initialisation",
        )?)
        .map_err(to_py)?,
        model_mass: f64_of(d, "model_mass", "controller.model_mass")?,
        ..NmpcConfig::default()
    })
}

/// Cascade settings from the normalised `[controller]` table, validated. The controller's valve model is
/// the nominal one on the nominal 7 bar supply, whatever the plant's (DESIGN §3).
pub fn cascade_config(d: &Bound<'_, PyDict>) -> PyResult<CascadeConfig> {
    let tuning = match d.get_item("pressure_weights")? {
        Some(w) => {
            let w = w
                .cast_into::<PyDict>()
                .map_err(|_| invalid("controller.pressure_weights: must be a table {q, r}"))?;
            PressureTuning::Weights {
                q: f64_of(&w, "q", "controller.pressure_weights.q")?,
                r: f64_of(&w, "r", "controller.pressure_weights.r")?,
            }
        }
        None => PressureTuning::Bandwidth(f64_of(
            d,
            "pressure_bandwidth",
            "controller.pressure_bandwidth",
        )?),
    };
    let cfg = CascadeConfig {
        nmpc: nmpc_config(d)?,
        inner_sample_time: f64_of(d, "inner_sample_time", "controller.inner_sample_time")?,
        pressure: PressureOptions {
            lukes_degree: usize_of(d, "lukes_degree", "controller.lukes_degree")?,
            tuning,
            ..PressureOptions::default()
        },
        observer: bool_of(d, "observer", "controller.observer")?,
        observer_bandwidth: f64_of(d, "observer_bandwidth", "controller.observer_bandwidth")?,
        pressure_reference: match d.get_item("pressure_reference")? {
            None => PressureReference::Ramp,
            Some(_) => PressureReference::from_name(&str_of(
                d,
                "pressure_reference",
                "controller.pressure_reference",
            )?)
            .map_err(to_py)?,
        },
    };
    cfg.validate().map_err(to_py)?;
    Ok(cfg)
}

/// The whole closed-loop configuration from a normalised scenario dict.
pub fn sim_config(scenario: &Bound<'_, PyDict>) -> PyResult<SimConfig> {
    let plant = plant_params(&table_of(scenario, "plant", "plant")?)?;
    Ok(SimConfig {
        sensors: sensor_params(&table_of(scenario, "sensors", "sensors")?)?,
        controller: cascade_config(&table_of(scenario, "controller", "controller")?)?,
        duration: f64_of(scenario, "duration", "duration")?,
        plant,
    })
}

/// The core's defaults as scenario tables: `plant` (nominal), `rig_friction` and `controller`, so that
/// `pm_axis.Scenario` fills in the very values the core uses.
#[pyfunction]
pub fn defaults(py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
    let p = PlantParams::NOMINAL;
    let plant = PyDict::new(py);
    plant.set_item("mass", p.axis.mass)?;
    plant.set_item("supply_pressure", p.supply_pressure)?;
    let valve = PyDict::new(py);
    valve.set_item("sonic_conductance", p.valve.sonic_conductance)?;
    valve.set_item("critical_ratio", p.valve.critical_ratio)?;
    valve.set_item("time_constant", p.valve.time_constant)?;
    plant.set_item("valve", valve)?;
    plant.set_item("integration_step", p.integration_step)?;
    let f = FrictionParams::RIG;
    let friction = PyDict::new(py);
    friction.set_item("coulomb", f.coulomb)?;
    friction.set_item("static", f.static_force)?;
    friction.set_item("stribeck_velocity", f.stribeck_velocity)?;
    friction.set_item("viscous", f.viscous)?;
    let c = CascadeConfig::default();
    let n = &c.nmpc;
    let ctrl = PyDict::new(py);
    ctrl.set_item("model_mass", n.model_mass)?;
    ctrl.set_item("horizon", n.horizon)?;
    ctrl.set_item("sample_time", n.sample_time)?;
    ctrl.set_item("inner_sample_time", c.inner_sample_time)?;
    ctrl.set_item("discretisation", n.discretisation.name())?;
    ctrl.set_item("iterations", n.iterations)?;
    ctrl.set_item("mu_relative", n.mu_relative)?;
    ctrl.set_item("armijo", n.armijo)?;
    ctrl.set_item("pressure_limits", n.pressure_limits.to_vec())?;
    match n.constraint_penalty {
        Some(w) => ctrl.set_item("constraint_penalty", w)?,
        None => ctrl.set_item("constraint_penalty", false)?,
    }
    ctrl.set_item("intermediate_points", n.intermediate_points.clone())?;
    ctrl.set_item("mean_pressure_weight", n.mean_pressure_weight)?;
    ctrl.set_item("initialisation", n.initialisation.name())?;
    ctrl.set_item("lukes_degree", c.pressure.lukes_degree)?;
    match c.pressure.tuning {
        PressureTuning::Bandwidth(s) => ctrl.set_item("pressure_bandwidth", s)?,
        PressureTuning::Weights { q, r } => {
            let w = PyDict::new(py);
            w.set_item("q", q)?;
            w.set_item("r", r)?;
            ctrl.set_item("pressure_weights", w)?
        }
    }
    ctrl.set_item("observer", c.observer)?;
    ctrl.set_item("observer_bandwidth", c.observer_bandwidth)?;
    ctrl.set_item("pressure_reference", c.pressure_reference.name())?;
    let out = PyDict::new(py);
    out.set_item("plant", plant)?;
    out.set_item("rig_friction", friction)?;
    out.set_item("controller", ctrl)?;
    Ok(out)
}
