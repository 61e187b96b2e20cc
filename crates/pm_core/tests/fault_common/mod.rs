//! The fault matrix of the core (`pm_core::simulation::fault_matrix`: its cases, moves and rules) on the
//! rig plant without loop effects, shared by `fault_matrix.rs` (the paper's controller, with the
//! supervisor on and off) and `learning_closed_loop.rs` (the same cases with online learning on).
#![allow(dead_code, clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use pm_core::cascade::CascadeConfig;
use pm_core::faults::Fault;
use pm_core::params::{LoopEffects, PlantParams, SensorParams};
use pm_core::scenario::SimConfig;
use pm_core::simulation::fault_matrix::{self, summarise, violations, Case, Run, Summary};
use pm_core::simulation::{simulate, SimOutput};
use pm_core::supervisor::SupervisorConfig;
use pm_core::trajectory::Reference;

/// Inner sample time, s.
pub const DT: f64 = 1e-3;

/// The matrix's moves on the inner grid.
pub fn reference() -> Reference {
    Reference::from_moves(fault_matrix::moves().unwrap(), DT).unwrap()
}

/// The base of the matrix's runs here: the rig plant with its sensor noise and no loop effects, the
/// controller `controller`.
pub fn base(controller: CascadeConfig) -> SimConfig {
    SimConfig {
        effects: LoopEffects::NONE,
        plant: PlantParams::RIG,
        sensors: SensorParams {
            position_noise: 2e-6,
            velocity_noise: 1e-3,
            pressure_noise: 500.0,
            seed: 0,
        },
        controller,
        duration: fault_matrix::DURATION,
        record_interval: DT,
        supervisor: SupervisorConfig::default(),
        faults: Vec::new(),
    }
}

/// The run of `faults` on the base, the supervisor on or off.
pub fn sim_config(faults: Vec<Fault>, supervisor: bool, controller: CascadeConfig) -> SimConfig {
    let mut cfg = base(controller);
    cfg.faults = faults;
    cfg.supervisor.enabled = supervisor;
    cfg
}

/// Case `c` on the base, the supervisor on or off: its scenario and its run.
pub fn run(c: &Case, supervisor: bool, controller: CascadeConfig) -> (SimConfig, SimOutput) {
    let cfg = fault_matrix::scenario(&base(controller), c, supervisor).unwrap();
    let out = simulate(&cfg, reference()).unwrap();
    (cfg, out)
}

/// The figures of the run `on` (the supervisor on) of case `c` and what they break of its rules, each
/// message prefixed with the case's name.
pub fn check(c: &Case, cfg: &SimConfig, on: &SimOutput) -> (Summary, Vec<String>) {
    let s = summarise(c, &Run::of(on, cfg));
    let broken = violations(c, &s, cfg.controller.nmpc.sample_time)
        .into_iter()
        .map(|v| format!("{}: {v}", c.name))
        .collect();
    (s, broken)
}
