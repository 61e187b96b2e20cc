//! Python access to `pm_core::lukes` (the scalar Lukes law), to the multivariable Lukes solver
//! `pm_core::albrekht` (paper eqs. (6)-(12): `lukes_solve`, `PolynomialLaw`) and to the scheduled pressure
//! feedback law of `pm_core::pressure` (vectorised, for figures like the paper's Fig. 2). Conversions only.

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

// ---------------------------------------------------------------------------------------------------
// The multivariable solver `pm_core::albrekht` (paper eqs. (6)-(12)).

use numpy::{AllowTypeChange, PyArray2, PyArrayLikeDyn, PyUntypedArrayMethods};
use pm_core::albrekht::{
    solve as core_solve, Exponents, PolynomialLaw, Problem, Sparse, StateCost, MAX_STATES,
};

type ArrayIn<'py> = PyArrayLikeDyn<'py, f64, AllowTypeChange>;

/// Terms `(exponents, coefficient)` of one polynomial, as `pm_axis.lukes.solve` normalises them.
type Terms = Vec<(Vec<i64>, f64)>;

fn sparse_of(terms: &Terms, n: usize, name: &str) -> PyResult<Sparse> {
    terms
        .iter()
        .map(|(e, c)| {
            if e.len() != n {
                return Err(invalid(format!(
                    "{name}: exponent tuple {e:?} must have {n} entries (one per state)"
                )));
            }
            let mut x: Exponents = [0; MAX_STATES];
            for (xi, &a) in x.iter_mut().zip(e) {
                *xi = u8::try_from(a).map_err(|_| {
                    invalid(format!(
                        "{name}: exponents must be integers within 0..=255, got {e:?}"
                    ))
                })?;
            }
            Ok((x, *c))
        })
        .collect()
}

fn square_of(rows: &[Vec<f64>], k: usize, name: &str) -> PyResult<Vec<f64>> {
    if rows.len() != k || rows.iter().any(|r| r.len() != k) {
        return Err(invalid(format!("{name}: must be a {k} x {k} matrix")));
    }
    Ok(rows.iter().flatten().copied().collect())
}

/// Solves Lukes' problem: `f` n lists of terms, `g` n lists of m lists of terms, `q_matrix` (n x n) or
/// `q_poly` (terms of l(x)), `r` (m x m), the feedback degree. Normalised input from
/// `pm_axis.lukes.solve`.
#[pyfunction]
#[pyo3(signature = (f, g, q_matrix, q_poly, r, degree))]
pub fn lukes_solve(
    py: Python<'_>,
    f: Vec<Terms>,
    g: Vec<Vec<Terms>>,
    q_matrix: Option<Vec<Vec<f64>>>,
    q_poly: Option<Terms>,
    r: Vec<Vec<f64>>,
    degree: i64,
) -> PyResult<PyPolynomialLaw> {
    let n = f.len();
    if n == 0 || n > MAX_STATES {
        return Err(invalid(format!(
            "f: must have 1..={MAX_STATES} state equations, got {n}"
        )));
    }
    if g.len() != n {
        return Err(invalid(format!(
            "g: must have n = {n} rows, got {}",
            g.len()
        )));
    }
    let m = g[0].len();
    if g.iter().any(|row| row.len() != m) {
        return Err(invalid(
            "g: every row must have the same number m of entries",
        ));
    }
    if m == 0 || m > pm_core::albrekht::MAX_INPUTS {
        return Err(invalid(format!(
            "g: must have 1..={} columns (inputs), got {m}",
            pm_core::albrekht::MAX_INPUTS
        )));
    }
    let degree = usize::try_from(degree)
        .map_err(|_| invalid(format!("degree: must be >= 1 (got {degree})")))?;
    let fs = f
        .iter()
        .map(|t| sparse_of(t, n, "f"))
        .collect::<PyResult<Vec<_>>>()?;
    let gs = g
        .iter()
        .flatten()
        .map(|t| sparse_of(t, n, "g"))
        .collect::<PyResult<Vec<_>>>()?;
    let q = match (q_matrix, q_poly) {
        (Some(qm), None) => StateCost::Matrix(square_of(&qm, n, "q")?),
        (None, Some(qp)) => StateCost::Polynomial(sparse_of(&qp, n, "q")?),
        _ => return Err(invalid("q: give either a matrix or a polynomial l(x)")),
    };
    let r = square_of(&r, m, "r")?;
    let problem = Problem {
        n,
        m,
        f: fs,
        g: gs,
        q,
        r,
    };
    let law = py.detach(move || core_solve(&problem, degree)).py_err()?;
    Ok(PyPolynomialLaw { inner: law })
}

/// The H2-optimal polynomial feedback of degree K from Lukes' method (`pm_axis.lukes.solve`).
#[pyclass(name = "PolynomialLaw", module = "pm_axis._core", frozen)]
pub struct PyPolynomialLaw {
    inner: PolynomialLaw,
}

/// The points of an `(n,)` or `(k, n)` array: (flat values, k, whether it was one point).
fn points(x: &ArrayIn<'_>, n: usize) -> PyResult<(Vec<f64>, usize, bool)> {
    let shape = x.shape().to_vec();
    let v: Vec<f64> = x.as_array().iter().copied().collect();
    match shape.as_slice() {
        [k] if *k == n => Ok((v, 1, true)),
        [k, c] if *c == n => Ok((v, *k, false)),
        _ => Err(invalid(format!(
            "x: must have shape ({n},) or (k, {n}), got {shape:?}"
        ))),
    }
}

impl PyPolynomialLaw {
    /// Applies `f` (one point, `width` outputs) to every point of `x`; returns the flat outputs.
    fn map_points<F>(
        &self,
        py: Python<'_>,
        x: &ArrayIn<'_>,
        width: usize,
        f: F,
    ) -> PyResult<(Vec<f64>, usize, bool)>
    where
        F: Fn(&PolynomialLaw, &[f64], &mut [f64]) -> pm_core::Result<()> + Send + Sync,
    {
        let n = self.inner.states();
        let (v, k, single) = points(x, n)?;
        let law = &self.inner;
        let out = py
            .detach(|| -> pm_core::Result<Vec<f64>> {
                let mut out = vec![0.0; k * width];
                for (xi, oi) in v.chunks_exact(n).zip(out.chunks_exact_mut(width)) {
                    f(law, xi, oi)?;
                }
                Ok(out)
            })
            .py_err()?;
        Ok((out, k, single))
    }

    fn scalar_map<'py, F>(
        &self,
        py: Python<'py>,
        x: &ArrayIn<'py>,
        f: F,
    ) -> PyResult<Bound<'py, PyAny>>
    where
        F: Fn(&PolynomialLaw, &[f64]) -> pm_core::Result<f64> + Send + Sync,
    {
        let (out, _, single) = self.map_points(py, x, 1, |law, xi, o| {
            o[0] = f(law, xi)?;
            Ok(())
        })?;
        if single {
            Ok(out[0].into_pyobject(py)?.into_any())
        } else {
            Ok(PyArray1::from_vec(py, out).into_any())
        }
    }
}

#[pymethods]
impl PyPolynomialLaw {
    /// The feedback `u(x)`: `x` of shape (n,) gives (m,), (k, n) gives (k, m).
    fn __call__<'py>(&self, py: Python<'py>, x: ArrayIn<'py>) -> PyResult<Bound<'py, PyAny>> {
        let m = self.inner.inputs();
        let (out, k, single) = self.map_points(py, &x, m, |law, xi, o| law.eval(xi, o))?;
        let a = PyArray1::from_vec(py, out);
        if single {
            Ok(a.into_any())
        } else {
            Ok(a.reshape([k, m])?.into_any())
        }
    }

    /// The value function `J(x)`: a float for one point, shape (k,) for (k, n).
    fn value<'py>(&self, py: Python<'py>, x: ArrayIn<'py>) -> PyResult<Bound<'py, PyAny>> {
        self.scalar_map(py, &x, |law, xi| law.value(xi))
    }

    /// The gradient `J_x(x)`: (n,) for one point, (k, n) for (k, n).
    fn gradient<'py>(&self, py: Python<'py>, x: ArrayIn<'py>) -> PyResult<Bound<'py, PyAny>> {
        let n = self.inner.states();
        let (out, k, single) = self.map_points(py, &x, n, |law, xi, o| law.gradient(xi, o))?;
        let a = PyArray1::from_vec(py, out);
        if single {
            Ok(a.into_any())
        } else {
            Ok(a.reshape([k, n])?.into_any())
        }
    }

    /// The HJB residual `J_x f - J_x g R^-1 g^T J_x^T / 2 + l` of the computed `J`.
    fn hjb_residual<'py>(&self, py: Python<'py>, x: ArrayIn<'py>) -> PyResult<Bound<'py, PyAny>> {
        self.scalar_map(py, &x, |law, xi| law.hjb_residual(xi))
    }

    /// Number of states n.
    #[getter]
    fn n_states(&self) -> usize {
        self.inner.states()
    }

    /// Number of inputs m.
    #[getter]
    fn n_inputs(&self) -> usize {
        self.inner.inputs()
    }

    /// Degree K of the feedback.
    #[getter]
    fn degree(&self) -> usize {
        self.inner.degree()
    }

    /// The LQR gain K (m, n) of the degree-1 part `u = -K x`.
    #[getter]
    fn gain<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let (m, n) = (self.inner.inputs(), self.inner.states());
        PyArray1::from_slice(py, self.inner.gain()).reshape([m, n])
    }

    /// The stabilising Riccati solution P (n, n): the quadratic part of J is `x^T P x / 2`.
    #[getter]
    fn riccati<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let n = self.inner.states();
        PyArray1::from_slice(py, self.inner.riccati()).reshape([n, n])
    }

    /// Exponents (M, n) of the feedback basis: degrees 1..=K, graded lexicographic.
    #[getter]
    fn exponents<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<i64>>> {
        exponent_array(py, self.inner.feedback_exponents(), self.inner.states())
    }

    /// Feedback coefficients (M, m): `u_j(x) = sum_i coefficients[i, j] x^exponents[i]`.
    #[getter]
    fn coefficients<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let m = self.inner.inputs();
        let c = self.inner.feedback_coefficients();
        PyArray1::from_slice(py, c).reshape([c.len() / m, m])
    }

    /// Exponents (M_J, n) of the value-function basis: degrees 2..=K+1, graded lexicographic.
    #[getter]
    fn value_exponents<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<i64>>> {
        exponent_array(py, self.inner.value_exponents(), self.inner.states())
    }

    /// Value-function coefficients (M_J,): `J(x) = sum_i value_coefficients[i] x^value_exponents[i]`.
    #[getter]
    fn value_coefficients<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, self.inner.value_coefficients())
    }

    fn __repr__(&self) -> String {
        format!(
            "PolynomialLaw(n_states={}, n_inputs={}, degree={})",
            self.inner.states(),
            self.inner.inputs(),
            self.inner.degree()
        )
    }
}

fn exponent_array<'py>(
    py: Python<'py>,
    exps: &[Exponents],
    n: usize,
) -> PyResult<Bound<'py, PyArray2<i64>>> {
    let flat: Vec<i64> = exps
        .iter()
        .flat_map(|e| e[..n].iter().map(|&a| a as i64))
        .collect();
    PyArray1::from_vec(py, flat).reshape([exps.len(), n])
}
