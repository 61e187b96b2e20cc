//! Python access to `pm_core::lukes` (the scalar Lukes law) and to the scheduled pressure feedback
//! law of `pm_core::pressure` (vectorised, for figures like the paper's Fig. 2). Conversions only.

use crate::errors::{invalid, IntoPy};
use numpy::{PyArray1, PyArrayMethods, PyReadonlyArray1};
use pm_core::lukes::{scalar_law as core_scalar_law, MAX_DEGREE};
use pm_core::model::Side;
use pm_core::params::AxisModel;
use pm_core::pressure::{PressureTuning, ScheduledLaw};
use pyo3::prelude::*;

fn series_of(v: &Bound<'_, PyAny>, name: &str) -> PyResult<Vec<f64>> {
    v.extract::<Vec<f64>>()
        .map_err(|_| invalid(format!("{name}: must be a 1-D sequence of numbers")))
}

fn degree_of(degree: i64, name: &str) -> PyResult<usize> {
    if degree < 1 {
        return Err(invalid(format!("{name}: must be >= 1 (got {degree})")));
    }
    if degree > MAX_DEGREE as i64 {
        return Err(invalid(format!(
            "{name}: must be <= {MAX_DEGREE} (got {degree})"
        )));
    }
    Ok(degree as usize)
}

/// Feedback coefficients `u[0..=degree]` (`u[0] = 0`) of the Lukes law for `dx/dt = f(x) + g(x) u`
/// (power-series coefficients `f[0..]`, `g[0..]`, `f[0] = 0`) and cost `1/2 int(q x^2 + r u^2)`.
#[pyfunction]
pub fn scalar_law<'py>(
    py: Python<'py>,
    f: &Bound<'py, PyAny>,
    g: &Bound<'py, PyAny>,
    q: f64,
    r: f64,
    degree: i64,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let f = series_of(f, "f")?;
    let g = series_of(g, "g")?;
    let k = degree_of(degree, "degree")?;
    let mut out = vec![0.0; k + 1];
    core_scalar_law(&f, &g, q, r, k, &mut out).py_err()?;
    Ok(PyArray1::from_vec(py, out))
}

/// Two arrays of the same length (total feedback, nonlinear part).
type ArrayPair<'py> = (Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<f64>>);

/// The scheduled feedback law `u_FB(p; x_S, v_S)` of one muscle (W, `R T0 mdot`) at the points
/// `(p[i], x_s[i])` (equal lengths) and velocity `v_s`; returns `(u_fb, u_fb_linear)`. Tuning as the
/// `[controller]` keys: `pressure_bandwidth`, or `pressure_weights = (q, r)` when given.
#[pyfunction]
#[pyo3(signature = (p, x_s, v_s, side = "left", lukes_degree = 3, pressure_bandwidth = 80.0, pressure_weights = None))]
#[allow(clippy::too_many_arguments)]
pub fn pressure_feedback_law<'py>(
    py: Python<'py>,
    p: PyReadonlyArray1<'py, f64>,
    x_s: PyReadonlyArray1<'py, f64>,
    v_s: f64,
    side: &str,
    lukes_degree: i64,
    pressure_bandwidth: f64,
    pressure_weights: Option<(f64, f64)>,
) -> PyResult<ArrayPair<'py>> {
    let side = match side {
        "left" => Side::Left,
        "right" => Side::Right,
        _ => {
            return Err(invalid(format!(
                "side: must be \"left\" or \"right\", got {side:?}"
            )))
        }
    };
    let k = degree_of(lukes_degree, "controller.lukes_degree")?;
    let tuning = match pressure_weights {
        Some((q, r)) => PressureTuning::Weights { q, r },
        None => PressureTuning::Bandwidth(pressure_bandwidth),
    };
    let opts = pm_core::pressure::PressureOptions {
        lukes_degree: k,
        tuning,
        ..Default::default()
    };
    opts.validate().py_err()?;
    let p = p.to_vec()?;
    let x = x_s.to_vec()?;
    if p.len() != x.len() {
        return Err(invalid(format!(
            "x_s: must have the length of p ({}), got {}",
            p.len(),
            x.len()
        )));
    }
    pm_core::error::finite("v_S", v_s).py_err()?;
    let res = py.detach(move || -> pm_core::Result<(Vec<f64>, Vec<f64>)> {
        let mut u = Vec::with_capacity(p.len());
        let mut lin = Vec::with_capacity(p.len());
        let mut cache: Option<(f64, ScheduledLaw)> = None;
        for (&pi, &xi) in p.iter().zip(&x) {
            pm_core::error::finite("p", pi)?;
            pm_core::error::finite("x_S", xi)?;
            let law = match cache {
                Some((xc, law)) if xc == xi => law,
                _ => {
                    let law = ScheduledLaw::new(&AxisModel::NOMINAL, side, xi, v_s, tuning, k)?;
                    cache = Some((xi, law));
                    law
                }
            };
            u.push(law.feedback(pi));
            lin.push(law.feedback_linear(pi));
        }
        Ok((u, lin))
    });
    let (u, lin) = res.py_err()?;
    Ok((PyArray1::from_vec(py, u), PyArray1::from_vec(py, lin)))
}
