//! The fault matrix (`pm-axis faults`, docs/faults.md): every fault kind of `[[faults]]`, starting in the
//! middle of a move at peak speed (2.5 s, 0.42 m/s toward the 0.31 m end stop), run with the supervisor
//! on and off, and the rules a run with it on must keep. One definition, used by the Rust tests and,
//! through the binding, by `pm_axis.faults`.
//!
//! The rules: no non-finite command and commands within [-1, 1]; pressures within [p_atm, supply in
//! force] (a compressed closed muscle may rise to 1.1x that supply; while the supply is down, a muscle
//! above 1.1x the dropped supply only with the air it held at the drop, never more); no end-stop hit; the
//! outcome of the case's kind (the safe state within its deadline, for its reason, and at rest by the end
//! of the run; the level-1 fallback for an NMPC failure, which fails at every NMPC sample of its window);
//! recoverable and tolerated faults bring |e_x| back within 1.5 mm (the rig bound) within 1 s of the
//! fault's end.

pub use cases::{
    moves, scenario, Case, FaultSpec, Outcome, BIAS_DEADLINE, CASES, DURATION, ERROR_BOUND_MM,
    FAULT_START, NMPC_WINDOW, REST_SPEED,
};
pub use rules::{pressure_violation, summarise, violations, Rest, Run, Summary};

mod cases;
mod rules;
