//! Python access to the truth plant (`pm_axis._core.Plant`): state, stepping, vectorised simulation
//! and the prescribed-motion test-bench mode.

use crate::config::plant_params;
use crate::errors::{invalid, IntoPy};
use numpy::{PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2};
use pm_core::plant::{Motion, Path, Plant, NX};
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// The simulated test rig.
#[pyclass(name = "Plant", module = "pm_axis._core")]
pub struct PyPlant {
    inner: Plant,
}

#[pymethods]
impl PyPlant {
    /// A plant from the normalised `[plant]` table of a scenario.
    #[new]
    fn new(config: &Bound<'_, PyDict>) -> PyResult<Self> {
        Ok(PyPlant {
            inner: Plant::new(plant_params(config)?).py_err()?,
        })
    }

    /// The state `(x_S, v_S, p_l, p_r, s_l, s_r)`.
    #[getter]
    fn state<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.inner.state())
    }

    /// Simulated time, s.
    #[getter]
    fn time(&self) -> f64 {
        self.inner.time()
    }

    /// True once an end stop was touched.
    #[getter]
    fn end_stop_hit(&self) -> bool {
        self.inner.end_stop_hit()
    }

    /// The motion mode: "free", "held" or "path".
    #[getter]
    fn motion(&self) -> &'static str {
        match self.inner.motion() {
            Motion::Free => "free",
            Motion::Held(_) => "held",
            Motion::Path(_) => "path",
        }
    }

    /// The states of the plant's effects: `supply_pressure` (2,) of the reservoirs (Pa),
    /// `hysteresis_force` (2,) F_H of the muscles (N) and `hysteresis_sliders` (2, N) (m).
    #[getter]
    fn extra_state<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        let x = self.inner.extra_state();
        d.set_item("supply_pressure", PyArray1::from_slice(py, &x.supply))?;
        d.set_item(
            "hysteresis_force",
            PyArray1::from_slice(py, &self.inner.hysteresis_forces()),
        )?;
        let rows: Vec<Vec<f64>> = match &x.hysteresis {
            Some(h) => h.iter().map(|m| m.sliders().to_vec()).collect(),
            None => vec![Vec::new(), Vec::new()],
        };
        d.set_item(
            "hysteresis_sliders",
            PyArray2::from_vec2(py, &rows).map_err(|e| invalid(e.to_string()))?,
        )?;
        Ok(d)
    }

    /// True mass flows into both muscles, kg/s.
    fn mass_flows<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.inner.mass_flows())
    }

    /// True muscle forces (F_l, F_r), N.
    fn muscle_forces<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.inner.muscle_forces())
    }

    fn set_state(&mut self, state: PyReadonlyArray1<'_, f64>) -> PyResult<()> {
        let s = state
            .as_slice()
            .map_err(|_| invalid("state: must be contiguous"))?;
        let s: [f64; NX] = s
            .try_into()
            .map_err(|_| invalid(format!("state: must have 6 elements, got {}", s.len())))?;
        self.inner.set_state(s).py_err()
    }

    fn set_time(&mut self, t: f64) -> PyResult<()> {
        self.inner.set_time(t).py_err()
    }

    fn clear_end_stop(&mut self) {
        self.inner.clear_end_stop();
    }

    fn release(&mut self) -> PyResult<()> {
        self.inner.set_motion(Motion::Free).py_err()
    }

    fn hold(&mut self, x: f64) -> PyResult<()> {
        self.inner.set_motion(Motion::Held(x)).py_err()
    }

    fn prescribe(
        &mut self,
        t: PyReadonlyArray1<'_, f64>,
        x: PyReadonlyArray1<'_, f64>,
        v: PyReadonlyArray1<'_, f64>,
    ) -> PyResult<()> {
        let path = Path::new(t.to_vec()?, x.to_vec()?, v.to_vec()?).py_err()?;
        self.inner.set_motion(Motion::Path(path)).py_err()
    }

    fn step(&mut self, s_l: f64, s_r: f64, dt: f64) -> PyResult<()> {
        self.inner.step(s_l, s_r, dt).py_err()
    }

    fn simulate<'py>(
        &mut self,
        py: Python<'py>,
        commands: PyReadonlyArray2<'py, f64>,
        dt: f64,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let view = commands.as_array();
        let shape = view.shape();
        if shape.len() != 2 || shape[1] != 2 {
            return Err(invalid(format!(
                "commands: must have shape (N, 2), got {shape:?}"
            )));
        }
        let cmds = view.to_owned();
        let n = shape[0];
        // Check everything first so that an error leaves the plant unchanged.
        for (i, row) in cmds.rows().into_iter().enumerate() {
            for (j, &s) in row.iter().enumerate() {
                let name = if j == 0 {
                    "commands[:, 0]"
                } else {
                    "commands[:, 1]"
                };
                pm_core::plant::check_command(name, s)
                    .map_err(|e| invalid(format!("{e} at row {i}")))?;
            }
        }
        pm_core::error::positive("dt", dt).py_err()?;
        let mut trial = self.inner.clone();
        let out = py.detach(move || -> pm_core::Result<(Vec<f64>, Plant)> {
            let mut out = Vec::with_capacity((n + 1) * NX);
            out.extend_from_slice(&trial.state());
            for row in cmds.rows() {
                trial.step(row[0], row[1], dt)?;
                out.extend_from_slice(&trial.state());
            }
            Ok((out, trial))
        });
        let (out, trial) = out.py_err()?;
        self.inner = trial;
        PyArray1::from_vec(py, out).reshape([n + 1, NX])
    }
}
