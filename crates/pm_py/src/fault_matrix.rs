//! Python access to the fault matrix of `pm_core::simulation::fault_matrix` (`pm_axis.faults`): its
//! cases and moves as Python values, and its rules over the arrays of a run. Conversions only.

use crate::errors::{invalid, IntoPy};
use numpy::PyReadonlyArray1;
use pm_core::simulation::fault_matrix::{self as fm, Case, FaultSpec, Outcome, Run, Summary};
use pm_core::supervisor::Reason;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

fn fault_dict<'py>(py: Python<'py>, f: &FaultSpec) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("kind", f.kind)?;
    if let Some(c) = f.channel {
        d.set_item("channel", c)?;
    }
    d.set_item("start", f.start)?;
    d.set_item("end", f.end)?;
    d.set_item("value", f.value)?;
    Ok(d)
}

/// The matrix: `cases` (each `name`, `fault` as its `[[faults]]` keys, `outcome`, `within` s and
/// `reason` for the safe state), `trajectory` (the moves as `[trajectory]` keys), `duration`,
/// `fault_start`, `nmpc_window`, `bias_deadline`, `rest_speed` and `error_bound_mm`.
#[pyfunction]
pub fn fault_matrix(py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
    let cases = PyList::empty(py);
    for c in &fm::CASES {
        let d = PyDict::new(py);
        d.set_item("name", c.name)?;
        d.set_item("fault", fault_dict(py, &c.fault)?)?;
        d.set_item("outcome", c.outcome.name())?;
        let (within, reason) = match c.outcome {
            Outcome::Safe(w, r) => (w, Some(r.name())),
            _ => (0.0, None),
        };
        d.set_item("within", within)?;
        d.set_item("reason", reason)?;
        cases.append(d)?;
    }
    let m = fm::moves().py_err()?;
    let moves = PyList::empty(py);
    for mv in m.moves() {
        let d = PyDict::new(py);
        d.set_item("start", mv.start)?;
        d.set_item("duration", mv.duration)?;
        d.set_item("x", mv.target)?;
        moves.append(d)?;
    }
    let traj = PyDict::new(py);
    traj.set_item("x0", m.x0())?;
    traj.set_item("p_mean0", m.p_mean0())?;
    traj.set_item("moves", moves)?;
    let out = PyDict::new(py);
    out.set_item("cases", cases)?;
    out.set_item("trajectory", traj)?;
    out.set_item("duration", fm::DURATION)?;
    out.set_item("fault_start", fm::FAULT_START)?;
    out.set_item("nmpc_window", fm::NMPC_WINDOW)?;
    out.set_item("bias_deadline", fm::BIAS_DEADLINE)?;
    out.set_item("rest_speed", fm::REST_SPEED)?;
    out.set_item("error_bound_mm", fm::ERROR_BOUND_MM)?;
    Ok(out)
}

fn case_at(index: usize) -> PyResult<&'static Case> {
    fm::CASES.get(index).ok_or_else(|| {
        invalid(format!(
            "case: must be below {}, got {index}",
            fm::CASES.len()
        ))
    })
}

fn reason_of(code: Option<u8>) -> PyResult<Option<Reason>> {
    code.map(|c| {
        Reason::ALL
            .get(usize::from(c))
            .copied()
            .ok_or_else(|| invalid(format!("safe_reason: no reason has the code {c}")))
    })
    .transpose()
}

/// The figures of a run of case `case` (the supervisor on, every inner sample recorded) that the rules
/// judge: `level_max`, `back_to_zero`, `error_after_mm`, `safe_after_s`, `safe_reason` (a name),
/// `nmpc_failures`, `pressure_violation`, `commands_ok`, `end_stop_hit` and, with a safe state, `rest`
/// (`after_s`, `peak_speed`, `end_stop_mm`). The pressure rule takes the fault `fault` (its scenario
/// keys) in place of the case's when given.
#[pyfunction]
#[pyo3(signature = (case, t, x, v, p_l, p_r, ex_mm, valve_l, valve_r, level, end_stop_hit, safe_reason, nmpc_failures, p_atm, supply, nmpc_sample_time, fault=None))]
#[allow(clippy::too_many_arguments)]
pub fn fault_matrix_summary<'py>(
    py: Python<'py>,
    case: usize,
    t: PyReadonlyArray1<'py, f64>,
    x: PyReadonlyArray1<'py, f64>,
    v: PyReadonlyArray1<'py, f64>,
    p_l: PyReadonlyArray1<'py, f64>,
    p_r: PyReadonlyArray1<'py, f64>,
    ex_mm: PyReadonlyArray1<'py, f64>,
    valve_l: PyReadonlyArray1<'py, f64>,
    valve_r: PyReadonlyArray1<'py, f64>,
    level: PyReadonlyArray1<'py, f64>,
    end_stop_hit: bool,
    safe_reason: Option<u8>,
    nmpc_failures: u64,
    p_atm: f64,
    supply: f64,
    nmpc_sample_time: f64,
    fault: Option<(String, Option<String>, f64, f64, f64)>,
) -> PyResult<Bound<'py, PyDict>> {
    let mut c = *case_at(case)?;
    let run = Run {
        t: t.as_slice()?,
        x: x.as_slice()?,
        v: v.as_slice()?,
        p_l: p_l.as_slice()?,
        p_r: p_r.as_slice()?,
        ex_mm: ex_mm.as_slice()?,
        valve_l: valve_l.as_slice()?,
        valve_r: valve_r.as_slice()?,
        level: level.as_slice()?,
        end_stop_hit,
        safe_reason: reason_of(safe_reason)?,
        nmpc_failures,
        p_atm,
        supply,
        nmpc_sample_time,
    };
    let n = run.t.len();
    for (name, a) in [
        ("x", run.x),
        ("v", run.v),
        ("p_l", run.p_l),
        ("p_r", run.p_r),
        ("ex_mm", run.ex_mm),
        ("valve_l", run.valve_l),
        ("valve_r", run.valve_r),
        ("level", run.level),
    ] {
        if a.len() != n {
            return Err(invalid(format!(
                "{name}: must have the length of t ({n}), got {}",
                a.len()
            )));
        }
    }
    let s = match fault {
        None => fm::summarise(&c, &run),
        Some((kind, channel, start, end, value)) => {
            // The kinds are the core's names: only the pressure rule reads the fault, by its kind.
            let kind = pm_core::faults::Fault::new(&kind, channel.as_deref(), start, end, value)
                .py_err()?
                .kind
                .name();
            c.fault = FaultSpec {
                kind,
                channel: None,
                start,
                end,
                value,
            };
            fm::summarise(&c, &run)
        }
    };
    summary_dict(py, &s)
}

fn summary_dict<'py>(py: Python<'py>, s: &Summary) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("level_max", s.level_max)?;
    d.set_item("back_to_zero", s.back_to_zero)?;
    d.set_item("error_after_mm", s.error_after_mm)?;
    d.set_item("safe_after_s", s.safe_after_s)?;
    d.set_item("safe_reason", s.safe_reason.map(Reason::name))?;
    d.set_item("nmpc_failures", s.nmpc_failures)?;
    d.set_item("pressure_violation", s.pressure_violation.as_deref())?;
    d.set_item("commands_ok", s.commands_ok)?;
    d.set_item("end_stop_hit", s.end_stop_hit)?;
    match s.rest {
        Some(r) => {
            let rest = PyDict::new(py);
            rest.set_item("after_s", r.after_s)?;
            rest.set_item("peak_speed", r.peak_speed)?;
            rest.set_item("end_stop_mm", r.end_stop_mm)?;
            d.set_item("rest", rest)?;
        }
        None => d.set_item("rest", py.None())?,
    }
    Ok(d)
}

/// What the figures of a run of case `case` break of its rules (empty: it passes): the figures as
/// [`fault_matrix_summary`] gives them (`rest` as its `after_s` alone is read).
#[pyfunction]
#[pyo3(signature = (case, level_max, back_to_zero, error_after_mm, safe_after_s, safe_reason, nmpc_failures, pressure_violation, commands_ok, end_stop_hit, resting, nmpc_sample_time))]
#[allow(clippy::too_many_arguments)]
pub fn fault_matrix_violations(
    case: usize,
    level_max: u8,
    back_to_zero: bool,
    error_after_mm: f64,
    safe_after_s: Option<f64>,
    safe_reason: Option<&str>,
    nmpc_failures: u64,
    pressure_violation: Option<String>,
    commands_ok: bool,
    end_stop_hit: bool,
    resting: Option<bool>,
    nmpc_sample_time: f64,
) -> PyResult<Vec<String>> {
    let c = case_at(case)?;
    let safe_reason = match safe_reason {
        None => None,
        Some(name) => Some(
            Reason::ALL
                .into_iter()
                .find(|r| r.name() == name)
                .ok_or_else(|| invalid(format!("safe_reason: no reason is named {name:?}")))?,
        ),
    };
    let s = Summary {
        level_max,
        back_to_zero,
        error_after_mm,
        safe_after_s,
        safe_reason,
        nmpc_failures,
        pressure_violation,
        commands_ok,
        end_stop_hit,
        rest: resting.map(|at_rest| fm::Rest {
            after_s: at_rest.then_some(0.0),
            peak_speed: 0.0,
            end_stop_mm: 0.0,
        }),
    };
    Ok(fm::violations(c, &s, nmpc_sample_time))
}
