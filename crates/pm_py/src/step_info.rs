//! The diagnostics of one NMPC sample for Python: a dict, and the `NmpcStepInfo` class.

use numpy::PyArray1;
use pm_core::nmpc::StepInfo;
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// The diagnostics of one NMPC sample as a dict (`Nmpc.step`'s `info`, `AxisController.diagnostics()["nmpc"]`).
pub fn step_info_dict<'py>(py: Python<'py>, info: &StepInfo) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("error_norm_before", info.error_norm_before)?;
    d.set_item("error_norm_after", info.error_norm_after)?;
    d.set_item("step_width", info.step_width)?;
    d.set_item("step_norm", info.step_norm)?;
    d.set_item("mu", info.mu)?;
    d.set_item("iterations", info.iterations)?;
    d.set_item("u_next", PyArray1::from_slice(py, &info.u_next))?;
    Ok(d)
}

/// Diagnostics of one `Nmpc.step`; arrays are built when read.
#[pyclass(name = "NmpcStepInfo", module = "pm_axis._core", frozen)]
pub struct PyNmpcStepInfo {
    pub(crate) info: StepInfo,
    pub(crate) u_improved: Vec<f64>,
}

#[pymethods]
impl PyNmpcStepInfo {
    /// `|e|` at the initial vector (all rows).
    #[getter]
    fn error_norm_before(&self) -> f64 {
        self.info.error_norm_before
    }
    /// `|e|` at the improved (clamped) vector; NaN with Armijo off (the step is not rolled out).
    #[getter]
    fn error_norm_after(&self) -> f64 {
        self.info.error_norm_after
    }
    /// Step width eta of the last iteration (30).
    #[getter]
    fn step_width(&self) -> f64 {
        self.info.step_width
    }
    /// Norm of the last iteration's step `eta |du|`, Pa.
    #[getter]
    fn step_norm(&self) -> f64 {
        self.info.step_norm
    }
    /// Regularisation mu (28) of the last iteration.
    #[getter]
    fn mu(&self) -> f64 {
        self.info.mu
    }
    /// Iterations done.
    #[getter]
    fn iterations(&self) -> usize {
        self.info.iterations
    }
    /// The applied input `(p_l, p_r)` (33), Pa.
    #[getter]
    fn u_apply(&self) -> (f64, f64) {
        (self.info.u_apply[0], self.info.u_apply[1])
    }
    /// The second input of the improved vector `(p_l, p_r)`, Pa.
    #[getter]
    fn u_next(&self) -> (f64, f64) {
        (self.info.u_next[0], self.info.u_next[1])
    }
    /// The improved vector (clamped, before the shift), shape (2M,).
    #[getter]
    fn u_improved<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.u_improved)
    }
    /// Everything as a dict (the keys of `AxisController.diagnostics()["nmpc"]` plus `u_improved`).
    fn as_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = step_info_dict(py, &self.info)?;
        d.set_item("u_improved", self.u_improved(py))?;
        Ok(d)
    }
    fn __repr__(&self) -> String {
        let i = &self.info;
        format!(
            "NmpcStepInfo(error_norm_before={:e}, error_norm_after={:e}, step_width={}, step_norm={:e}, mu={:e}, iterations={})",
            i.error_norm_before, i.error_norm_after, i.step_width, i.step_norm, i.mu, i.iterations
        )
    }
}
