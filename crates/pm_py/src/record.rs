//! Python access to recordings: `simulate`'s recording file (created, checked, written as the run goes,
//! finished with the run's metrics) and `metrics_of`, the metrics recomputed from recorded samples by the
//! core's own accumulator.

use crate::errors::invalid;
use numpy::PyArray1;
use pm_core::metrics::{errors, MetricsAccumulator};
use pm_record::reader::Column;
use pm_record::topics::TOPICS;
use pm_record::{create, Recorder, RunInfo};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use pyo3::types::PyList;
use std::path::{Path, PathBuf};
use std::time::{SystemTime, UNIX_EPOCH};

/// The wall-clock time, ns since the Unix epoch (a recording's start time).
pub fn now_ns() -> u64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos() as u64)
}

/// Opens the recording at `path` for a run of `simulate` (the file checked before the run starts).
pub fn open(
    path: &Path,
    force: bool,
    scenario: String,
    version: String,
    inner_sample_time: f64,
    nmpc_ratio: usize,
) -> PyResult<Recorder> {
    let file = create(path, force).map_err(|e| invalid(e.to_string()))?;
    let info = RunInfo {
        scenario,
        version,
        start_ns: now_ns(),
        inner_sample_time,
        nmpc_ratio: nmpc_ratio as u64,
        source: "simulate".into(),
        user: Vec::new(),
    };
    Recorder::new(file, &info).map_err(|e| invalid(e.to_string()))
}

/// The metrics of recorded samples (the truth state and the reference at inner indices `k`; the NMPC
/// samples are those with `k % nmpc_ratio == 0`), accumulated by the core's `MetricsAccumulator`.
#[pyfunction]
#[allow(clippy::too_many_arguments)]
pub fn metrics_of<'py>(
    py: Python<'py>,
    k: Vec<u64>,
    t: Vec<f64>,
    x: Vec<f64>,
    p_l: Vec<f64>,
    p_r: Vec<f64>,
    x_ref: Vec<f64>,
    p_mean_ref: Vec<f64>,
    nmpc_ratio: u64,
    duration: f64,
    end_stop_hit: bool,
    supervisor_level_max: u8,
) -> PyResult<Bound<'py, PyDict>> {
    let n = k.len();
    if [&t, &x, &p_l, &p_r, &x_ref, &p_mean_ref]
        .iter()
        .any(|v| v.len() != n)
    {
        return Err(invalid("metrics_of: the arrays must have the same length"));
    }
    if nmpc_ratio == 0 {
        return Err(invalid("metrics_of: nmpc_ratio must be at least 1"));
    }
    let mut acc = MetricsAccumulator::new(duration);
    for i in 0..n {
        if k[i] % nmpc_ratio == 0 {
            let s = [x[i], 0.0, p_l[i], p_r[i], 0.0, 0.0];
            acc.add(t[i], errors(&s, x_ref[i], p_mean_ref[i]));
        }
    }
    let m = acc.finish(end_stop_hit);
    let d = PyDict::new(py);
    d.set_item("max_abs_ex_mm", m.max_abs_ex_mm)?;
    d.set_item("rms_ex_mm", m.rms_ex_mm)?;
    d.set_item("max_abs_ep_bar", m.max_abs_ep_bar)?;
    d.set_item("ss_abs_ex_mm", m.ss_abs_ex_mm)?;
    d.set_item("ss_abs_ep_bar", m.ss_abs_ep_bar)?;
    d.set_item("end_stop_hit", m.end_stop_hit)?;
    d.set_item("supervisor_level_max", supervisor_level_max)?;
    d.set_item("safe_state_entered", supervisor_level_max == 3)?;
    Ok(d)
}

/// Field rows of a topic: (name, kind, unit, doc).
type FieldRows = Vec<(&'static str, &'static str, &'static str, &'static str)>;

/// The topics of a recording: (topic, schema name, doc, [(field, kind, unit, doc)]), for the reader and
/// docs/recording.md.
#[pyfunction]
pub fn recording_topics() -> Vec<(&'static str, &'static str, &'static str, FieldRows)> {
    pm_record::topics::TOPICS
        .iter()
        .map(|t| {
            let fields = t
                .fields
                .iter()
                .map(|f| (f.name, f.kind.name(), f.unit, f.doc))
                .collect();
            (t.name, t.schema, t.doc, fields)
        })
        .collect()
}

/// The tracking errors of recorded samples, `(e_x in mm, e_p in bar)` each, by the core's `errors`.
#[pyfunction]
pub fn errors_of(
    x: Vec<f64>,
    p_l: Vec<f64>,
    p_r: Vec<f64>,
    x_ref: Vec<f64>,
    p_mean_ref: Vec<f64>,
) -> PyResult<(Vec<f64>, Vec<f64>)> {
    let n = x.len();
    if [&p_l, &p_r, &x_ref, &p_mean_ref]
        .iter()
        .any(|v| v.len() != n)
    {
        return Err(invalid("errors_of: the arrays must have the same length"));
    }
    Ok((0..n)
        .map(|i| {
            errors(
                &[x[i], 0.0, p_l[i], p_r[i], 0.0, 0.0],
                x_ref[i],
                p_mean_ref[i],
            )
        })
        .unzip())
}

/// Reads the recording at `path` (GIL released): `{"columns": {topic: {field: array or list}}, "channels":
/// [topic], "metadata": {name: {key: value}}, "complete": bool}`; InvalidInput for a file that cannot be
/// read or is not MCAP.
#[pyfunction]
pub fn read_recording<'py>(py: Python<'py>, path: PathBuf) -> PyResult<Bound<'py, PyDict>> {
    let shown = path.display().to_string();
    let bytes = py
        .detach(|| std::fs::read(&path))
        .map_err(|e| invalid(format!("recording: cannot read {shown}: {e}")))?;
    let c = py
        .detach(|| pm_record::reader::read(&bytes))
        .map_err(|e| invalid(format!("recording: {shown} {e}")))?;
    let cols = PyDict::new(py);
    for (topic, columns) in TOPICS.iter().zip(c.columns) {
        let d = PyDict::new(py);
        for (field, col) in topic.fields.iter().zip(columns) {
            match col {
                Column::Number(v) => d.set_item(field.name, PyArray1::from_vec(py, v))?,
                Column::Integer(v) => d.set_item(field.name, PyArray1::from_vec(py, v))?,
                Column::Boolean(v) => d.set_item(field.name, PyArray1::from_vec(py, v))?,
                Column::Text(v) => d.set_item(field.name, PyList::new(py, v)?)?,
            }
        }
        cols.set_item(topic.name, d)?;
    }
    let meta = PyDict::new(py);
    for (name, pairs) in c.metadata {
        let d = PyDict::new(py);
        for (k, v) in pairs {
            d.set_item(k, v)?;
        }
        meta.set_item(name, d)?;
    }
    let out = PyDict::new(py);
    out.set_item("columns", cols)?;
    out.set_item("channels", c.channels)?;
    out.set_item("metadata", meta)?;
    out.set_item("complete", c.complete)?;
    Ok(out)
}
