//! Python access to the reference moves: `sample_moves` evaluates the rest-to-rest polynomial in Rust,
//! vectorised over a time array.

use crate::errors::{invalid, IntoPy};
use numpy::{PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray1};
use pm_core::trajectory::{Channel, Move, Moves};
use pyo3::prelude::*;

/// Samples a trajectory at the times `t`: returns an (N, 8) array with, per row, position, velocity,
/// acceleration, jerk, then mean pressure and its first three derivatives. `channels[i]` is 0 for a
/// position move and 1 for a mean-pressure move.
#[pyfunction]
#[allow(clippy::too_many_arguments)]
pub fn sample_moves<'py>(
    py: Python<'py>,
    x0: f64,
    p_mean0: f64,
    channels: PyReadonlyArray1<'py, i64>,
    starts: PyReadonlyArray1<'py, f64>,
    durations: PyReadonlyArray1<'py, f64>,
    targets: PyReadonlyArray1<'py, f64>,
    t: PyReadonlyArray1<'py, f64>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let (c, s, d, g) = (
        channels.as_slice()?,
        starts.as_slice()?,
        durations.as_slice()?,
        targets.as_slice()?,
    );
    if s.len() != c.len() || d.len() != c.len() || g.len() != c.len() {
        return Err(invalid(
            "moves: channels, starts, durations and targets must have one length",
        ));
    }
    let moves = c
        .iter()
        .zip(s.iter().zip(d.iter().zip(g)))
        .map(|(&ch, (&start, (&duration, &target)))| {
            let channel = match ch {
                0 => Channel::Position,
                1 => Channel::MeanPressure,
                _ => return Err(invalid(format!("moves: channel must be 0 or 1, got {ch}"))),
            };
            Ok(Move {
                channel,
                start,
                duration,
                target,
            })
        })
        .collect::<PyResult<Vec<_>>>()?;
    let traj = Moves::new(x0, p_mean0, moves).py_err()?;
    let t = t.as_slice()?;
    let mut out = Vec::with_capacity(8 * t.len());
    for &ti in t {
        out.extend_from_slice(&traj.at(Channel::Position, ti));
        out.extend_from_slice(&traj.at(Channel::MeanPressure, ti));
    }
    PyArray1::from_vec(py, out).reshape([t.len(), 8])
}
