//! Python access to the outer loop (`pm_axis._core.Nmpc`, paper (17)-(45)) and the vectorised flat
//! inverse model (47) (`pm_axis._core.desired_pressures`). Conversions and error mapping only.

use crate::args::{
    arg_f64, arg_int, arg_str, array_arg, flat, horizon_vec, non_negative_int, pair, pair_arg,
    pair_fast, ArrayIn,
};
use crate::config::penalty_of;
use crate::errors::{invalid, IntoPy};
use crate::step_info::PyNmpcStepInfo;
use numpy::{PyArray1, PyArray2, PyArrayMethods, PyUntypedArrayMethods};
use pm_core::flat::desired_pressures_into;
use pm_core::nmpc::{Discretisation, Initialisation, Nmpc, NmpcConfig};
use pm_core::params::AxisModel;
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// `controller.intermediate_points`: a list of whole numbers >= 0.
fn points_arg(v: &Bound<'_, PyAny>) -> PyResult<Vec<usize>> {
    v.extract::<Vec<i64>>()
        .map_err(|_| invalid("controller.intermediate_points: must be a list of integers"))?
        .into_iter()
        .map(|i| non_negative_int(i, "controller.intermediate_points"))
        .collect()
}

/// `controller.pressure_limits`: two numbers.
fn limits_arg(v: &Bound<'_, PyAny>) -> PyResult<[f64; 2]> {
    v.extract::<Vec<f64>>()
        .ok()
        .and_then(|l| <[f64; 2]>::try_from(l.as_slice()).ok())
        .ok_or_else(|| {
            invalid("controller.pressure_limits: must be [p_min, p_max] (two numbers, Pa)")
        })
}

/// The NMPC of `cfg` on the datasheet model, or on `model` (a `[controller.model]` table, normalised by
/// the schema; its mass replaces `cfg.model_mass`).
fn nmpc_on(cfg: NmpcConfig, model: Option<&Bound<'_, PyAny>>) -> PyResult<Nmpc> {
    let Some(m) = model else {
        return Nmpc::new(cfg).py_err();
    };
    let m = m
        .cast::<PyDict>()
        .map_err(|_| invalid("model: must be a table of [controller.model] keys"))?;
    let table = m
        .py()
        .import("pm_axis.schema")?
        .getattr("normalise_table")?
        .call1((m, "controller.model"))?
        .cast_into::<PyDict>()?;
    let model = crate::config::controller_model(&table)?;
    Nmpc::with_model(
        NmpcConfig {
            model_mass: model.axis.mass,
            ..cfg
        },
        model.axis,
    )
    .py_err()
}

/// The NMPC of the carriage position and mean pressure on the datasheet model.
#[pyclass(name = "Nmpc", module = "pm_axis._core")]
pub struct PyNmpc {
    inner: Nmpc,
    targets: Vec<[f64; 2]>,
}

impl PyNmpc {
    /// `x_target` into `self.targets`: one `(x, v)` pair when there is one error point (fast path for a
    /// tuple), else an array-like of shape (points, 2).
    fn read_targets(&mut self, x_target: &Bound<'_, PyAny>) -> PyResult<()> {
        let points = self.inner.error_points();
        if points == 1 {
            if let Some(p) = pair_fast(x_target) {
                self.targets[0] = p;
                return Ok(());
            }
        }
        let arr = array_arg(x_target, "x_target")?;
        let t = flat(&arr);
        let shape_ok = match arr.ndim() {
            1 => points == 1 && t.len() == 2,
            2 => arr.shape() == [points, 2],
            _ => false,
        };
        if !shape_ok {
            return Err(invalid(format!(
                "x_target: must have shape ({points}, 2){}, got {:?}",
                if points == 1 { " or (2,)" } else { "" },
                arr.shape()
            )));
        }
        for (dst, src) in self.targets.iter_mut().zip(t.chunks_exact(2)) {
            *dst = [src[0], src[1]];
        }
        Ok(())
    }
}

#[pymethods]
impl PyNmpc {
    /// Keywords as the `[controller]` keys of a scenario; `model` is a `[controller.model]` table (the
    /// datasheet model when None; its mass replaces `model_mass`).
    #[new]
    #[pyo3(signature = (
        *,
        horizon = None,
        sample_time = None,
        discretisation = None,
        iterations = None,
        mu_relative = None,
        armijo = None,
        pressure_limits = None,
        constraint_penalty = None,
        intermediate_points = None,
        mean_pressure_weight = None,
        initialisation = None,
        model_mass = None,
        mu_min = None,
        model = None
    ))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        horizon: Option<&Bound<'_, PyAny>>,
        sample_time: Option<&Bound<'_, PyAny>>,
        discretisation: Option<&Bound<'_, PyAny>>,
        iterations: Option<&Bound<'_, PyAny>>,
        mu_relative: Option<&Bound<'_, PyAny>>,
        armijo: Option<&Bound<'_, PyAny>>,
        pressure_limits: Option<&Bound<'_, PyAny>>,
        constraint_penalty: Option<&Bound<'_, PyAny>>,
        intermediate_points: Option<&Bound<'_, PyAny>>,
        mean_pressure_weight: Option<&Bound<'_, PyAny>>,
        initialisation: Option<&Bound<'_, PyAny>>,
        model_mass: Option<&Bound<'_, PyAny>>,
        mu_min: Option<&Bound<'_, PyAny>>,
        model: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        // Every keyword is optional: a missing one takes the core's default; a wrong type is
        // `InvalidInput` naming the key (never pyo3's TypeError).
        let d = NmpcConfig::default();
        let discretisation = match discretisation {
            None => d.discretisation,
            Some(v) => {
                Discretisation::from_name(&arg_str(v, "controller.discretisation")?).py_err()?
            }
        };
        let initialisation = match initialisation {
            None => d.initialisation,
            Some(v) => {
                Initialisation::from_name(&arg_str(v, "controller.initialisation")?).py_err()?
            }
        };
        let constraint_penalty = match constraint_penalty {
            None => None,
            Some(v) => penalty_of(v)?,
        };
        let intermediate_points = match intermediate_points {
            None => d.intermediate_points.clone(),
            Some(v) => points_arg(v)?,
        };
        let pressure_limits = match pressure_limits {
            None => d.pressure_limits,
            Some(v) => limits_arg(v)?,
        };
        let cfg = NmpcConfig {
            horizon: arg_int(horizon, "controller.horizon", d.horizon)?,
            sample_time: arg_f64(sample_time, "controller.sample_time", d.sample_time)?,
            discretisation,
            iterations: arg_int(iterations, "controller.iterations", d.iterations)?,
            mu_relative: arg_f64(mu_relative, "controller.mu_relative", d.mu_relative)?,
            mu_min: arg_f64(mu_min, "mu_min", d.mu_min)?,
            armijo: match armijo {
                None => d.armijo,
                Some(v) => v
                    .extract::<bool>()
                    .map_err(|_| invalid("controller.armijo: must be true or false"))?,
            },
            pressure_limits,
            constraint_penalty,
            intermediate_points,
            mean_pressure_weight: arg_f64(
                mean_pressure_weight,
                "controller.mean_pressure_weight",
                d.mean_pressure_weight,
            )?,
            initialisation,
            model_mass: arg_f64(model_mass, "model_mass", d.model_mass)?,
        };
        let inner = nmpc_on(cfg, model)?;
        let targets = vec![[0.0; 2]; inner.error_points()];
        Ok(PyNmpc { inner, targets })
    }

    /// Horizon M.
    #[getter]
    fn horizon(&self) -> usize {
        self.inner.horizon()
    }

    /// Rows of the Jacobian / error vector.
    #[getter]
    fn rows(&self) -> usize {
        self.inner.rows()
    }

    /// Error points per step (intermediate points plus M): the rows of `x_target`.
    #[getter]
    fn error_points(&self) -> usize {
        self.inner.error_points()
    }

    /// The settings as a dict of `[controller]` keys.
    fn config<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let c = self.inner.config();
        let d = PyDict::new(py);
        d.set_item("horizon", c.horizon)?;
        d.set_item("sample_time", c.sample_time)?;
        d.set_item(
            "discretisation",
            match c.discretisation {
                Discretisation::Euler => "euler",
                Discretisation::Heun => "heun",
            },
        )?;
        d.set_item("iterations", c.iterations)?;
        d.set_item("mu_relative", c.mu_relative)?;
        d.set_item("mu_min", c.mu_min)?;
        d.set_item("armijo", c.armijo)?;
        d.set_item(
            "pressure_limits",
            (c.pressure_limits[0], c.pressure_limits[1]),
        )?;
        d.set_item("constraint_penalty", c.constraint_penalty)?;
        d.set_item("intermediate_points", c.intermediate_points.clone())?;
        d.set_item("mean_pressure_weight", c.mean_pressure_weight)?;
        d.set_item(
            "initialisation",
            match c.initialisation {
                Initialisation::Shift => "shift",
                Initialisation::InverseModel => "inverse_model",
            },
        )?;
        d.set_item("model_mass", c.model_mass)?;
        Ok(d)
    }

    /// The horizon the next step starts from, shape (2M,).
    #[getter]
    fn u<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, self.inner.horizon_inputs())
    }

    /// Predicted state `phi_M(x0, u)` (19), shape (2,).
    #[pyo3(signature = (x0, u, f_hat = 0.0))]
    fn predict<'py>(
        &self,
        py: Python<'py>,
        x0: ArrayIn<'py>,
        u: ArrayIn<'py>,
        f_hat: f64,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let x0 = pair(&x0, "x0")?;
        let u = horizon_vec(&u, "u", 2 * self.inner.horizon())?;
        let x = self.inner.predict(x0, &u, f_hat).py_err()?;
        Ok(PyArray1::from_slice(py, &x))
    }

    /// Jacobian (37) of all error rows, shape (rows, 2M).
    #[pyo3(signature = (x0, u, f_hat = 0.0))]
    fn jacobian<'py>(
        &mut self,
        py: Python<'py>,
        x0: ArrayIn<'py>,
        u: ArrayIn<'py>,
        f_hat: f64,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let n2 = 2 * self.inner.horizon();
        let x0 = pair(&x0, "x0")?;
        let u = horizon_vec(&u, "u", n2)?;
        let rows = self.inner.rows();
        let mut out = vec![0.0; rows * n2];
        self.inner.jacobian(x0, &u, f_hat, &mut out).py_err()?;
        PyArray1::from_vec(py, out).reshape([rows, n2])
    }

    /// Sets the horizon, shape (2M,) (e.g. the inverse model (47) at start-up).
    fn reset(&mut self, u: &Bound<'_, PyAny>) -> PyResult<()> {
        let u = horizon_vec(&array_arg(u, "u")?, "u", 2 * self.inner.horizon())?;
        self.inner.reset(&u).py_err()
    }

    /// One sample: returns the applied `(p_l, p_r)` (33) as a tuple and the diagnostics as an
    /// `NmpcStepInfo`. Pairs are fastest as tuples of floats.
    #[pyo3(signature = (x0, x_target, u_append, f_hat = 0.0, u_init = None))]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        x0: &Bound<'py, PyAny>,
        x_target: &Bound<'py, PyAny>,
        u_append: &Bound<'py, PyAny>,
        f_hat: f64,
        u_init: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<((f64, f64), Bound<'py, PyNmpcStepInfo>)> {
        let x0 = pair_arg(x0, "x0")?;
        self.read_targets(x_target)?;
        let u_append = pair_arg(u_append, "u_append")?;
        let info = match u_init {
            None => self.inner.step(x0, &self.targets, u_append, f_hat, None),
            Some(obj) => {
                let n2 = 2 * self.inner.horizon();
                // A contiguous float64 vector is read in place; anything else is converted.
                let fast = obj
                    .cast::<PyArray1<f64>>()
                    .ok()
                    .and_then(|a| a.try_readonly().ok());
                match fast.as_ref().and_then(|r| r.as_slice().ok()) {
                    Some(ui) if ui.len() == n2 => {
                        self.inner
                            .step(x0, &self.targets, u_append, f_hat, Some(ui))
                    }
                    _ => {
                        let ui = horizon_vec(&array_arg(obj, "u_init")?, "u_init", n2)?;
                        self.inner
                            .step(x0, &self.targets, u_append, f_hat, Some(&ui))
                    }
                }
            }
        }
        .py_err()?;
        let out = PyNmpcStepInfo {
            info,
            u_improved: self.inner.improved().to_vec(),
        };
        Ok(((info.u_apply[0], info.u_apply[1]), Bound::new(py, out)?))
    }

    /// Wall-clock seconds per `step` measured inside Rust (no Python overhead): `repeats` samples with
    /// the same inputs, each from the same initial vector (`u_init` if given, else the horizon, restored
    /// before each step); returns the median over 11 batches of the mean time per step. The controller's horizon is left as it was. For benchmark scripts only.
    #[pyo3(signature = (x0, x_target, u_append, f_hat = 0.0, u_init = None, repeats = 10_000))]
    #[allow(clippy::too_many_arguments)]
    fn benchmark_step(
        &mut self,
        x0: ArrayIn<'_>,
        x_target: ArrayIn<'_>,
        u_append: ArrayIn<'_>,
        f_hat: f64,
        u_init: Option<ArrayIn<'_>>,
        repeats: usize,
    ) -> PyResult<f64> {
        let n2 = 2 * self.inner.horizon();
        let points = self.inner.error_points();
        let x0 = pair(&x0, "x0")?;
        let t = flat(&x_target);
        if t.len() != 2 * points {
            return Err(invalid(format!("x_target: must have {points} rows of 2")));
        }
        let targets: Vec<[f64; 2]> = t.chunks_exact(2).map(|c| [c[0], c[1]]).collect();
        let u_append = pair(&u_append, "u_append")?;
        let u_init = match &u_init {
            Some(a) => Some(horizon_vec(a, "u_init", n2)?),
            None => None,
        };
        let saved = self.inner.horizon_inputs().to_vec();
        // The first step surfaces any error (and leaves the horizon unchanged if there is one).
        self.inner
            .step(x0, &targets, u_append, f_hat, u_init.as_deref())
            .py_err()?;
        let batch = (repeats / 11).max(1);
        let mut times = Vec::with_capacity(11);
        for _ in 0..11 {
            let start = std::time::Instant::now();
            for _ in 0..batch {
                if u_init.is_none() {
                    self.inner.reset(&saved).py_err()?;
                }
                let r = self
                    .inner
                    .step(x0, &targets, u_append, f_hat, u_init.as_deref());
                std::hint::black_box(r).py_err()?;
            }
            times.push(start.elapsed().as_secs_f64() / batch as f64);
        }
        self.inner.reset(&saved).py_err()?;
        times.sort_by(f64::total_cmp);
        Ok(times[5])
    }
}

/// The flat inverse model (47) with `m a + F_U_hat`, vectorised: `x`, `a`, `p_mean`, `f_hat` are arrays of
/// one length N or scalars (broadcast); returns `(N, 2)` desired pressures `(p_l, p_r)` in Pa.
#[pyfunction]
#[pyo3(signature = (x, a, p_mean, f_hat = None, model_mass = 30.0))]
pub fn desired_pressures<'py>(
    py: Python<'py>,
    x: ArrayIn<'py>,
    a: ArrayIn<'py>,
    p_mean: ArrayIn<'py>,
    f_hat: Option<ArrayIn<'py>>,
    model_mass: f64,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let model = AxisModel::nominal_with_mass(model_mass)
        .map_err(|_| invalid(format!("model_mass: must be > 0 (got {model_mass})")))?;
    let mut cols = [
        flat(&x),
        flat(&a),
        flat(&p_mean),
        f_hat.as_ref().map_or(vec![0.0], flat),
    ];
    let names = ["x", "a", "p_mean", "f_hat"];
    let n = cols.iter().map(Vec::len).max().unwrap_or(0);
    for (c, name) in cols.iter().zip(names) {
        if c.len() != n && c.len() != 1 {
            return Err(invalid(format!(
                "{name}: must be a scalar or have length {n}, got {}",
                c.len()
            )));
        }
    }
    if cols[0].len() == 1 && n > 1 {
        cols[0] = vec![cols[0][0]; n];
    }
    let [xs, as_, ps, fs] = cols;
    let out = py
        .detach(move || -> pm_core::Result<Vec<f64>> {
            let mut out = vec![0.0; 2 * xs.len()];
            desired_pressures_into(&model, &xs, &as_, &ps, &fs, &mut out)?;
            Ok(out)
        })
        .py_err()?;
    PyArray1::from_vec(py, out).reshape([n, 2])
}
