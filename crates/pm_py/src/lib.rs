//! `pm_axis._core`: the thin pyo3 binding of pm_core. Conversions and error mapping only; every formula
//! lives in pm_core.

mod config;
mod errors;
mod lukes;
mod nmpc;
mod plant;
mod sim;
mod trajectory;

use pyo3::prelude::*;

/// The compiled core of pm-axis.
#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_class::<plant::PyPlant>()?;
    m.add_function(wrap_pyfunction!(check_plant, m)?)?;
    m.add_function(wrap_pyfunction!(check_sensors, m)?)?;
    m.add_function(wrap_pyfunction!(lukes::scalar_law, m)?)?;
    m.add_function(wrap_pyfunction!(lukes::pressure_feedback_law, m)?)?;
    m.add_class::<sim::PyAxisController>()?;
    m.add_function(wrap_pyfunction!(sim::simulate, m)?)?;
    m.add_function(wrap_pyfunction!(sim::check_controller, m)?)?;
    m.add_class::<nmpc::PyNmpc>()?;
    m.add_function(wrap_pyfunction!(nmpc::desired_pressures, m)?)?;
    m.add_function(wrap_pyfunction!(config::defaults, m)?)?;
    m.add_function(wrap_pyfunction!(trajectory::sample_moves, m)?)?;
    m.add_function(wrap_pyfunction!(lukes::lukes_solve, m)?)?;
    m.add_class::<lukes::PyPolynomialLaw>()?;
    // Further modules register here, one line each.
    Ok(())
}

/// Validates a normalised `[plant]` table (raises `InvalidInput` naming the key).
#[pyfunction]
fn check_plant(config: &Bound<'_, pyo3::types::PyDict>) -> PyResult<()> {
    config::plant_params(config).map(|_| ())
}

/// Validates a normalised `[sensors]` table (raises `InvalidInput` naming the key).
#[pyfunction]
fn check_sensors(config: &Bound<'_, pyo3::types::PyDict>) -> PyResult<()> {
    config::sensor_params(config).map(|_| ())
}
