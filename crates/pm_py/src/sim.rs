//! Python access to the closed loop: `simulate(scenario, cancel)` (run in a worker thread without the
//! GIL while the calling thread watches for Ctrl-C), the embedded-style `AxisController`, and the core's
//! cancel flag as `CancelToken`.

use crate::config::table_of;
use crate::config::{cascade_config, moves_of, sim_config};
use crate::errors::{invalid, IntoPy, SolverError};
use numpy::{PyArray1, PyArrayMethods, PyUntypedArrayMethods};
use pm_core::cancel::Cancel;
use pm_core::cascade::AxisController;
use pm_core::simulation::{simulate_with, NoSink, SampleSink, SimOutput};
use pm_core::trajectory::Reference;
use pm_record::{metrics_json, Recorder};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyFloat, PyList, PyTuple};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

/// A reference sampled on the inner grid: (x, v, a, p_mean).
type SampledReference = (Vec<f64>, Vec<f64>, Vec<f64>, Vec<f64>);

/// How often the calling thread looks for a pending Ctrl-C while a simulation runs.
const SIGNAL_POLL: Duration = Duration::from_millis(20);

/// The core's cancel flag: `cancel()` stops every simulation that was given this token at its next
/// inner sample (it then raises `KeyboardInterrupt`). Safe to call from any thread.
#[pyclass(name = "CancelToken", module = "pm_axis._core", frozen)]
#[derive(Clone, Default)]
pub struct PyCancel {
    pub(crate) inner: Cancel,
}

#[pymethods]
impl PyCancel {
    #[new]
    fn new() -> Self {
        Self::default()
    }

    /// Sets the flag.
    fn cancel(&self) {
        self.inner.cancel();
    }

    /// True once `cancel()` was called.
    #[getter]
    fn cancelled(&self) -> bool {
        self.inner.is_cancelled()
    }

    /// The fraction of its inner samples that the simulation given this token has done, in [0, 1]; None
    /// before it started.
    #[getter]
    fn progress(&self) -> Option<f64> {
        self.inner.progress()
    }
}

/// Runs `job` in a worker thread without the GIL. The calling thread wakes every 20 ms to run Python's
/// signal handlers; a pending `KeyboardInterrupt` (Ctrl-C) sets `cancel`, waits for the worker to stop
/// and is raised.
pub fn run_watched<T: Send>(
    py: Python<'_>,
    cancel: &Cancel,
    job: impl FnOnce() -> pm_core::Result<T> + Send,
) -> PyResult<T> {
    // Set by the worker, also if the job panics (a drop guard), before it wakes the caller:
    // `is_finished` may still be false then (the thread has not exited yet), and a caller that parked
    // again on it would sleep a whole poll interval.
    let done = AtomicBool::new(false);
    let waker = Waker {
        done: &done,
        caller: std::thread::current(),
    };
    std::thread::scope(|s| {
        let worker = s.spawn(move || {
            let _wake_on_exit = waker;
            job()
        });
        let mut interrupted = None;
        while !done.load(Ordering::Acquire) {
            py.detach(|| std::thread::park_timeout(SIGNAL_POLL));
            if interrupted.is_none() {
                if let Err(e) = py.check_signals() {
                    cancel.cancel();
                    interrupted = Some(e);
                }
            }
        }
        let r = py.detach(|| worker.join());
        match (interrupted, r) {
            (Some(e), _) => Err(e),
            (None, Ok(r)) => r.py_err(),
            (None, Err(_)) => Err(SolverError::new_err("internal error in the simulation")),
        }
    })
}

/// Sets `done` and wakes `caller` when dropped: at the end of the worker, however it ends.
struct Waker<'a> {
    done: &'a AtomicBool,
    caller: std::thread::Thread,
}

impl Drop for Waker<'_> {
    fn drop(&mut self) {
        self.done.store(true, Ordering::Release);
        self.caller.unpark();
    }
}

fn output_dict<'py>(py: Python<'py>, out: SimOutput) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let arrays = [
        ("t", out.t),
        ("x", out.x),
        ("v", out.v),
        ("p_l", out.p_l),
        ("p_r", out.p_r),
        ("x_ref", out.x_ref),
        ("p_mean_ref", out.p_mean_ref),
        ("f_hat", out.f_hat),
        ("valve_l", out.valve_l),
        ("valve_r", out.valve_r),
        ("nmpc_error", out.nmpc_error),
        ("p_l_des", out.p_l_des),
        ("p_r_des", out.p_r_des),
        ("ex_mm", out.ex_mm),
        ("ep_bar", out.ep_bar),
        ("supervisor_level", out.supervisor_level),
    ];
    for (k, v) in arrays {
        d.set_item(k, PyArray1::from_vec(py, v))?;
    }
    crate::learning::set_learning_arrays(py, &d, &out.learning, &out.learning_status)?;
    match &out.learned {
        Some(l) => d.set_item("learned", crate::learning::learned_dict(py, l)?)?,
        None => d.set_item("learned", py.None())?,
    }
    // The supervisor's end status as arrays (empty without it): the count of each reason by code, and
    // the code of the safe state's reason.
    let (counts, safe_reason) = match out.supervisor {
        Some(st) => (
            st.counts.iter().map(|&n| n as f64).collect(),
            st.safe_reason
                .map(|r| f64::from(r.code()))
                .into_iter()
                .collect(),
        ),
        None => (Vec::new(), Vec::new()),
    };
    d.set_item("supervisor_counts", PyArray1::from_vec(py, counts))?;
    d.set_item(
        "supervisor_safe_reason",
        PyArray1::from_vec(py, safe_reason),
    )?;
    let m = out.metrics;
    let md = PyDict::new(py);
    md.set_item("max_abs_ex_mm", m.max_abs_ex_mm)?;
    md.set_item("rms_ex_mm", m.rms_ex_mm)?;
    md.set_item("max_abs_ep_bar", m.max_abs_ep_bar)?;
    md.set_item("ss_abs_ex_mm", m.ss_abs_ex_mm)?;
    md.set_item("ss_abs_ep_bar", m.ss_abs_ep_bar)?;
    md.set_item("end_stop_hit", m.end_stop_hit)?;
    md.set_item("supervisor_level_max", m.supervisor_level_max)?;
    md.set_item("safe_state_entered", m.safe_state_entered)?;
    d.set_item("metrics", md)?;
    let t = out.timing;
    let td = PyDict::new(py);
    td.set_item("wall_s", t.wall_s)?;
    td.set_item("real_time_factor", t.real_time_factor)?;
    td.set_item("step_p50_us", t.step_p50_us)?;
    td.set_item("step_p99_us", t.step_p99_us)?;
    td.set_item("step_max_us", t.step_max_us)?;
    td.set_item("nmpc_step_p50_us", t.nmpc_step_p50_us)?;
    d.set_item("timing", td)?;
    Ok(d)
}

/// Runs the closed loop of a normalised scenario (trajectory resolved to its moves), the reference
/// evaluated in Rust; stops with `KeyboardInterrupt` on Ctrl-C or when `cancel` is set. With `record`
/// (a path) every recorded sample is written there as the run goes (`run_info = (scenario text,
/// version)`); an existing file is replaced only with `force`, and the path is checked first; with
/// `arrays` false the result's arrays stay empty (memory bounded whatever the duration).
#[pyfunction]
#[pyo3(signature = (scenario, cancel = None, record = None, force = false, run_info = None, arrays = true))]
pub fn simulate<'py>(
    py: Python<'py>,
    scenario: &Bound<'py, PyDict>,
    cancel: Option<PyRef<'py, PyCancel>>,
    record: Option<PathBuf>,
    force: bool,
    run_info: Option<(String, String)>,
    arrays: bool,
) -> PyResult<Bound<'py, PyDict>> {
    let (cfg, moves) = sim_config(scenario)?;
    let r = Reference::from_moves(moves, cfg.controller.inner_sample_time).py_err()?;
    let token = cancel.map(|c| c.inner.clone()).unwrap_or_default();
    let t = token.clone();
    let Some(path) = record else {
        let out = run_watched(py, &token, move || {
            simulate_with(&cfg, r, &t, &mut NoSink, true)
        })?;
        return output_dict(py, out);
    };
    let (_, every) = cfg.samples().py_err()?;
    if every == 0 {
        return Err(invalid("record: needs record_interval > 0"));
    }
    let (text, version) = run_info.unwrap_or_default();
    let ratio = cfg.controller.ratio().py_err()?;
    let mut rec = crate::record::open(
        &path,
        force,
        text,
        version,
        cfg.controller.inner_sample_time,
        ratio,
    )?;
    let sink: &mut Recorder = &mut rec;
    let out = run_watched(py, &token, move || {
        simulate_with(&cfg, r, &t, sink as &mut dyn SampleSink, arrays)
    });
    let out = match (out, rec.error()) {
        (Err(_), Some(e)) => return Err(invalid(e.to_string())),
        (out, _) => out?,
    };
    rec.finish(&metrics_json(&out.metrics))
        .map_err(|e| invalid(e.to_string()))?;
    output_dict(py, out)
}

/// Four floats from a tuple or list of four numbers, or a float64 array of shape (4,), without the
/// general sequence conversion; `None` for anything else (the caller falls back to it).
fn measurement_fast(m: &Bound<'_, PyAny>) -> Option<[f64; 4]> {
    let num = |o: Borrowed<'_, '_, PyAny>| -> Option<f64> {
        match o.cast::<PyFloat>() {
            Ok(f) => Some(f.value()),
            Err(_) => o.extract::<f64>().ok(),
        }
    };
    if let Ok(t) = m.cast::<PyTuple>() {
        if t.len() != 4 {
            return None;
        }
        let mut out = [0.0; 4];
        for (i, o) in out.iter_mut().enumerate() {
            *o = num(t.get_borrowed_item(i).ok()?)?;
        }
        return Some(out);
    }
    if let Ok(l) = m.cast::<PyList>() {
        if l.len() != 4 {
            return None;
        }
        let mut out = [0.0; 4];
        for (i, o) in out.iter_mut().enumerate() {
            *o = num(l.get_item(i).ok()?.as_borrowed())?;
        }
        return Some(out);
    }
    if let Ok(a) = m.cast::<PyArray1<f64>>() {
        if a.len() != 4 {
            return None;
        }
        // Element reads (no borrow registration, which costs more than the four copies).
        return Some([
            a.get_owned(0)?,
            a.get_owned(1)?,
            a.get_owned(2)?,
            a.get_owned(3)?,
        ]);
    }
    None
}

/// A measurement `(x_S, v_S, p_l, p_r)` from any sequence of four numbers.
pub fn measurement_of(m: &Bound<'_, PyAny>) -> PyResult<[f64; 4]> {
    if let Some(v) = measurement_fast(m) {
        return Ok(v);
    }
    m.extract::<[f64; 4]>()
        .map_err(|_| invalid("measurement: must be four numbers (x_S, v_S, p_l, p_r)"))
}

/// The embedded-style cascade controller.
#[pyclass(name = "AxisController", module = "pm_axis._core", subclass)]
pub struct PyAxisController {
    pub(crate) inner: AxisController,
}

#[pymethods]
impl PyAxisController {
    /// A controller for a normalised scenario (trajectory resolved). Its reference is the trajectory's
    /// moves, or `reference = (x, v, a, p_mean)`: arrays sampled on the inner grid from t = 0 (past their
    /// end the last position and mean pressure hold with v = a = 0).
    #[new]
    #[pyo3(signature = (scenario, reference = None))]
    fn new(scenario: &Bound<'_, PyDict>, reference: Option<SampledReference>) -> PyResult<Self> {
        let cfg = cascade_config(&table_of(scenario, "controller", "controller")?)?;
        let r = match reference {
            Some((x, v, a, p)) => Reference::new(x, v, a, p).py_err()?,
            None => {
                let moves = moves_of(&table_of(scenario, "trajectory", "trajectory")?)?;
                Reference::from_moves(moves, cfg.inner_sample_time).py_err()?
            }
        };
        Ok(PyAxisController {
            inner: AxisController::new(cfg, r).py_err()?,
        })
    }

    /// Restarts at t = 0 with the measurement `(x_S, v_S, p_l, p_r)`.
    fn reset(&mut self, measurement: &Bound<'_, PyAny>) -> PyResult<()> {
        self.inner.reset(measurement_of(measurement)?).py_err()
    }

    /// The start-up calibration of the pressure sensors: with both muscles vented they read `p_l`,
    /// `p_r` (Pa); `ambient` is the ambient pressure (Pa; default 1 bar, the plant's). Their offsets are taken off every later
    /// reading. `InvalidInput` for a non-finite reading or an offset above 1 bar.
    #[pyo3(signature = (p_l, p_r, ambient = 100000.0))]
    fn calibrate_pressure_offsets(&mut self, p_l: f64, p_r: f64, ambient: f64) -> PyResult<()> {
        self.inner
            .calibrate_pressure_offsets([p_l, p_r], ambient)
            .py_err()
    }

    /// The offsets of the start-up calibration `(b_l, b_r)`, Pa (0 without one).
    fn pressure_calibration(&self) -> (f64, f64) {
        let [a, b] = self.inner.pressure_calibration();
        (a, b)
    }

    /// One inner sample at time `t`: returns the spool commands `(s_l, s_r)`.
    fn step(&mut self, t: f64, measurement: &Bound<'_, PyAny>) -> PyResult<(f64, f64)> {
        let s = self.inner.step(t, measurement_of(measurement)?).py_err()?;
        Ok((s[0], s[1]))
    }

    /// The plant's start-up state (x_S, v_S, p_l, p_r, s_l, s_r): at rest at the reference's start, the
    /// pressures at the flat equilibrium (47) of the controller's model, spools closed.
    fn start_state<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.inner.start_state())
    }

    /// Inner sample time, s.
    #[getter]
    fn inner_sample_time(&self) -> f64 {
        self.inner.config().inner_sample_time
    }

    /// NMPC sample time, s.
    #[getter]
    fn sample_time(&self) -> f64 {
        self.inner.config().nmpc.sample_time
    }

    /// The time the next step expects, s.
    #[getter]
    fn next_time(&self) -> f64 {
        self.inner.next_index() as f64 * self.inner.config().inner_sample_time
    }

    /// With `[controller.learning]` on: `{values, learns, bounds, counts, model}`, the estimator's values
    /// of every slot, the slots that learn, their bounds, what it did, and the model in use as
    /// `[controller.model]` members; None with learning off.
    fn learning<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
        crate::learning::controller_learning(py, &self.inner)
    }

    /// What the last step did; `nmpc` holds the last NMPC sample's diagnostics (as `Nmpc.step`'s info).
    fn diagnostics<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = self.inner.diagnostics();
        let out = PyDict::new(py);
        out.set_item("index", d.index)?;
        out.set_item("f_hat", d.f_hat)?;
        out.set_item("f_hat_observer", d.f_hat_observer)?;
        out.set_item("nmpc_ran", d.nmpc_ran)?;
        out.set_item("p_desired", (d.p_desired[0], d.p_desired[1]))?;
        out.set_item("dp_desired", (d.dp_desired[0], d.dp_desired[1]))?;
        out.set_item("capped", (d.capped[0], d.capped[1]))?;
        out.set_item("spool", (d.spool[0], d.spool[1]))?;
        if let Some(i) = &d.nmpc {
            out.set_item("nmpc", crate::step_info::step_info_dict(py, i)?)?;
        }
        Ok(out)
    }
}
