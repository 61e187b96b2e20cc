//! Python access to the identification kernels of `pm_core::identify`: the force map (4), volume map
//! (2), friction and the held-muscle pressure response (3), vectorised over numpy arrays, and the
//! model's preset values.

use crate::errors::{invalid, IntoPy};
use numpy::{PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2};
use pm_core::consts::{DL_MAX, GAS_CONSTANT, P_ATM, RHO0, T0};
use pm_core::identify;
use pm_core::model::Side;
use pm_core::params::{
    AxisModel, ForceMap, FrictionParams, HysteresisParams, PlantParams, ValveParams, VolumeMap,
};
use pm_core::poly::Cubic;
use pyo3::prelude::*;
use pyo3::types::PyDict;

fn cubic(c: [f64; 4]) -> Cubic {
    Cubic(c)
}

fn side_of(side: &str) -> PyResult<Side> {
    match side {
        "l" => Ok(Side::Left),
        "r" => Ok(Side::Right),
        _ => Err(invalid(format!(
            "side: must be \"l\" or \"r\", got {side:?}"
        ))),
    }
}

fn map_dict<'py>(py: Python<'py>, m: &ForceMap) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("fbar", m.fbar.0.to_vec())?;
    d.set_item("f", m.f.0.to_vec())?;
    Ok(d)
}

/// The model's preset values: force maps, the nominal volume map, gas constants, pressures and stroke.
#[pyfunction]
pub fn model_presets(py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
    let out = PyDict::new(py);
    let maps = PyDict::new(py);
    maps.set_item("datasheet", map_dict(py, &ForceMap::DATASHEET)?)?;
    maps.set_item("martens", map_dict(py, &ForceMap::MARTENS)?)?;
    out.set_item("force_maps", maps)?;
    let v = VolumeMap::NOMINAL;
    let vol = PyDict::new(py);
    vol.set_item("a", v.a.0.to_vec())?;
    vol.set_item("b0", v.b0)?;
    vol.set_item("b1", v.b1)?;
    out.set_item("volume_map", vol)?;
    out.set_item("polytropic_exponent", AxisModel::NOMINAL.n)?;
    out.set_item("temperature", T0)?;
    out.set_item("gas_constant", GAS_CONSTANT)?;
    out.set_item("atmospheric_pressure", P_ATM)?;
    out.set_item("rho0", RHO0)?;
    out.set_item("dl_max", DL_MAX)?;
    Ok(out)
}

/// Unclipped force (4) of the map `(fbar, f)` for muscle `side` ("l" or "r") at carriage positions `x`
/// (contraction by (1); for "l" the contraction itself) and absolute pressures `p`.
#[pyfunction]
pub fn force_map_eval<'py>(
    py: Python<'py>,
    fbar: [f64; 4],
    f: [f64; 4],
    side: &str,
    x: PyReadonlyArray1<'py, f64>,
    p: PyReadonlyArray1<'py, f64>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let map = ForceMap {
        fbar: cubic(fbar),
        f: cubic(f),
    };
    let (x, p) = (x.as_slice()?, p.as_slice()?);
    let mut out = vec![0.0; x.len()];
    identify::force_map_eval(&map, side_of(side)?, x, p, &mut out).py_err()?;
    Ok(PyArray1::from_vec(py, out))
}

/// Volume (2) `A(dl) (b0 + b1 p)` of muscle `side` at carriage positions `x` (as `force_map_eval`) and
/// absolute pressures `p`, m^3.
#[pyfunction]
pub fn volume_eval<'py>(
    py: Python<'py>,
    a: [f64; 4],
    b0: f64,
    b1: f64,
    side: &str,
    x: PyReadonlyArray1<'py, f64>,
    p: PyReadonlyArray1<'py, f64>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let vol = VolumeMap {
        a: cubic(a),
        b0,
        b1,
    };
    let (x, p) = (x.as_slice()?, p.as_slice()?);
    let mut out = vec![0.0; x.len()];
    identify::volume_eval(&vol, side_of(side)?, x, p, &mut out).py_err()?;
    Ok(PyArray1::from_vec(py, out))
}

/// Guideway friction force at velocities `v`, N.
#[pyfunction]
pub fn friction_eval<'py>(
    py: Python<'py>,
    coulomb: f64,
    static_force: f64,
    stribeck_velocity: f64,
    viscous: f64,
    v: PyReadonlyArray1<'py, f64>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let fr = FrictionParams {
        coulomb,
        static_force,
        stribeck_velocity,
        viscous,
    };
    let v = v.as_slice()?;
    let mut out = vec![0.0; v.len()];
    identify::friction_eval(&fr, v, &mut out).py_err()?;
    Ok(PyArray1::from_vec(py, out))
}

/// The hysteresis force F_H (N) of one muscle along the contraction path `dl` (m) at gauge pressures
/// `p_gauge` (Pa): the plant's Maxwell-slip model, relaxed at `dl[0]`.
#[pyfunction]
pub fn hysteresis_eval<'py>(
    py: Python<'py>,
    force: f64,
    deflection: f64,
    elements: usize,
    reference_pressure: f64,
    dl: PyReadonlyArray1<'py, f64>,
    p_gauge: PyReadonlyArray1<'py, f64>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let params = HysteresisParams {
        force,
        deflection,
        elements,
        reference_pressure,
    };
    let (dl, p) = (dl.as_slice()?.to_vec(), p_gauge.as_slice()?.to_vec());
    let out = py
        .detach(move || -> pm_core::Result<Vec<f64>> {
            let mut out = vec![0.0; dl.len()];
            identify::hysteresis_eval(params, &dl, &p, &mut out)?;
            Ok(out)
        })
        .py_err()?;
    Ok(PyArray1::from_vec(py, out))
}

/// Pressures `(p_l, p_r)` of both muscles with the carriage held at `x`, from `p0` with closed spools,
/// for the (N, 2) spool commands each held for `dt`: an (N + 1, 2) array (the plant's pressure model).
#[pyfunction]
#[allow(clippy::too_many_arguments)]
pub fn held_pressure_response<'py>(
    py: Python<'py>,
    a: [f64; 4],
    b0: f64,
    b1: f64,
    polytropic_exponent: f64,
    temperature: f64,
    sonic_conductance: f64,
    critical_ratio: f64,
    time_constant: f64,
    supply_pressure: f64,
    x: f64,
    dt: f64,
    commands: PyReadonlyArray2<'py, f64>,
    p0: [f64; 2],
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let view = commands.as_array();
    let shape = view.shape();
    if shape.len() != 2 || shape[1] != 2 {
        return Err(invalid(format!(
            "commands: must have shape (N, 2), got {shape:?}"
        )));
    }
    let cmds: Vec<[f64; 2]> = view.rows().into_iter().map(|r| [r[0], r[1]]).collect();
    let mut params = PlantParams::NOMINAL;
    params.axis.volume = VolumeMap {
        a: cubic(a),
        b0,
        b1,
    };
    params.axis.n = polytropic_exponent;
    params.axis.rt0 = GAS_CONSTANT * temperature;
    params.valve = ValveParams {
        sonic_conductance,
        critical_ratio,
        time_constant,
    };
    params.supply_pressure = supply_pressure;
    let out = py
        .detach(move || identify::held_pressure_response(&params, x, dt, &cmds, p0))
        .py_err()?;
    let n = out.len();
    let flat: Vec<f64> = out.into_iter().flatten().collect();
    PyArray1::from_vec(py, flat).reshape([n, 2])
}
