//! Error mapping: `pm_core::Error` becomes the typed Python exceptions defined in `pm_axis.errors`
//! (`InvalidInput(PmAxisError, ValueError)`, `SolverError(PmAxisError, RuntimeError)`); a cancelled run
//! becomes `KeyboardInterrupt`.

use pyo3::prelude::*;

pyo3::import_exception!(pm_axis.errors, InvalidInput);
pyo3::import_exception!(pm_axis.errors, SolverError);

/// Converts a core error into the matching Python exception.
pub fn to_py(e: pm_core::Error) -> PyErr {
    match e {
        pm_core::Error::InvalidInput { .. } => InvalidInput::new_err(e.to_string()),
        pm_core::Error::Solver { .. } => SolverError::new_err(e.to_string()),
        pm_core::Error::Cancelled => pyo3::exceptions::PyKeyboardInterrupt::new_err("cancelled"),
    }
}

/// An `InvalidInput` with a message of our own (binding-level checks: shapes, types).
pub fn invalid(msg: impl Into<String>) -> PyErr {
    InvalidInput::new_err(msg.into())
}

/// `Result` extension: map a core error to Python.
pub trait IntoPy<T> {
    /// Converts the error side.
    fn py_err(self) -> PyResult<T>;
}

impl<T> IntoPy<T> for pm_core::Result<T> {
    fn py_err(self) -> PyResult<T> {
        self.map_err(to_py)
    }
}
