//! Python access to the supervisor (`pm_axis._core.Supervisor`): conversions only; the ladder, the
//! detectors and the watchdog live in `pm_core::supervisor`.

use crate::config::table_of;
use crate::config::{cascade_config, moves_of, supervisor_config};
use crate::errors::IntoPy;
use crate::sim::measurement_of;
use pm_core::supervisor::{Event, Reason, Supervisor};
use pm_core::trajectory::Reference;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

const CHANNELS: [&str; 4] = ["x", "v", "p_l", "p_r"];

/// The names of the supervisor's reason codes, by code.
#[pyfunction]
pub fn supervisor_reasons() -> Vec<&'static str> {
    Reason::ALL.iter().map(|r| r.name()).collect()
}

/// The supervisor's fixed detector and trigger thresholds (`pm_core::supervisor::detect`), SI units, by
/// the constant's name in lower case (for the reference, docs/supervisor.md).
#[pyfunction]
pub fn supervisor_thresholds(py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
    use pm_core::supervisor::detect as d;
    let out = PyDict::new(py);
    out.set_item("stroke", pm_core::consts::DL_MAX)?;
    out.set_item("x_range", d::X_RANGE)?;
    out.set_item("v_range", d::V_RANGE)?;
    out.set_item("p_range_low", d::P_RANGE_LOW)?;
    out.set_item("v_physical", d::V_PHYSICAL)?;
    out.set_item("noise_margin", d::NOISE_MARGIN.to_vec())?;
    out.set_item("stuck_time", d::STUCK_TIME)?;
    out.set_item("stuck_tolerance", d::STUCK_TOLERANCE.to_vec())?;
    out.set_item("p_limit_low", d::P_LIMIT_LOW)?;
    out.set_item("p_limit_high", d::P_LIMIT_HIGH)?;
    out.set_item("pressure_lost", d::PRESSURE_LOST)?;
    Ok(out)
}

fn event_dict<'py>(py: Python<'py>, e: &Event) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("t", e.t)?;
    d.set_item("level", e.level)?;
    d.set_item("reason", e.reason.name())?;
    d.set_item("code", e.reason.code())?;
    d.set_item("channel", e.channel.map(|c| CHANNELS[c as usize]))?;
    Ok(d)
}

/// The supervised cascade of a scenario.
#[pyclass(name = "Supervisor", module = "pm_axis._core", subclass)]
pub struct PySupervisor {
    pub(crate) inner: Supervisor,
}

#[pymethods]
impl PySupervisor {
    /// A supervisor for a normalised scenario (trajectory resolved): its `[controller]`, trajectory and
    /// `[supervisor]` settings (`enabled` is not needed here).
    #[new]
    fn new(scenario: &Bound<'_, PyDict>) -> PyResult<Self> {
        let cfg = cascade_config(&table_of(scenario, "controller", "controller")?)?;
        let sup = supervisor_config(&table_of(scenario, "supervisor", "supervisor")?)?;
        let moves = moves_of(&table_of(scenario, "trajectory", "trajectory")?)?;
        let r = Reference::from_moves(moves, cfg.inner_sample_time).py_err()?;
        Ok(PySupervisor {
            inner: Supervisor::new(sup, cfg, r).py_err()?,
        })
    }

    /// Restarts at t = 0 with the measurement `(x_S, v_S, p_l, p_r)` (it must be valid).
    fn reset(&mut self, measurement: &Bound<'_, PyAny>) -> PyResult<()> {
        self.inner.reset(measurement_of(measurement)?).py_err()
    }

    /// One step at time `t`: finite spool commands `(s_l, s_r)` within [-1, 1] whatever the measurement;
    /// raises `InvalidInput` only for a bad `t`.
    fn step(&mut self, t: f64, measurement: &Bound<'_, PyAny>) -> PyResult<(f64, f64)> {
        let s = self.inner.step(t, measurement_of(measurement)?).py_err()?;
        Ok((s[0], s[1]))
    }

    /// The cascade's start-up calibration of the pressure sensors (as
    /// `AxisController.calibrate_pressure_offsets`).
    #[pyo3(signature = (p_l, p_r, ambient = 100000.0))]
    fn calibrate_pressure_offsets(&mut self, p_l: f64, p_r: f64, ambient: f64) -> PyResult<()> {
        self.inner
            .calibrate_pressure_offsets([p_l, p_r], ambient)
            .py_err()
    }

    /// Leaves the safe state (faults cleared and detected afresh, the trajectory's reference again;
    /// with learning on, the prior model goes in use again).
    fn reset_fault(&mut self) {
        self.inner.reset_fault();
    }

    /// The level of the last step (0 normal, 1 fallback, 2 measurement fault, 3 safe state).
    #[getter]
    fn level(&self) -> u8 {
        self.inner.level()
    }

    /// Inner sample time, s.
    #[getter]
    fn inner_sample_time(&self) -> f64 {
        self.inner.controller().config().inner_sample_time
    }

    /// The status: level, highest level, safe state (action, reason), active faults per channel, counts
    /// per reason, last event, overruns.
    fn status<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let s = self.inner.status();
        let d = PyDict::new(py);
        d.set_item("level", s.level)?;
        d.set_item("level_max", s.level_max)?;
        d.set_item("safe", s.safe)?;
        d.set_item("action", s.action.map(|a| a.name()))?;
        d.set_item("safe_reason", s.safe_reason.map(|r| r.name()))?;
        let active = PyDict::new(py);
        for (c, f) in CHANNELS.iter().zip(s.active) {
            if let Some(r) = f {
                active.set_item(*c, r.name())?;
            }
        }
        d.set_item("active_faults", active)?;
        let counts = PyDict::new(py);
        for r in Reason::ALL {
            counts.set_item(r.name(), s.counts[r as usize])?;
        }
        d.set_item("counts", counts)?;
        match &s.last_event {
            Some(e) => d.set_item("last_event", event_dict(py, e)?)?,
            None => d.set_item("last_event", py.None())?,
        }
        d.set_item("overruns", s.overruns)?;
        d.set_item("overruns_in_a_row", s.overruns_in_a_row)?;
        d.set_item("skipped_samples", s.skipped_samples)?;
        d.set_item(
            "learning",
            crate::learning::controller_learning(py, self.inner.controller())?,
        )?;
        Ok(d)
    }

    /// The event log, oldest first (at most the newest 64 events): `(t, level, reason code)`.
    fn events<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let items: Vec<(f64, u8, u8)> = self
            .inner
            .events()
            .iter()
            .map(|e| (e.t, e.level, e.reason.code()))
            .collect();
        PyList::new(py, items)
    }
}
