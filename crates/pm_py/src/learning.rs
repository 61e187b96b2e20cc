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
    d.set_item("outliers", c.outliers)?;
    d.set_item("uninformative", c.uninformative)?;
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
    d.set_item("in_use", l.status.in_use.name())?;
    d.set_item("state", l.status.state.name())?;
    d.set_item("reason", l.status.reason.map(|r| r.name()))?;
    d.set_item("reverts", l.status.reverts)?;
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
    d.set_item("estimate", values_dict(py, est.estimate())?)?;
    let (prior, good) = est.prior_and_last_good();
    d.set_item("prior", values_dict(py, prior)?)?;
    d.set_item("last_good", values_dict(py, good)?)?;
    let st = est.status();
    d.set_item("in_use", st.in_use.name())?;
    d.set_item("state", st.state.name())?;
    d.set_item("reason", st.reason.map(|r| r.name()))?;
    d.set_item("reverts", st.reverts)?;
    d.set_item("residual", st.residual.to_vec())?;
    d.set_item("tracking_error", st.tracking_error)?;
    d.set_item("offsets", est.offsets().to_vec())?;
    Ok(d)
}

/// The learned values over a run as `learning_<slot>` arrays into `d`, and the guard's codes as
/// `model_in_use`, `model_state`, `model_reason` (nothing without learning).
pub fn set_learning_arrays(
    py: Python<'_>,
    d: &Bound<'_, PyDict>,
    rows: &[[f64; N_SLOTS]],
    status: &[[u8; 3]],
) -> PyResult<()> {
    if rows.is_empty() {
        return Ok(());
    }
    for (c, name) in ["model_in_use", "model_state", "model_reason"]
        .into_iter()
        .enumerate()
    {
        let col: Vec<u8> = status.iter().map(|r| r[c]).collect();
        d.set_item(name, PyArray1::from_vec(py, col))?;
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
