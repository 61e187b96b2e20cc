//! pm_core: the pure-Rust core of pm-axis.
//!
//! Implements the cascaded controller of Aschemann & Schindele, "Nonlinear model predictive control of a
//! linear axis based on pneumatic muscles": the muscle model (1)-(5), the ISO 6358 valve, the plant
//! simulator, Lukes' power-series pressure law (6)-(16), the NMPC (17)-(47), the disturbance observer
//! the closed loop and the real-time runner. SI units and absolute pressures in Pa everywhere in the public interface.

pub mod albrekht;
pub mod cancel;
pub mod cascade;
pub mod consts;
pub mod effects;
pub mod error;
pub mod faults;
pub mod flat;
pub mod histogram;
pub mod identify;
pub mod learning;
pub mod limits;
pub mod lukes;
pub mod metrics;
pub mod model;
pub mod nmpc;
pub mod observer;
pub mod params;
pub mod plant;
pub mod poly;
pub mod pressure;
pub mod range;
pub mod runner;
pub mod scenario;
pub mod scenario_file;
pub mod schema;
pub mod sensors;
pub mod sim_rig;
pub mod simulation;
pub mod supervisor;
pub mod trajectory;
pub mod value;
pub mod valve;

pub use error::{Error, Result};
