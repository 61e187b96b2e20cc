//! Conversion of the normalised `[controller]`, `[trajectory]`, `[supervisor]` and `[[faults]]` tables
//! and of a whole scenario into the core's configurations (the model and plant tables are
//! `crate::config`'s); the core validates the values again and names the offending key.

use crate::config::{
    bool_of, controller_model, f64_of, loop_effects, plant_params, sensor_params, str_of, table_of,
    usize_of,
};
use crate::errors::{invalid, to_py};
use pm_core::cascade::{CascadeConfig, PressureReference};
use pm_core::faults::Fault;
use pm_core::nmpc::{Discretisation, Initialisation, NmpcConfig};
use pm_core::observer::ObserverEstimate;
use pm_core::pressure::{PressureLaw, PressureOptions, PressureTuning};
use pm_core::scenario::SimConfig;
use pm_core::supervisor::SupervisorConfig;
use pm_core::trajectory::{Move, Moves};
use pyo3::prelude::*;
use pyo3::types::PyDict;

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
        ..NmpcConfig::default()
    })
}

/// Cascade settings from the normalised `[controller]` table (its model from `[controller.model]`),
/// validated.
pub fn cascade_config(d: &Bound<'_, PyDict>) -> PyResult<CascadeConfig> {
    let model = controller_model(&table_of(d, "model", "controller.model")?)?;
    let mut nmpc = nmpc_config(d)?;
    nmpc.model_mass = model.axis.mass;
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
    let law = match d.get_item("pressure_law")? {
        None => PressureLaw::Scalar,
        Some(v) if v.extract::<String>().is_ok_and(|s| s == "scalar") => PressureLaw::Scalar,
        Some(v) => {
            let t = v.cast_into::<PyDict>().map_err(|_| {
                invalid("controller.pressure_law: must be \"scalar\" or a table {mean_bandwidth, difference_bandwidth}")
            })?;
            PressureLaw::Coupled {
                mean_bandwidth: f64_of(
                    &t,
                    "mean_bandwidth",
                    "controller.pressure_law.mean_bandwidth",
                )?,
                difference_bandwidth: f64_of(
                    &t,
                    "difference_bandwidth",
                    "controller.pressure_law.difference_bandwidth",
                )?,
            }
        }
    };
    let cfg = CascadeConfig {
        nmpc,
        model,
        inner_sample_time: f64_of(d, "inner_sample_time", "controller.inner_sample_time")?,
        pressure: PressureOptions {
            lukes_degree: usize_of(d, "lukes_degree", "controller.lukes_degree")?,
            tuning,
            law,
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
        observer_estimate: ObserverEstimate::from_name(&str_of(
            d,
            "observer_estimate",
            "controller.observer_estimate",
        )?)
        .map_err(to_py)?,
    };
    cfg.validate().map_err(to_py)?;
    Ok(cfg)
}

/// The trajectory of a normalised, resolved `trajectory` table `{x0, p_mean0, moves}`.
pub fn moves_of(t: &Bound<'_, PyDict>) -> PyResult<Moves> {
    let x0 = f64_of(t, "x0", "trajectory.x0")?;
    let p_mean0 = f64_of(t, "p_mean0", "trajectory.p_mean0")?;
    let list = t
        .get_item("moves")?
        .ok_or_else(|| invalid("trajectory.moves: missing"))?;
    let mut moves = Vec::new();
    for (i, m) in list.try_iter()?.enumerate() {
        let m = m?
            .cast_into::<PyDict>()
            .map_err(|_| invalid(format!("trajectory.moves[{i}]: must be a table")))?;
        let path = |k: &str| format!("trajectory.moves[{i}].{k}");
        let start = f64_of(&m, "start", &path("start"))?;
        let duration = f64_of(&m, "duration", &path("duration"))?;
        moves.push(if m.contains("x")? {
            Move::position(start, duration, f64_of(&m, "x", &path("x"))?)
        } else {
            Move::mean_pressure(start, duration, f64_of(&m, "p_mean", &path("p_mean"))?)
        });
    }
    Moves::new(x0, p_mean0, moves).map_err(to_py)
}

/// The whole closed-loop configuration and the trajectory from a normalised scenario dict (its
/// trajectory resolved to `{x0, p_mean0, moves}`).
pub fn sim_config(scenario: &Bound<'_, PyDict>) -> PyResult<(SimConfig, Moves)> {
    let plant = plant_params(&table_of(scenario, "plant", "plant")?)?;
    let (sensors, controller) = (
        table_of(scenario, "sensors", "sensors")?,
        table_of(scenario, "controller", "controller")?,
    );
    let cfg = SimConfig {
        sensors: sensor_params(&sensors)?,
        effects: loop_effects(&sensors, &controller)?,
        controller: cascade_config(&controller)?,
        duration: f64_of(scenario, "duration", "duration")?,
        record_interval: f64_of(scenario, "record_interval", "record_interval")?,
        supervisor: match scenario.get_item("supervisor")? {
            Some(v) => supervisor_config(
                &v.cast_into::<PyDict>()
                    .map_err(|_| invalid("supervisor: must be a table"))?,
            )?,
            None => SupervisorConfig::default(),
        },
        faults: match scenario.get_item("faults")? {
            Some(v) => faults_of(&v)?,
            None => Vec::new(),
        },
        plant,
    };
    cfg.supervisor
        .validate(cfg.controller.inner_sample_time)
        .map_err(to_py)?;
    cfg.samples().map_err(to_py)?;
    Ok((
        cfg,
        moves_of(&table_of(scenario, "trajectory", "trajectory")?)?,
    ))
}

/// The supervisor's settings from the normalised `[supervisor]` table (not yet validated).
pub fn supervisor_config(d: &Bound<'_, PyDict>) -> PyResult<SupervisorConfig> {
    let n = usize_of(d, "max_overruns", "supervisor.max_overruns")?;
    Ok(SupervisorConfig {
        enabled: bool_of(d, "enabled", "supervisor.enabled")?,
        hold_time: f64_of(d, "hold_time", "supervisor.hold_time")?,
        stop_margin: f64_of(d, "stop_margin", "supervisor.stop_margin")?,
        max_tracking_error: f64_of(d, "max_tracking_error", "supervisor.max_tracking_error")?,
        deadline: f64_of(d, "deadline", "supervisor.deadline")?,
        max_overruns: u32::try_from(n)
            .map_err(|_| invalid("supervisor.max_overruns: too large"))?,
    })
}

/// The faults of a normalised `faults` list; errors name `faults[i].<key>`.
pub fn faults_of(list: &Bound<'_, PyAny>) -> PyResult<Vec<Fault>> {
    let mut out = Vec::new();
    for (i, f) in list.try_iter()?.enumerate() {
        let f = f?
            .cast_into::<PyDict>()
            .map_err(|_| invalid(format!("faults[{i}]: must be a table")))?;
        let path = |k: &str| format!("faults[{i}].{k}");
        let channel: Option<String> = match f.get_item("channel")? {
            Some(c) => Some(
                c.extract()
                    .map_err(|_| invalid(format!("{}: must be a string", path("channel"))))?,
            ),
            None => None,
        };
        let fault = Fault::new(
            &str_of(&f, "kind", &path("kind"))?,
            channel.as_deref(),
            f64_of(&f, "start", &path("start"))?,
            f64_of(&f, "end", &path("end"))?,
            f64_of(&f, "value", &path("value"))?,
        )
        .map_err(|e| match e {
            pm_core::Error::InvalidInput { field, reason, .. } => invalid(format!(
                "{}: {reason}",
                field.replace("faults[]", &format!("faults[{i}]"))
            )),
            other => to_py(other),
        })?;
        out.push(fault);
    }
    Ok(out)
}
