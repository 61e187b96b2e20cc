//! Normalised `[controller]`, `[trajectory]`, `[supervisor]` and `[[faults]]` tables and a whole
//! resolved scenario into the core's configurations, validated (the model and plant tables are
//! `convert_model`'s).

use super::config_error::ConfigError;
use super::convert_model::{
    bad, bool_of, controller_model, f64_of, floats_of, hysteresis_of, loop_effects, plant_params,
    sensor_params, str_of, table_of, usize_of,
};
use crate::cascade::{CascadeConfig, PressureReference};
use crate::error::Error;
use crate::faults::Fault;
use crate::learning::{BoundsGiven, LearningConfig};
use crate::nmpc::{Discretisation, Initialisation, NmpcConfig};
use crate::observer::ObserverEstimate;
use crate::params::CONTROLLER_HYSTERESIS;
use crate::pressure::{PressureLaw, PressureOptions, PressureTuning};
use crate::scenario::SimConfig;
use crate::supervisor::SupervisorConfig;
use crate::trajectory::{Move, Moves};
use crate::value::Value;

/// The `constraint_penalty` value: `false` (off) or a weight; `true` is an error (no weight).
pub fn penalty_of(v: &Value) -> Result<Option<f64>, ConfigError> {
    match v {
        Value::Bool(false) => Ok(None),
        Value::Other { type_name, .. } if type_name == "NoneType" => Ok(None),
        Value::Bool(true) => {
            bad("controller.constraint_penalty: must be None/false or a weight, not true".into())
        }
        _ => v.as_f64().map(Some).ok_or_else(|| {
            ConfigError::Invalid(
                "controller.constraint_penalty: must be None/false or a weight (float)".into(),
            )
        }),
    }
}

/// NMPC settings from the normalised `[controller]` table (not yet validated).
pub fn nmpc_config(d: &Value) -> Result<NmpcConfig, ConfigError> {
    let limits: [f64; 2] = floats_of(d, "pressure_limits", "controller.pressure_limits")?
        .try_into()
        .map_err(|_| {
            ConfigError::Invalid("controller.pressure_limits: must be [p_min, p_max]".into())
        })?;
    let penalty = match d.get("constraint_penalty") {
        None => None,
        Some(v) => penalty_of(v)?,
    };
    let points: Vec<usize> = match d.get("intermediate_points") {
        None => Vec::new(),
        Some(Value::List(items)) => items
            .iter()
            .map(|x| match x {
                Value::Int(i) if *i >= 0 => Some(*i as usize),
                _ => None,
            })
            .collect::<Option<Vec<usize>>>()
            .ok_or_else(|| {
                ConfigError::Invalid(
                    "controller.intermediate_points: must be a list of horizon indices".into(),
                )
            })?,
        Some(_) => {
            return bad("controller.intermediate_points: must be a list of horizon indices".into())
        }
    };
    Ok(NmpcConfig {
        horizon: usize_of(d, "horizon", "controller.horizon")?,
        sample_time: f64_of(d, "sample_time", "controller.sample_time")?,
        discretisation: Discretisation::from_name(str_of(
            d,
            "discretisation",
            "controller.discretisation",
        )?)?,
        iterations: usize_of(d, "iterations", "controller.iterations")?,
        mu_relative: f64_of(d, "mu_relative", "controller.mu_relative")?,
        armijo: bool_of(d, "armijo", "controller.armijo")?,
        pressure_limits: limits,
        constraint_penalty: penalty,
        intermediate_points: points,
        mean_pressure_weight: f64_of(d, "mean_pressure_weight", "controller.mean_pressure_weight")?,
        initialisation: Initialisation::from_name(str_of(
            d,
            "initialisation",
            "controller.initialisation",
        )?)?,
        ..NmpcConfig::default()
    })
}

fn pressure_tuning(d: &Value) -> Result<PressureTuning, ConfigError> {
    match d.get("pressure_weights") {
        Some(w) if w.is_table() => Ok(PressureTuning::Weights {
            q: f64_of(w, "q", "controller.pressure_weights.q")?,
            r: f64_of(w, "r", "controller.pressure_weights.r")?,
        }),
        Some(_) => bad("controller.pressure_weights: must be a table {q, r}".into()),
        None => Ok(PressureTuning::Bandwidth(f64_of(
            d,
            "pressure_bandwidth",
            "controller.pressure_bandwidth",
        )?)),
    }
}

fn pressure_law(d: &Value) -> Result<PressureLaw, ConfigError> {
    match d.get("pressure_law") {
        None => Ok(PressureLaw::Scalar),
        Some(Value::Str(s)) if s == "scalar" => Ok(PressureLaw::Scalar),
        Some(t) if t.is_table() => {
            let path = |k: &str| format!("controller.pressure_law.{k}");
            Ok(PressureLaw::Coupled {
                mean_bandwidth: f64_of(t, "mean_bandwidth", &path("mean_bandwidth"))?,
                difference_bandwidth: f64_of(
                    t,
                    "difference_bandwidth",
                    &path("difference_bandwidth"),
                )?,
            })
        }
        Some(_) => bad("controller.pressure_law: must be \"scalar\" or a table {mean_bandwidth, difference_bandwidth}".into()),
    }
}

/// The `[controller.learning]` settings (absent: off).
fn learning_config(d: &Value) -> Result<LearningConfig, ConfigError> {
    let Some(l) = d.get("learning") else {
        return Ok(LearningConfig::OFF);
    };
    let path = |k: &str| format!("controller.learning.{k}");
    let b = table_of(l, "bounds", "controller.learning.bounds")?;
    let pair = |k: &str| -> Result<Option<[f64; 2]>, ConfigError> {
        if b.get(k).is_none() {
            return Ok(None);
        }
        let v = floats_of(b, k, &format!("controller.learning.bounds.{k}"))?;
        match v.as_slice() {
            [lo, hi] => Ok(Some([*lo, *hi])),
            _ => bad(format!("controller.learning.bounds.{k}: must be [lo, hi]")),
        }
    };
    Ok(LearningConfig {
        enabled: bool_of(l, "enabled", &path("enabled"))?,
        force_map: bool_of(l, "force_map", &path("force_map"))?,
        friction: bool_of(l, "friction", &path("friction"))?,
        hysteresis: bool_of(l, "hysteresis", &path("hysteresis"))?,
        mass: bool_of(l, "mass", &path("mass"))?,
        offsets: bool_of(l, "offsets", &path("offsets"))?,
        calibrate: bool_of(l, "calibrate", &path("calibrate"))?,
        forgetting_factor: f64_of(l, "forgetting_factor", &path("forgetting_factor"))?,
        excitation: f64_of(l, "excitation", &path("excitation"))?,
        update_interval: f64_of(l, "update_interval", &path("update_interval"))?,
        filter_time_constant: f64_of(l, "filter_time_constant", &path("filter_time_constant"))?,
        min_information: f64_of(l, "min_information", &path("min_information"))?,
        residual_gate: f64_of(l, "residual_gate", &path("residual_gate"))?,
        offset_memory: f64_of(l, "offset_memory", &path("offset_memory"))?,
        model_rate: f64_of(l, "model_rate", &path("model_rate"))?,
        max_tracking_error: f64_of(l, "max_tracking_error", &path("max_tracking_error"))?,
        residual_margin: f64_of(l, "residual_margin", &path("residual_margin"))?,
        bounds: BoundsGiven {
            fbar: pair("fbar")?,
            f_odd: pair("f_odd")?,
            coulomb: pair("coulomb")?,
            static_excess: pair("static_excess")?,
            viscous: pair("viscous")?,
            hysteresis: pair("hysteresis")?,
            mass: pair("mass")?,
            offset: pair("offset")?,
        },
    })
}

/// Cascade settings from the normalised `[controller]` table (its model from `[controller.model]`),
/// validated.
pub fn cascade_config(d: &Value) -> Result<CascadeConfig, ConfigError> {
    let model_table = table_of(d, "model", "controller.model")?;
    let model = controller_model(model_table)?;
    let mut nmpc = nmpc_config(d)?;
    nmpc.model_mass = model.axis.mass;
    let cfg = CascadeConfig {
        nmpc,
        model,
        hysteresis: hysteresis_of(model_table, &CONTROLLER_HYSTERESIS)?,
        learning: learning_config(d)?,
        inner_sample_time: f64_of(d, "inner_sample_time", "controller.inner_sample_time")?,
        pressure: PressureOptions {
            lukes_degree: usize_of(d, "lukes_degree", "controller.lukes_degree")?,
            tuning: pressure_tuning(d)?,
            law: pressure_law(d)?,
            ..PressureOptions::default()
        },
        observer: bool_of(d, "observer", "controller.observer")?,
        observer_bandwidth: f64_of(d, "observer_bandwidth", "controller.observer_bandwidth")?,
        pressure_reference: match d.get("pressure_reference") {
            None => PressureReference::Ramp,
            Some(_) => PressureReference::from_name(str_of(
                d,
                "pressure_reference",
                "controller.pressure_reference",
            )?)?,
        },
        observer_estimate: ObserverEstimate::from_name(str_of(
            d,
            "observer_estimate",
            "controller.observer_estimate",
        )?)?,
    };
    cfg.validate()?;
    Ok(cfg)
}

/// The trajectory of a normalised, resolved `trajectory` table `{x0, p_mean0, moves}`.
pub fn moves_of(t: &Value) -> Result<Moves, ConfigError> {
    let x0 = f64_of(t, "x0", "trajectory.x0")?;
    let p_mean0 = f64_of(t, "p_mean0", "trajectory.p_mean0")?;
    let Some(Value::List(list)) = t.get("moves") else {
        return bad("trajectory.moves: missing".into());
    };
    let mut moves = Vec::with_capacity(list.len());
    for (i, m) in list.iter().enumerate() {
        if !m.is_table() {
            return bad(format!("trajectory.moves[{i}]: must be a table"));
        }
        let path = |k: &str| format!("trajectory.moves[{i}].{k}");
        let start = f64_of(m, "start", &path("start"))?;
        let duration = f64_of(m, "duration", &path("duration"))?;
        moves.push(if m.contains("x") {
            Move::position(start, duration, f64_of(m, "x", &path("x"))?)
        } else {
            Move::mean_pressure(start, duration, f64_of(m, "p_mean", &path("p_mean"))?)
        });
    }
    Ok(Moves::new(x0, p_mean0, moves)?)
}

/// The supervisor's settings from the normalised `[supervisor]` table (not yet validated).
pub fn supervisor_config(d: &Value) -> Result<SupervisorConfig, ConfigError> {
    let n = usize_of(d, "max_overruns", "supervisor.max_overruns")?;
    Ok(SupervisorConfig {
        enabled: bool_of(d, "enabled", "supervisor.enabled")?,
        hold_time: f64_of(d, "hold_time", "supervisor.hold_time")?,
        stop_margin: f64_of(d, "stop_margin", "supervisor.stop_margin")?,
        max_tracking_error: f64_of(d, "max_tracking_error", "supervisor.max_tracking_error")?,
        deadline: f64_of(d, "deadline", "supervisor.deadline")?,
        max_overruns: u32::try_from(n)
            .map_err(|_| ConfigError::Invalid("supervisor.max_overruns: too large".into()))?,
    })
}

/// The faults of a normalised `faults` list; errors name `faults[i].<key>`.
pub fn faults_of(list: &Value) -> Result<Vec<Fault>, ConfigError> {
    let Value::List(items) = list else {
        return bad("faults: must be a list of tables".into());
    };
    let mut out = Vec::with_capacity(items.len());
    for (i, f) in items.iter().enumerate() {
        if !f.is_table() {
            return bad(format!("faults[{i}]: must be a table"));
        }
        let path = |k: &str| format!("faults[{i}].{k}");
        let channel = match f.get("channel") {
            None => None,
            Some(Value::Str(c)) => Some(c.as_str()),
            Some(_) => return bad(format!("{}: must be a string", path("channel"))),
        };
        let fault = Fault::new(
            str_of(f, "kind", &path("kind"))?,
            channel,
            f64_of(f, "start", &path("start"))?,
            f64_of(f, "end", &path("end"))?,
            f64_of(f, "value", &path("value"))?,
        )
        .map_err(|e| match e {
            Error::InvalidInput { field, reason, .. } => ConfigError::Invalid(format!(
                "{}: {reason}",
                field.replace("faults[]", &format!("faults[{i}]"))
            )),
            other => ConfigError::Core(other),
        })?;
        out.push(fault);
    }
    Ok(out)
}

/// The whole closed-loop configuration and the trajectory of a normalised scenario tree whose
/// trajectory is resolved to `{x0, p_mean0, moves}`.
pub fn sim_config(scenario: &Value) -> Result<(SimConfig, Moves), ConfigError> {
    let plant = plant_params(table_of(scenario, "plant", "plant")?)?;
    let sensors = table_of(scenario, "sensors", "sensors")?;
    let controller = table_of(scenario, "controller", "controller")?;
    let cfg = SimConfig {
        sensors: sensor_params(sensors)?,
        effects: loop_effects(sensors, controller)?,
        controller: cascade_config(controller)?,
        duration: f64_of(scenario, "duration", "duration")?,
        record_interval: f64_of(scenario, "record_interval", "record_interval")?,
        supervisor: match scenario.get("supervisor") {
            Some(v) if v.is_table() => supervisor_config(v)?,
            Some(_) => return bad("supervisor: must be a table".into()),
            None => SupervisorConfig::default(),
        },
        faults: match scenario.get("faults") {
            Some(v) => faults_of(v)?,
            None => Vec::new(),
        },
        plant,
    };
    cfg.supervisor.validate(cfg.controller.inner_sample_time)?;
    cfg.samples()?;
    Ok((
        cfg,
        moves_of(table_of(scenario, "trajectory", "trajectory")?)?,
    ))
}
