//! FMI 3.0 co-simulation FMUs of pm-axis (docs/fmu.md): the controller of a scenario (the cascade, with
//! the supervisor when `[supervisor] enabled`) and its simulated rig (the truth plant, the measuring
//! chain and sensors, the faults), as one Python-free shared library (`libpm_axis_fmu.so`) that
//! `pm_axis.fmu.export` packs into an FMU as `binaries/x86_64-linux/<modelIdentifier>.so`, beside the
//! scenario (`resources/scenario.toml`) and the model description this crate writes (`describe`).
//!
//! The export is written over the standard's own `fmi3Functions.h` declarations (`fmi3`, `api`): all 75
//! functions, the unsupported ones answering `fmi3Error` with a log message; no panic crosses the ABI;
//! `fmi3DoStep` allocates nothing. A master in Gauss-Seidel order (the controller first, then the rig)
//! at the inner sample time runs the loop of `pm_core::simulation::simulate` step for step (`model`).
#![allow(unsafe_code)] // The FMI C ABI: raw pointers from the importer; every unsafe block states why it is sound.

#[cfg(feature = "export")]
pub mod api;
pub mod describe;
pub mod fmi3;
pub mod instance;
pub mod model;
pub mod variables;

pub use describe::{model_description, token, VERSION};
pub use variables::Kind;
