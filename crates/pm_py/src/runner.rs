//! Python access to the real-time runner: `Runner(controller, io, period)`, the simulated plant
//! `SimIO(scenario, realtime)` and the Python driver `CallbackIO(read, write)`. The loop runs in a Rust
//! thread without the GIL (with `CallbackIO` it takes the GIL twice per cycle, for the two calls);
//! `status()` and `stats()` read the lock-free snapshot and histograms.

use crate::errors::{invalid, IntoPy, SolverError};
use crate::io::{io_of, ErrorSlot};
use crate::runner_record::{Counters, RunnerRecording};
use crate::sim::PyAxisController;
use pm_core::cancel::Cancel;
use pm_core::histogram::Histogram;
use pm_core::runner::{
    check_period, cycles_of, rt, run_loop, Controller, End, Io, LoopConfig, Sched, Shared, Wait,
};
use pyo3::exceptions::PyRuntimeWarning;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::collections::BTreeMap;
use std::ffi::CString;
use std::path::PathBuf;
use std::sync::{Arc, Condvar, Mutex};
use std::thread::JoinHandle;
use std::time::Duration;

/// How often a waiting caller looks for a pending Ctrl-C.
const SIGNAL_POLL: Duration = Duration::from_millis(20);

/// Set by the loop thread as it ends, however it ends (a drop guard): a waiting caller sleeps on it
/// instead of polling the thread, so `run()` and `wait()` return when the loop does, not up to a poll
/// interval later. Taken only at the start and the end of a run, never in the loop.
#[derive(Default)]
struct Finished {
    flag: Mutex<bool>,
    cv: Condvar,
}

impl Finished {
    fn set(&self, value: bool) {
        if let Ok(mut f) = self.flag.lock() {
            *f = value;
        }
        self.cv.notify_all();
    }

    /// Waits up to `d` for the flag; true if it is set (or its lock is poisoned: do not wait on it).
    fn wait(&self, d: Duration) -> bool {
        let Ok(g) = self.flag.lock() else {
            return true;
        };
        self.cv
            .wait_timeout_while(g, d, |f| !*f)
            .map_or(true, |(f, _)| *f)
    }
}

/// Sets [`Finished`] when dropped.
struct SetOnDrop(Arc<Finished>);

impl Drop for SetOnDrop {
    fn drop(&mut self) {
        self.0.set(true);
    }
}

type Parts = (Box<dyn Controller>, Box<dyn Io>);
type Outcome = (Parts, pm_core::Result<End>);

/// The real-time loop: reads `io`, steps `controller` and writes the spool commands every `period` s
/// on absolute deadlines, in its own thread without the GIL (see docs/runner.md). `period` must equal
/// the controller's inner sample time; `stop()`, Ctrl-C, an IO exception and a controller error all
/// end with the valves closed.
#[pyclass(name = "Runner", module = "pm_axis._core", frozen, subclass)]
pub struct PyRunner {
    /// The controller and the IO while no loop runs (the loop thread owns them while it runs; the
    /// mutex is only taken here, by the owner, never in the loop).
    parts: Mutex<Option<Parts>>,
    thread: Mutex<Option<JoinHandle<Outcome>>>,
    finished: Arc<Finished>,
    shared: Arc<Shared>,
    cancel: Mutex<Cancel>,
    cfg: LoopConfig,
    priority: i32,
    wait_name: &'static str,
    error: ErrorSlot,
    paced: bool,
    /// The recording, when asked for (taken at the start and the end of a run, never in the loop).
    recording: Option<Mutex<RunnerRecording>>,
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

fn quantiles<'py>(py: Python<'py>, h: &Histogram) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("p50", h.quantile(0.5) * 1e-3)?;
    d.set_item("p99", h.quantile(0.99) * 1e-3)?;
    d.set_item(
        "max",
        if h.quantile(0.5).is_nan() {
            f64::NAN
        } else {
            h.max() * 1e-3
        },
    )?;
    Ok(d)
}

impl PyRunner {
    fn sched_text(&self) -> String {
        match self.shared.sched() {
            Sched::Pending => "pending".into(),
            Sched::Fifo => format!("SCHED_FIFO {}", self.priority),
            Sched::Normal => "SCHED_OTHER".into(),
            Sched::Refused(e) => format!("SCHED_OTHER (SCHED_FIFO refused: {})", rt::errno_text(e)),
        }
    }

    fn cancel_run(&self) {
        if let Ok(c) = self.cancel.lock() {
            c.cancel();
        }
    }

    fn running(&self) -> bool {
        self.thread
            .lock()
            .ok()
            .is_some_and(|t| t.as_ref().is_some_and(|t| !t.is_finished()))
    }

    /// Waits for the loop thread (GIL released) and takes the parts back; raises the run's error.
    fn join(&self, py: Python<'_>) -> PyResult<()> {
        let Some(t) = self.thread.lock().ok().and_then(|mut t| t.take()) else {
            return Ok(());
        };
        let (parts, r) = match py.detach(|| t.join()) {
            Ok(x) => x,
            Err(_) => return Err(SolverError::new_err("internal error in the runner's loop")),
        };
        if let Ok(mut p) = self.parts.lock() {
            *p = Some(parts);
        }
        self.finish_recording(py)?;
        match r {
            Ok(End::SettleTimeout) => PyErr::warn(
                py,
                &py.get_type::<PyRuntimeWarning>(),
                c"Runner: the controller did not reach its safe state within settle_limit; the valves were closed",
                1,
            ),
            Ok(_) => Ok(()),
            Err(e) => {
                let own = self.error.lock().ok().and_then(|mut s| s.take());
                Err(own.unwrap_or_else(|| crate::errors::to_py(e)))
            }
        }
    }

    /// The end of a recorded run: the writer drains the ring and writes the summary; its troubles are
    /// warnings.
    fn finish_recording(&self, py: Python<'_>) -> PyResult<()> {
        let Some(rec) = &self.recording else {
            return Ok(());
        };
        let s = self.shared.status();
        let counters = Counters {
            cycles: s.cycles,
            overruns: s.overruns,
            missed: s.missed,
            period_us: self.cfg.period * 1e6,
            paced: self.paced,
        };
        let warnings = py.detach(|| rec.lock().ok().map(|mut r| r.finish(&counters)));
        for w in warnings.unwrap_or_default() {
            let msg = CString::new(w).unwrap_or_default();
            PyErr::warn(py, &py.get_type::<PyRuntimeWarning>(), &msg, 1)?;
        }
        Ok(())
    }

    /// Waits until the run ends, watching for Ctrl-C every poll interval (which stops the loop safely,
    /// then is raised).
    fn wait_watched(&self, py: Python<'_>) -> PyResult<()> {
        while self.running() && !py.detach(|| self.finished.wait(SIGNAL_POLL)) {
            if let Err(e) = py.check_signals() {
                self.cancel_run();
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
    /// `pm_axis.user` metadata.
    #[new]
    #[pyo3(signature = (controller, io, period, *, wait = "spin", spin = 2e-4, priority = 80, settle_limit = 5.0,
                        record = None, force = false, run_info = None, record_meta = None))]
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
    ) -> PyResult<Self> {
        let error = ErrorSlot::default();
        let ctrl = controller_of(controller)?;
        let io = io_of(io, &error)?;
        check_period(period, ctrl.as_ref(), io.as_ref()).py_err()?;
        let (wait, wait_name) = match wait {
            "sleep" => (Wait::Sleep, "sleep"),
            "spin" => {
                if !(spin.is_finite() && (0.0..=period).contains(&spin)) {
                    return Err(invalid(format!(
                        "spin: must be within [0, period] s (got {spin})"
                    )));
                }
                (
                    Wait::Spin {
                        margin_ns: (spin * 1e9).round() as u64,
                    },
                    "spin",
                )
            }
            _ => {
                return Err(invalid(format!(
                    "wait: must be \"sleep\" or \"spin\" (got {wait:?})"
                )))
            }
        };
        if !(0..=99).contains(&priority) {
            return Err(invalid(format!(
                "priority: must be within 0..99 (got {priority})"
            )));
        }
        if !(settle_limit.is_finite() && settle_limit >= 0.0) {
            return Err(invalid(format!(
                "settle_limit: must be >= 0 s (got {settle_limit})"
            )));
        }
        let paced = io.paced();
        let recording = match record {
            Some(path) => {
                let (scenario, version) = run_info.unwrap_or_default();
                let dt = ctrl.inner_sample_time();
                let info = pm_record::RunInfo {
                    scenario,
                    version,
                    start_ns: 0,
                    inner_sample_time: dt,
                    nmpc_ratio: ctrl.nmpc_ratio(),
                    source: "runner".into(),
                    user: record_meta.unwrap_or_default().into_iter().collect(),
                };
                Some(RunnerRecording::new(&path, force, info)?)
            }
            None => None,
        };
        let shared = match &recording {
            Some(r) => Shared::with_recording(r.ring.clone()),
            None => Shared::new(),
        };
        Ok(PyRunner {
            parts: Mutex::new(Some((ctrl, io))),
            thread: Mutex::new(None),
            finished: Arc::default(),
            shared: Arc::new(shared),
            cancel: Mutex::new(Cancel::new()),
            cfg: LoopConfig {
                period,
                cycles: None,
                wait,
                settle_limit,
            },
            priority,
            wait_name,
            error,
            paced,
            recording: recording.map(Mutex::new),
        })
    }

    /// Starts the loop in its own thread, for `seconds` (None: until `stop()`); returns at once.
    /// Warns (RuntimeWarning) when SCHED_FIFO was asked for and refused.
    #[pyo3(signature = (seconds = None))]
    fn start(&self, py: Python<'_>, seconds: Option<f64>) -> PyResult<()> {
        if self.running() {
            return Err(invalid("Runner: already running (stop() it first)"));
        }
        self.join(py)?;
        let cycles = match seconds {
            Some(s) => Some(cycles_of(s, self.cfg.period).py_err()?),
            None => None,
        };
        let Some((mut ctrl, mut io)) = self.parts.lock().ok().and_then(|mut p| p.take()) else {
            return Err(SolverError::new_err(
                "Runner: its controller was lost by a failed run",
            ));
        };
        if let Some(rec) = &self.recording {
            let started = rec
                .lock()
                .map_err(|_| invalid("Runner: its recording was lost"))
                .and_then(|mut r| r.start());
            if let Err(e) = started {
                if let Ok(mut p) = self.parts.lock() {
                    *p = Some((ctrl, io));
                }
                return Err(e);
            }
        }
        self.shared.clear();
        let cancel = Cancel::new();
        if let Ok(mut c) = self.cancel.lock() {
            *c = cancel.clone();
        }
        if let Ok(mut s) = self.error.lock() {
            *s = None;
        }
        let cfg = LoopConfig { cycles, ..self.cfg };
        let shared = self.shared.clone();
        let priority = if self.paced { self.priority } else { 0 };
        self.finished.set(false);
        let finished = SetOnDrop(self.finished.clone());
        let spawned = std::thread::Builder::new()
            .name("pm-axis-runner".into())
            .spawn(move || {
                let _finished = finished;
                shared.set_sched(if priority == 0 {
                    Sched::Normal
                } else {
                    match rt::set_fifo(priority) {
                        Ok(()) => Sched::Fifo,
                        Err(e) => Sched::Refused(e),
                    }
                });
                let r = run_loop(ctrl.as_mut(), io.as_mut(), &cfg, &shared, &cancel);
                ((ctrl, io), r)
            });
        match spawned {
            Ok(t) => {
                if let Ok(mut slot) = self.thread.lock() {
                    *slot = Some(t);
                }
            }
            Err(_) => {
                return Err(SolverError::new_err(
                    "Runner: could not start the loop thread",
                ))
            }
        }
        let shared = self.shared.clone();
        py.detach(|| {
            for _ in 0..10_000 {
                if shared.sched() != Sched::Pending {
                    break;
                }
                std::thread::sleep(Duration::from_micros(100));
            }
        });
        if let Sched::Refused(e) = self.shared.sched() {
            let msg = CString::new(format!(
                "Runner: SCHED_FIFO refused ({}); the loop runs under the default policy",
                rt::errno_text(e)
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
        self.cancel_run();
        self.join(py)?;
        self.stats(py)
    }

    /// True while the loop runs.
    #[getter]
    #[pyo3(name = "running")]
    fn is_running(&self) -> bool {
        self.running()
    }

    /// The period, s.
    #[getter]
    fn period(&self) -> f64 {
        self.cfg.period
    }

    /// The latest snapshot of the loop (lock-free): phase, cycles, t, measurement, command, level,
    /// overruns, missed, lateness_us, sched.
    fn status<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let s = self.shared.status();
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
        d.set_item("sched", self.sched_text())?;
        Ok(d)
    }

    /// Timing of the current or last run, microseconds: p50/p99/max of read, compute and write time,
    /// lateness (wake-up minus deadline) and jitter (|wake-up interval - period|); cycles, overruns,
    /// missed deadlines, the scheduling policy and the wait. Lateness and jitter are NaN unpaced.
    fn stats<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let s = self.shared.status();
        let d = PyDict::new(py);
        for (name, h) in [
            "read_us",
            "compute_us",
            "write_us",
            "lateness_us",
            "jitter_us",
        ]
        .into_iter()
        .zip(self.shared.histograms())
        {
            d.set_item(name, quantiles(py, &h.histogram())?)?;
        }
        d.set_item("cycles", s.cycles)?;
        d.set_item("overruns", s.overruns)?;
        d.set_item("missed_deadlines", s.missed)?;
        d.set_item("period_us", self.cfg.period * 1e6)?;
        d.set_item("paced", self.paced)?;
        d.set_item("wait", self.wait_name)?;
        d.set_item(
            "spin_us",
            match self.cfg.wait {
                Wait::Spin { margin_ns } => margin_ns as f64 * 1e-3,
                Wait::Sleep => 0.0,
            },
        )?;
        d.set_item("sched", self.sched_text())?;
        d.set_item(
            "recording_dropped",
            self.shared.recording().map_or(0, |r| r.dropped()),
        )?;
        Ok(d)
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
        self.cancel_run();
        let r = self.join(py);
        if exc_type.is_none() {
            r?;
        }
        Ok(false)
    }
}

impl Drop for PyRunner {
    fn drop(&mut self) {
        self.cancel_run();
        if let Some(t) = self.thread.lock().ok().and_then(|mut t| t.take()) {
            // The loop may need the GIL (CallbackIO): wait for it without holding the GIL.
            let _ = Python::try_attach(|py| py.detach(|| t.join()));
        }
    }
}
