//! Python access to the real-time runner: `Runner(controller, io, period)`, the simulated plant
//! `SimIO(scenario, realtime)` and the Python driver `CallbackIO(read, write)`. The loop runs in a Rust
//! thread without the GIL (with `CallbackIO` it takes the GIL twice per cycle, for the two calls);
//! `status()` and `stats()` read the lock-free snapshot and histograms.

use crate::errors::{invalid, SolverError};
use crate::io::{io_of, ErrorSlot};
use crate::sim::PyAxisController;
use pm_core::runner::{Controller, End, Sched, Wait};
use pm_record::session::{quantiles_us, Options, Record, Session};
use pyo3::exceptions::PyRuntimeWarning;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use std::collections::BTreeMap;
use std::ffi::CString;
use std::path::PathBuf;
use std::time::Duration;

/// How often a waiting caller looks for a pending Ctrl-C.
const SIGNAL_POLL: Duration = Duration::from_millis(20);

/// The real-time loop: reads `io`, steps `controller` and writes the spool commands every `period` s
/// on absolute deadlines, in its own thread without the GIL (see docs/runner.md). `period` must equal
/// the controller's inner sample time; `stop()`, Ctrl-C, an IO exception and a controller error all
/// end with the valves closed. The loop, its thread and its recording are `pm_record::session::Session`
/// (the same as the C `pmx_runner`).
#[pyclass(name = "Runner", module = "pm_axis._core", frozen, subclass)]
pub struct PyRunner {
    session: Session,
    error: ErrorSlot,
}

fn controller_of(c: &Bound<'_, PyAny>) -> PyResult<Box<dyn Controller>> {
    if let Ok(a) = c.cast::<PyAxisController>() {
        return Ok(Box::new(a.borrow().inner.clone()));
    }
    if let Ok(s) = c.cast::<crate::supervisor::PySupervisor>() {
        return Ok(Box::new(s.borrow().inner.clone()));
    }
    Err(invalid(
        "Runner: controller must be an AxisController (or a Supervisor)",
    ))
}

fn quantiles<'py>(py: Python<'py>, q: [f64; 3]) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("p50", q[0])?;
    d.set_item("p99", q[1])?;
    d.set_item("max", q[2])?;
    Ok(d)
}

impl PyRunner {
    /// Waits for the loop thread (GIL released) and takes the parts back; warns of the recording's
    /// troubles; raises the run's error.
    fn join(&self, py: Python<'_>) -> PyResult<()> {
        let joined = py.detach(|| self.session.join());
        for w in joined.warnings {
            let msg = CString::new(w).unwrap_or_default();
            PyErr::warn(py, &py.get_type::<PyRuntimeWarning>(), &msg, 1)?;
        }
        match joined.end {
            None | Some(Ok(End::Completed | End::Stopped)) => Ok(()),
            Some(Ok(End::SettleTimeout)) => PyErr::warn(
                py,
                &py.get_type::<PyRuntimeWarning>(),
                c"Runner: the controller did not reach its safe state within settle_limit; the valves were closed",
                1,
            ),
            Some(Err(e)) => {
                let own = self.error.lock().ok().and_then(|mut s| s.take());
                Err(own.unwrap_or_else(|| crate::errors::to_py(e)))
            }
        }
    }

    /// Waits until the run ends, watching for Ctrl-C every poll interval (which stops the loop safely,
    /// then is raised).
    fn wait_watched(&self, py: Python<'_>) -> PyResult<()> {
        while !py.detach(|| self.session.wait_for(SIGNAL_POLL)) {
            if let Err(e) = py.check_signals() {
                self.session.stop();
                let _ = self.join(py);
                return Err(e);
            }
        }
        self.join(py)
    }
}

#[pymethods]
impl PyRunner {
    /// A loop of `controller` (an `AxisController`; the runner takes a copy of its state) and `io`
    /// every `period` s, which must equal the controller's inner sample time. `wait` = "sleep" (to
    /// the absolute deadline) or "spin" (sleep to `spin` s before it, then spin); `priority` 1..99
    /// asks for SCHED_FIFO (0: the default policy); `settle_limit` bounds the safe stop, s.
    /// `record`: an MCAP file that gets every cycle of the (one) run, checked here (an existing file
    /// only with `force`) and written when the run starts; `run_info = (scenario text, version)`, `record_meta` the
    /// `pm_axis.user` metadata. `live`: `HOST:PORT` of the run's Foxglove WebSocket live view (port 0
    /// picks a free one; `live_address()` tells which), listening from here on.
    #[new]
    #[pyo3(signature = (controller, io, period, *, wait = "spin", spin = 2e-4, priority = 80, settle_limit = 5.0,
                        record = None, force = false, run_info = None, record_meta = None, live = None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        controller: &Bound<'_, PyAny>,
        io: &Bound<'_, PyAny>,
        period: f64,
        wait: &str,
        spin: f64,
        priority: i32,
        settle_limit: f64,
        record: Option<PathBuf>,
        force: bool,
        run_info: Option<(String, String)>,
        record_meta: Option<BTreeMap<String, String>>,
        live: Option<String>,
    ) -> PyResult<Self> {
        let error = ErrorSlot::default();
        let ctrl = controller_of(controller)?;
        let io = io_of(io, &error)?;
        let record = record.map(|path| {
            let (scenario, version) = run_info.unwrap_or_default();
            Record {
                path,
                force,
                scenario,
                version,
                user: record_meta.unwrap_or_default().into_iter().collect(),
            }
        });
        let opts = Options {
            period,
            wait: wait.to_string(),
            spin,
            priority,
            settle_limit,
            record,
            live,
        };
        let session = Session::new(ctrl, io, &opts).map_err(invalid)?;
        Ok(PyRunner { session, error })
    }

    /// Starts the loop in its own thread, for `seconds` (None: until `stop()`); returns at once.
    /// Warns (RuntimeWarning) when SCHED_FIFO was asked for and refused.
    #[pyo3(signature = (seconds = None))]
    fn start(&self, py: Python<'_>, seconds: Option<f64>) -> PyResult<()> {
        if self.session.running() {
            return Err(invalid("Runner: already running (stop() it first)"));
        }
        self.join(py)?;
        if let Ok(mut s) = self.error.lock() {
            *s = None;
        }
        py.detach(|| self.session.start(seconds)).map_err(|e| {
            if e.contains("could not start") || e.contains("was lost") {
                SolverError::new_err(e.replace("runner:", "Runner:"))
            } else {
                invalid(e.replace("runner:", "Runner:"))
            }
        })?;
        if let Sched::Refused(e) = self.session.shared().sched() {
            let msg = CString::new(format!(
                "Runner: SCHED_FIFO refused ({}); the loop runs under the default policy",
                pm_core::runner::rt::errno_text(e)
            ))
            .unwrap_or_default();
            PyErr::warn(py, &py.get_type::<PyRuntimeWarning>(), &msg, 1)?;
        }
        Ok(())
    }

    /// Runs for `seconds` and returns `stats()`. Ctrl-C stops the loop with the axis safe, then raises
    /// KeyboardInterrupt; an IO exception or a controller error is raised after the valves are closed.
    fn run<'py>(&self, py: Python<'py>, seconds: f64) -> PyResult<Bound<'py, PyDict>> {
        self.start(py, Some(seconds))?;
        self.wait_watched(py)?;
        self.stats(py)
    }

    /// Waits until a run started with `start(seconds)` ends (Ctrl-C stops it safely and is raised).
    fn wait(&self, py: Python<'_>) -> PyResult<()> {
        self.wait_watched(py)
    }

    /// Stops the loop: the controller's safe state, then the valves closed; returns `stats()`.
    /// Raises the run's error if it failed.
    fn stop<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        self.session.stop();
        self.join(py)?;
        self.stats(py)
    }

    /// True while the loop runs.
    #[getter]
    #[pyo3(name = "running")]
    fn is_running(&self) -> bool {
        self.session.running()
    }

    /// The period, s.
    #[getter]
    fn period(&self) -> f64 {
        self.session.config().period
    }

    /// The latest snapshot of the loop (lock-free): phase, cycles, t, measurement, command, level,
    /// overruns, missed, lateness_us, sched.
    fn status<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let s = self.session.shared().status();
        let d = PyDict::new(py);
        d.set_item("phase", s.phase.name())?;
        d.set_item("cycles", s.cycles)?;
        d.set_item("t", s.t)?;
        d.set_item("measurement", s.measurement)?;
        d.set_item("command", s.command)?;
        d.set_item("level", s.level)?;
        d.set_item("overruns", s.overruns)?;
        d.set_item("missed", s.missed)?;
        d.set_item("lateness_us", s.lateness * 1e6)?;
        d.set_item("sched", self.session.sched_text())?;
        Ok(d)
    }

    /// Timing of the current or last run, microseconds: p50/p99/max of read, compute and write time,
    /// lateness (wake-up minus deadline) and jitter (|wake-up interval - period|); cycles, overruns,
    /// missed deadlines, the scheduling policy and the wait. Lateness and jitter are NaN unpaced.
    fn stats<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let shared = self.session.shared();
        let s = shared.status();
        let d = PyDict::new(py);
        for (name, h) in [
            "read_us",
            "compute_us",
            "write_us",
            "lateness_us",
            "jitter_us",
        ]
        .into_iter()
        .zip(shared.histograms())
        {
            d.set_item(name, quantiles(py, quantiles_us(&h.histogram()))?)?;
        }
        d.set_item("cycles", s.cycles)?;
        d.set_item("overruns", s.overruns)?;
        d.set_item("missed_deadlines", s.missed)?;
        d.set_item("period_us", self.session.config().period * 1e6)?;
        d.set_item("paced", self.session.paced())?;
        d.set_item("wait", self.session.wait_name())?;
        d.set_item(
            "spin_us",
            match self.session.config().wait {
                Wait::Spin { margin_ns } => margin_ns as f64 * 1e-3,
                Wait::Sleep => 0.0,
            },
        )?;
        d.set_item("sched", self.session.sched_text())?;
        d.set_item("recording_dropped", self.session.recording_dropped())?;
        if let Some((_, viewers)) = self.session.live() {
            let list = PyList::empty(py);
            for v in viewers {
                let e = PyDict::new(py);
                e.set_item("peer", v.peer)?;
                e.set_item("sent", v.sent)?;
                e.set_item("dropped", v.dropped)?;
                list.append(e)?;
            }
            d.set_item("live_viewers", list)?;
        }
        Ok(d)
    }

    /// The live view's `HOST:PORT` (None without one).
    fn live_address(&self) -> Option<String> {
        self.session.live().map(|(a, _)| a.to_string())
    }

    fn __enter__(slf: Py<Self>) -> Py<Self> {
        slf
    }

    /// Leaving a `with` block stops the loop safely (errors of the run are raised unless one is
    /// already propagating).
    fn __exit__(
        &self,
        py: Python<'_>,
        exc_type: Option<&Bound<'_, PyAny>>,
        _exc: Option<&Bound<'_, PyAny>>,
        _tb: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<bool> {
        self.session.stop();
        let r = self.join(py);
        if exc_type.is_none() {
            r?;
        }
        Ok(false)
    }
}

impl Drop for PyRunner {
    fn drop(&mut self) {
        self.session.stop();
        // The loop may need the GIL (CallbackIO): join it without holding the GIL.
        let _ = Python::try_attach(|py| py.detach(|| self.session.join()));
    }
}
