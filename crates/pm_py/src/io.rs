//! The plant sides of the runner's loop for Python: the simulated plant of a scenario
//! (`SimIO(scenario, realtime)`) and a Python driver (`CallbackIO(read, write)`, which takes the GIL for
//! its two calls per cycle).

use crate::config::sim_config;
use crate::errors::{invalid, IntoPy};
use pm_core::runner::{Io, SimIo};
use pm_core::trajectory::Reference;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::sync::{Arc, Mutex};

/// The simulated plant of a scenario in the loop.
#[pyclass(name = "SimIO", module = "pm_axis._core", subclass)]
pub struct PySimIo {
    inner: SimIo,
}

#[pymethods]
impl PySimIo {
    /// The truth plant and sensors of a normalised scenario (trajectory resolved), started as
    /// `simulate` starts them; `realtime` paces the loop to the wall clock.
    #[new]
    #[pyo3(signature = (scenario, realtime = false))]
    fn new(scenario: &Bound<'_, PyDict>, realtime: bool) -> PyResult<Self> {
        let (cfg, moves) = sim_config(scenario)?;
        let r = Reference::from_moves(moves, cfg.controller.inner_sample_time).py_err()?;
        Ok(PySimIo {
            inner: SimIo::new(&cfg, &r, realtime).py_err()?,
        })
    }

    /// True if the loop keeps to the wall clock.
    #[getter]
    fn realtime(&self) -> bool {
        self.inner.paced()
    }

    /// The plant's sample time, s (the runner's period must equal it).
    #[getter]
    fn period(&self) -> f64 {
        self.inner.period().unwrap_or(f64::NAN)
    }
}

/// Where a Python driver's exception waits for the runner's owner (touched only on failure).
pub type ErrorSlot = Arc<Mutex<Option<PyErr>>>;

/// A Python driver: `read() -> (x_S, v_S, p_l, p_r)`, `write(s_l, s_r)`.
#[pyclass(name = "CallbackIO", module = "pm_axis._core", subclass, frozen)]
pub struct PyCallbackIo {
    read: Py<PyAny>,
    write: Py<PyAny>,
}

#[pymethods]
impl PyCallbackIo {
    /// `read()` returns the measurement (four numbers), `write(s_l, s_r)` applies the commands.
    #[new]
    fn new(read: Bound<'_, PyAny>, write: Bound<'_, PyAny>) -> PyResult<Self> {
        for (name, f) in [("read", &read), ("write", &write)] {
            if !f.is_callable() {
                return Err(invalid(format!("CallbackIO: {name} must be callable")));
            }
        }
        Ok(PyCallbackIo {
            read: read.unbind(),
            write: write.unbind(),
        })
    }
}

/// The runner's side of a `CallbackIO`.
pub struct CallbackIo {
    read: Py<PyAny>,
    write: Py<PyAny>,
    error: ErrorSlot,
}

impl CallbackIo {
    fn fail(&self, e: PyErr, reason: &'static str) -> pm_core::Error {
        if let Ok(mut slot) = self.error.lock() {
            slot.get_or_insert(e);
        }
        pm_core::Error::Solver { reason }
    }
}

impl Io for CallbackIo {
    fn read(&mut self) -> pm_core::Result<[f64; 4]> {
        Python::attach(|py| {
            let m = self
                .read
                .call0(py)
                .map_err(|e| self.fail(e, "CallbackIO.read raised"))?;
            m.extract::<[f64; 4]>(py).map_err(|_| {
                self.fail(
                    invalid("CallbackIO.read: must return four numbers (x_S, v_S, p_l, p_r)"),
                    "CallbackIO.read returned no measurement",
                )
            })
        })
    }

    fn write(&mut self, command: [f64; 2]) -> pm_core::Result<()> {
        Python::attach(|py| {
            self.write
                .call1(py, (command[0], command[1]))
                .map(|_| ())
                .map_err(|e| self.fail(e, "CallbackIO.write raised"))
        })
    }

    fn paced(&self) -> bool {
        true
    }
}

/// The driver a Python object holds for one Runner (a socket, a loaded library: not copied), taken out.
fn take_once<T: Io + 'static>(slot: &Mutex<Option<T>>, name: &str) -> PyResult<Box<dyn Io>> {
    let taken = slot.lock().ok().and_then(|mut g| g.take());
    taken.map(|io| Box::new(io) as Box<dyn Io>).ok_or_else(|| {
        invalid(format!(
            "Runner: this {name} is another Runner's (make a new {name})"
        ))
    })
}

/// The core IO of a Python `SimIO`, `CallbackIO`, `UdpIO` or `NativeIO` (a callback error is kept in
/// `error`).
pub fn io_of(io: &Bound<'_, PyAny>, error: &ErrorSlot) -> PyResult<Box<dyn Io>> {
    if let Ok(s) = io.cast::<PySimIo>() {
        return Ok(Box::new(s.borrow().inner.clone()));
    }
    if let Ok(c) = io.cast::<PyCallbackIo>() {
        let c = c.get();
        let py = io.py();
        return Ok(Box::new(CallbackIo {
            read: c.read.clone_ref(py),
            write: c.write.clone_ref(py),
            error: error.clone(),
        }));
    }
    if let Ok(u) = io.cast::<crate::udp::PyUdpIo>() {
        return take_once(&u.get().inner, "UdpIO");
    }
    if let Ok(n) = io.cast::<crate::udp::PyNativeIo>() {
        return take_once(&n.get().inner, "NativeIO");
    }
    Err(invalid(
        "Runner: io must be a SimIO, a CallbackIO, a UdpIO or a NativeIO",
    ))
}
