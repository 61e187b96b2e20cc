//! `pm_axis._core`: the thin pyo3 binding of pm_core. Conversions and error mapping only; every formula
//! lives in pm_core.

mod args;
mod config;
mod errors;
mod fault_matrix;
mod fmu;
mod identify;
mod io;
mod learning;
mod lukes;
mod nmpc;
mod plant;
mod record;
mod runner;
mod scenario_file;
mod schema;
mod sim;
mod sim_rig;
mod step_info;
mod supervisor;
mod trajectory;
mod udp;
mod value;

use pyo3::prelude::*;

/// The compiled core of pm-axis.
#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("LIVE_DEFAULT_ADDR", pm_record::live::DEFAULT_ADDR)?;
    m.add("LIVE_RATE_HZ", pm_record::live::LIVE_RATE_HZ)?;
    m.add_class::<plant::PyPlant>()?;
    m.add_function(wrap_pyfunction!(check_plant, m)?)?;
    m.add_function(wrap_pyfunction!(check_sensors, m)?)?;
    m.add_function(wrap_pyfunction!(lukes::scalar_law, m)?)?;
    m.add_function(wrap_pyfunction!(lukes::pressure_feedback_law, m)?)?;
    m.add_class::<sim::PyAxisController>()?;
    m.add_function(wrap_pyfunction!(sim::simulate, m)?)?;
    m.add_function(wrap_pyfunction!(record::metrics_of, m)?)?;
    m.add_function(wrap_pyfunction!(record::read_recording, m)?)?;
    m.add_function(wrap_pyfunction!(record::errors_of, m)?)?;
    m.add_function(wrap_pyfunction!(record::recording_topics, m)?)?;
    m.add_class::<nmpc::PyNmpc>()?;
    m.add_class::<step_info::PyNmpcStepInfo>()?;
    m.add_function(wrap_pyfunction!(nmpc::desired_pressures, m)?)?;
    m.add_function(wrap_pyfunction!(schema::schema, m)?)?;
    m.add_function(wrap_pyfunction!(schema::range_text, m)?)?;
    m.add_class::<sim::PyCancel>()?;
    m.add_function(wrap_pyfunction!(trajectory::sample_moves, m)?)?;
    m.add_function(wrap_pyfunction!(identify::model_presets, m)?)?;
    m.add_function(wrap_pyfunction!(identify::force_map_eval, m)?)?;
    m.add_function(wrap_pyfunction!(identify::volume_eval, m)?)?;
    m.add_function(wrap_pyfunction!(identify::friction_eval, m)?)?;
    m.add_function(wrap_pyfunction!(identify::hysteresis_eval, m)?)?;
    m.add_function(wrap_pyfunction!(identify::held_pressure_response, m)?)?;
    m.add_function(wrap_pyfunction!(lukes::lukes_solve, m)?)?;
    m.add_class::<lukes::PyPolynomialLaw>()?;
    m.add_class::<supervisor::PySupervisor>()?;
    m.add_function(wrap_pyfunction!(supervisor::supervisor_reasons, m)?)?;
    m.add_function(wrap_pyfunction!(fault_matrix::fault_matrix, m)?)?;
    m.add_function(wrap_pyfunction!(fault_matrix::fault_matrix_summary, m)?)?;
    m.add_function(wrap_pyfunction!(fault_matrix::fault_matrix_violations, m)?)?;
    m.add_function(wrap_pyfunction!(supervisor::supervisor_thresholds, m)?)?;
    m.add_class::<runner::PyRunner>()?;
    m.add_class::<io::PySimIo>()?;
    m.add_class::<io::PyCallbackIo>()?;
    m.add_class::<udp::PyUdpIo>()?;
    m.add_class::<udp::PyRigServer>()?;
    m.add_class::<udp::PyNativeIo>()?;
    m.add_function(wrap_pyfunction!(scenario_file::normalise_scenario, m)?)?;
    m.add_function(wrap_pyfunction!(scenario_file::scenario_toml, m)?)?;
    m.add_function(wrap_pyfunction!(scenario_file::with_learned_model, m)?)?;
    m.add_function(wrap_pyfunction!(scenario_file::scenario_file, m)?)?;
    m.add_function(wrap_pyfunction!(scenario_file::normalise_table, m)?)?;
    m.add_function(wrap_pyfunction!(scenario_file::check_value, m)?)?;
    m.add_function(wrap_pyfunction!(scenario_file::defaults, m)?)?;
    m.add_function(wrap_pyfunction!(scenario_file::normalise_trajectory, m)?)?;
    m.add_function(wrap_pyfunction!(scenario_file::resolve_trajectory, m)?)?;
    m.add_function(wrap_pyfunction!(scenario_file::trajectory_end, m)?)?;
    m.add_function(wrap_pyfunction!(scenario_file::with_base, m)?)?;
    m.add_function(wrap_pyfunction!(scenario_file::merge, m)?)?;
    m.add_function(wrap_pyfunction!(scenario_file::builtin_scenarios, m)?)?;
    m.add_function(wrap_pyfunction!(scenario_file::controller_presets, m)?)?;
    m.add_function(wrap_pyfunction!(scenario_file::trajectory_presets, m)?)?;
    m.add_function(wrap_pyfunction!(scenario_file::parse_toml, m)?)?;
    m.add_function(wrap_pyfunction!(scenario_file::read_toml, m)?)?;
    m.add_function(wrap_pyfunction!(scenario_file::check_pressures, m)?)?;
    m.add_class::<sim_rig::PySimRig>()?;
    m.add_function(wrap_pyfunction!(fmu::fmu_model_description, m)?)?;
    m.add_function(wrap_pyfunction!(fmu::fmu_variables, m)?)?;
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
