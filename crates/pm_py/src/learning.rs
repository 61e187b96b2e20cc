//! Python views of online learning (`[controller.learning]`): the learned model as a `[controller.model]`
//! table's members, the estimator's values, bounds and counts.

use crate::value::to_py;
use numpy::PyArray1;
use pm_core::cascade::AxisController;
use pm_core::learning::{LearningCounts, OnlineEstimator, Slot, N_SLOTS};
use pm_core::params::{AxisModel, FrictionParams, HysteresisParams};
use pm_core::scenario_file::learned_members;
use pm_core::simulation::Learned;
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// `{force_map: {fbar, f}, mass, friction, hysteresis}` of a model as `[controller.model]` members
/// (`pm_core::scenario_file::learned_members`).
fn model_dict<'py>(
    py: Python<'py>,
    axis: &AxisModel,
    friction: Option<&FrictionParams>,
    hysteresis: Option<&HysteresisParams>,
) -> PyResult<Bound<'py, PyAny>> {
    to_py(py, &learned_members(axis, friction, hysteresis))
}

fn counts_dict<'py>(py: Python<'py>, c: &LearningCounts) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("updates", c.updates)?;
    d.set_item("rejected", c.rejected)?;
    d.set_item("unexcited", c.unexcited)?;
    d.set_item("held", c.held)?;
    Ok(d)
}

fn values_dict<'py>(py: Python<'py>, values: &[f64; N_SLOTS]) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for s in Slot::ALL {
        d.set_item(s.name(), values[s as usize])?;
    }
    Ok(d)
}

/// What a run learned: `{model, values, counts}`.
pub fn learned_dict<'py>(py: Python<'py>, l: &Learned) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item(
        "model",
        model_dict(py, &l.model, l.friction.as_ref(), l.hysteresis.as_ref())?,
    )?;
    d.set_item("values", values_dict(py, &l.values)?)?;
    d.set_item("counts", counts_dict(py, &l.counts)?)?;
    Ok(d)
}

/// The estimator's state: `{values, learns, bounds, counts}` (`learns` the slots that learn, `bounds`
/// `[lo, hi]` of each).
pub fn estimator_dict<'py>(py: Python<'py>, est: &OnlineEstimator) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("values", values_dict(py, est.values())?)?;
    let learns: Vec<&str> = Slot::ALL
        .into_iter()
        .filter(|&s| est.learns(s))
        .map(Slot::name)
        .collect();
    d.set_item("learns", learns)?;
    let b = PyDict::new(py);
    for s in Slot::ALL {
        b.set_item(s.name(), est.bounds(s).to_vec())?;
    }
    d.set_item("bounds", b)?;
    d.set_item("counts", counts_dict(py, &est.counts())?)?;
    Ok(d)
}

/// The learned values over a run as `learning_<slot>` arrays into `d` (nothing without learning).
pub fn set_learning_arrays(
    py: Python<'_>,
    d: &Bound<'_, PyDict>,
    rows: &[[f64; N_SLOTS]],
) -> PyResult<()> {
    if rows.is_empty() {
        return Ok(());
    }
    for s in Slot::ALL {
        let col: Vec<f64> = rows.iter().map(|r| r[s as usize]).collect();
        d.set_item(
            format!("learning_{}", s.name()),
            PyArray1::from_vec(py, col),
        )?;
    }
    Ok(())
}

/// [`estimator_dict`] of a controller with its model in use as `model`; None with learning off.
pub fn controller_learning<'py>(
    py: Python<'py>,
    ctrl: &AxisController,
) -> PyResult<Option<Bound<'py, PyDict>>> {
    let Some(est) = ctrl.learning() else {
        return Ok(None);
    };
    let d = estimator_dict(py, est)?;
    d.set_item(
        "model",
        model_dict(
            py,
            ctrl.model(),
            ctrl.model_friction(),
            ctrl.model_hysteresis(),
        )?,
    )?;
    Ok(Some(d))
}
