//! The simulated rig of a scenario for test programs (`pm_axis._core.SimRig`): the truth plant started at
//! a given state, held or driven by a test bench or free, read through the scenario's measurement chain
//! (sensor delays, quantisation, the velocity reading, the computation delay), as `simulate` reads it.

use crate::config::sim_config;
use crate::errors::{invalid, IntoPy};
use numpy::{PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2};
use pm_core::plant::{Motion, Path};
use pm_core::sim_rig::SimRig;
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// The readings (N, 4) and true muscle forces (N, 2) of an open-loop program.
type Record<'py> = (Bound<'py, PyArray2<f64>>, Bound<'py, PyArray2<f64>>);

/// The rig of a scenario on its inner sample grid.
#[pyclass(name = "SimRig", module = "pm_axis._core")]
pub struct PySimRig {
    inner: SimRig,
}

#[pymethods]
impl PySimRig {
    /// The plant, measurement chain and sensors of a normalised scenario (trajectory resolved), started at
    /// `state` `(x_S, v_S, p_l, p_r, s_l, s_r)`; the carriage free, held at `hold` (m), or driven along the
    /// path `path = (t, x, v)` (not both).
    #[new]
    #[pyo3(signature = (scenario, state, hold = None, path = None))]
    fn new(
        scenario: &Bound<'_, PyDict>,
        state: [f64; 6],
        hold: Option<f64>,
        path: Option<(
            PyReadonlyArray1<'_, f64>,
            PyReadonlyArray1<'_, f64>,
            PyReadonlyArray1<'_, f64>,
        )>,
    ) -> PyResult<Self> {
        let (cfg, _) = sim_config(scenario)?;
        let motion = match (hold, path) {
            (Some(_), Some(_)) => return Err(invalid("SimRig: hold and path: give one, not both")),
            (Some(x), None) => Motion::Held(x),
            (None, Some((t, x, v))) => {
                Motion::Path(Path::new(t.to_vec()?, x.to_vec()?, v.to_vec()?).py_err()?)
            }
            (None, None) => Motion::Free,
        };
        Ok(PySimRig {
            inner: SimRig::with_start(&cfg, state, motion).py_err()?,
        })
    }

    /// The inner sample time, s: one `measure` and one `advance` per sample.
    #[getter]
    fn sample_time(&self) -> f64 {
        self.inner.sample_time()
    }

    /// The truth plant's state `(x_S, v_S, p_l, p_r, s_l, s_r)`.
    #[getter]
    fn state<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.inner.plant().state())
    }

    /// The true muscle forces `(F_l, F_r)`, N (what a load cell in series with a muscle reads).
    fn muscle_forces<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.inner.plant().muscle_forces())
    }

    /// The measurement `(x_S, v_S, p_l, p_r)` of the current sample.
    fn measure<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        Ok(PyArray1::from_slice(py, &self.inner.measure().py_err()?))
    }

    /// Applies the spool commands and advances to the next sample.
    fn advance(&mut self, s_l: f64, s_r: f64) -> PyResult<()> {
        self.inner.advance([s_l, s_r]).py_err()
    }

    /// An open-loop program: for each row of `commands` (N, 2) the measurement (N, 4) and the true muscle
    /// forces (N, 2) of the sample, then the row's commands applied up to the next sample.
    fn run<'py>(
        &mut self,
        py: Python<'py>,
        commands: PyReadonlyArray2<'py, f64>,
    ) -> PyResult<Record<'py>> {
        let view = commands.as_array();
        if view.ncols() != 2 {
            return Err(invalid(format!(
                "commands: must have shape (N, 2), got {:?}",
                view.shape()
            )));
        }
        let n = view.nrows();
        let (mut y, mut f) = (Vec::with_capacity(4 * n), Vec::with_capacity(2 * n));
        for row in view.rows() {
            y.extend_from_slice(&self.inner.measure().py_err()?);
            f.extend_from_slice(&self.inner.plant().muscle_forces());
            self.inner.advance([row[0], row[1]]).py_err()?;
        }
        Ok((
            PyArray1::from_vec(py, y).reshape([n, 4])?,
            PyArray1::from_vec(py, f).reshape([n, 2])?,
        ))
    }
}
