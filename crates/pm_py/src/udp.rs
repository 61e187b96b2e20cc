//! Python access to the runner's native drivers (`pm_net`): `UdpIO(host, port)`, the driver of a rig
//! server over UDP (docs/udp.md), `RigServer(scenario, host, port, lockstep)`, which `pm-axis rig-server`
//! runs, and `NativeIO(library, config)`, a driver in C from a shared library. Conversions only.

use crate::config::sim_config;
use crate::errors::{invalid, IntoPy};
use crate::sim::PyCancel;
use pm_core::trajectory::Reference;
use pm_net::{RigServer, UdpIo};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::sync::Mutex;
use std::time::Duration;

/// The runner's driver of a rig server at `host:port`: connects at once (a hello, answered within
/// `timeout` s). One Runner takes it.
#[pyclass(name = "UdpIO", module = "pm_axis._core", frozen, subclass)]
pub struct PyUdpIo {
    pub(crate) inner: Mutex<Option<UdpIo>>,
    lockstep: bool,
    period: f64,
}

#[pymethods]
impl PyUdpIo {
    #[new]
    #[pyo3(signature = (host, port, timeout = 2.0))]
    fn new(py: Python<'_>, host: &str, port: u16, timeout: f64) -> PyResult<Self> {
        if !(timeout.is_finite() && timeout > 0.0) {
            return Err(invalid(format!("timeout: must be > 0 s (got {timeout})")));
        }
        let addr = format!("{host}:{port}");
        let io = py
            .detach(|| UdpIo::connect(&addr, Duration::from_secs_f64(timeout)))
            .map_err(|e| invalid(format!("UdpIO: {e}")))?;
        let (lockstep, period) = (
            io.lockstep(),
            pm_core::runner::Io::period(&io).unwrap_or(0.0),
        );
        Ok(PyUdpIo {
            inner: Mutex::new(Some(io)),
            lockstep,
            period,
        })
    }

    /// True if the server advances one sample per command (then the loop is not paced).
    #[getter]
    fn lockstep(&self) -> bool {
        self.lockstep
    }

    /// The server's sample time, s (the runner's period must equal it).
    #[getter]
    fn period(&self) -> f64 {
        self.period
    }
}

/// A scenario's simulated rig served over UDP on `host:port` (port 0: a free one; `port` tells which),
/// in real time or in `lockstep`.
#[pyclass(name = "RigServer", module = "pm_axis._core", frozen, subclass)]
pub struct PyRigServer {
    inner: Mutex<RigServer>,
    port: u16,
}

fn counts_dict<'py>(py: Python<'py>, c: pm_net::ServerCounts) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("hellos", c.hellos)?;
    d.set_item("commands", c.commands)?;
    d.set_item("measurements", c.measurements)?;
    d.set_item("refused", c.refused)?;
    d.set_item("foreign", c.foreign)?;
    d.set_item("stale", c.stale)?;
    Ok(d)
}

#[pymethods]
impl PyRigServer {
    #[new]
    #[pyo3(signature = (scenario, host = "127.0.0.1", port = 0, lockstep = false))]
    fn new(scenario: &Bound<'_, PyDict>, host: &str, port: u16, lockstep: bool) -> PyResult<Self> {
        let (cfg, moves) = sim_config(scenario)?;
        let r = Reference::from_moves(moves, cfg.controller.inner_sample_time).py_err()?;
        let server = RigServer::bind(&cfg, &r, &format!("{host}:{port}"), lockstep)
            .map_err(|e| invalid(format!("rig server: udp://{host}:{port}: {e}")))?;
        let port = server.local_addr().map(|a| a.port()).unwrap_or(port);
        Ok(PyRigServer {
            inner: Mutex::new(server),
            port,
        })
    }

    /// The port the server listens on.
    #[getter]
    fn port(&self) -> u16 {
        self.port
    }

    /// Serves until `token` is cancelled (GIL released); returns what it saw: hellos, commands,
    /// measurements, and the datagrams refused, foreign and stale.
    fn serve<'py>(&self, py: Python<'py>, token: &PyCancel) -> PyResult<Bound<'py, PyDict>> {
        let cancel = token.inner.clone();
        let counts = py.detach(|| {
            self.inner
                .lock()
                .map_err(|_| pm_core::Error::Solver {
                    reason: "rig server: lost",
                })
                .and_then(|mut s| s.serve(&cancel))
        });
        counts_dict(py, counts.py_err()?)
    }
}

/// A driver in C loaded from the shared library at `library` (it exports `pmx_driver_open`; see
/// examples/driver/), opened with `config`. The runner calls it from its loop thread without the GIL.
/// One Runner takes it.
#[pyclass(name = "NativeIO", module = "pm_axis._core", frozen, subclass)]
pub struct PyNativeIo {
    pub(crate) inner: Mutex<Option<pm_net::c_driver::NativeIo>>,
    paced: bool,
    period: f64,
}

#[pymethods]
impl PyNativeIo {
    #[new]
    fn new(library: &str, config: &str) -> PyResult<Self> {
        let io = pm_net::c_driver::NativeIo::open(library, config)
            .map_err(|e| invalid(format!("NativeIO: {e}")))?;
        let (paced, period) = (
            pm_core::runner::Io::paced(&io),
            pm_core::runner::Io::period(&io).unwrap_or(0.0),
        );
        Ok(PyNativeIo {
            inner: Mutex::new(Some(io)),
            paced,
            period,
        })
    }

    /// True if the driver keeps the loop to the wall clock.
    #[getter]
    fn paced(&self) -> bool {
        self.paced
    }

    /// The period the driver requires, s (0: none).
    #[getter]
    fn period(&self) -> f64 {
        self.period
    }
}
