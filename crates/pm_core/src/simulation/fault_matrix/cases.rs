//! The fault matrix's cases, moves and scenario (the module doc of `fault_matrix` gives the rules).

use crate::error::Result;
use crate::faults::Fault;
use crate::scenario::SimConfig;
use crate::supervisor::Reason;
use crate::trajectory::{Move, Moves};

/// The fault's start, s: the middle of the move 0.06 -> 0.25 m.
pub const FAULT_START: f64 = 2.5;
/// Length of each run, s.
pub const DURATION: f64 = 5.5;
/// How long the `nmpc_failure` case makes the NMPC fail, s.
pub const NMPC_WINDOW: f64 = 0.2;
/// The deadline of the 30 mm position bias, s from its start (caught by the tracking error at once).
pub const BIAS_DEADLINE: f64 = 0.05;
/// At rest: the true speed stays below this from then to the end of the run, m/s.
pub const REST_SPEED: f64 = 5e-3;
/// The bound on |e_x| 1 s after a recoverable fault's end, mm (the rig bound).
pub const ERROR_BOUND_MM: f64 = 1.5;
/// The supervisor's default hold time, s (the short and long sensor faults are 0.5 and 5 of it).
const HOLD: f64 = crate::supervisor::DEFAULT_HOLD_TIME;

/// What a case must do.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Outcome {
    /// Level 2, then back to 0, no safe state.
    Recovers,
    /// No safe state.
    Tolerated,
    /// Level 1 (the NMPC's fallback), then back to 0, no safe state.
    Fallback,
    /// The safe state within this long of the fault's start, s, for this reason.
    Safe(f64, Reason),
}

impl Outcome {
    /// `recovers`, `tolerated`, `fallback` or `safe`.
    pub fn name(self) -> &'static str {
        match self {
            Outcome::Recovers => "recovers",
            Outcome::Tolerated => "tolerated",
            Outcome::Fallback => "fallback",
            Outcome::Safe(..) => "safe",
        }
    }
}

/// One fault as its scenario keys give it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FaultSpec {
    /// `kind`.
    pub kind: &'static str,
    /// `channel` (None for the kinds without one).
    pub channel: Option<&'static str>,
    /// `start`, s.
    pub start: f64,
    /// `end`, s.
    pub end: f64,
    /// `value`.
    pub value: f64,
}

/// One case of the matrix.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Case {
    /// Its name.
    pub name: &'static str,
    /// The fault.
    pub fault: FaultSpec,
    /// What must happen.
    pub outcome: Outcome,
}

impl Case {
    /// The case's fault, checked.
    pub fn fault(&self) -> Result<Fault> {
        let f = &self.fault;
        Fault::new(f.kind, f.channel, f.start, f.end, f.value)
    }
}

const fn case(
    name: &'static str,
    kind: &'static str,
    channel: Option<&'static str>,
    end: f64,
    value: f64,
    outcome: Outcome,
) -> Case {
    Case {
        name,
        fault: FaultSpec {
            kind,
            channel,
            start: FAULT_START,
            end,
            value,
        },
        outcome,
    }
}

const T0: f64 = FAULT_START;
const SHORT: f64 = T0 + 0.5 * HOLD;
const LONG: f64 = T0 + 5.0 * HOLD;
const WINDOW: f64 = T0 + 1.0;
const LATE: f64 = HOLD + 0.05;
const X: Option<&str> = Some("x");
const PL: Option<&str> = Some("p_l");
const PR: Option<&str> = Some("p_r");
const L: Option<&str> = Some("l");
use Outcome::{Fallback, Recovers, Safe, Tolerated};
use Reason::{FaultTimeout, TrackingError, Watchdog};

/// The matrix: each kind at the magnitudes that show its outcomes.
#[rustfmt::skip]
pub const CASES: [Case; 24] = [
    case("sensor_dropout x, 50 ms", "sensor_dropout", X, SHORT, 0.0, Recovers),
    case("sensor_dropout x, 0.5 s", "sensor_dropout", X, LONG, 0.0, Safe(LATE, FaultTimeout)),
    case("sensor_dropout p_l, 50 ms", "sensor_dropout", PL, SHORT, 0.0, Recovers),
    case("sensor_dropout p_l, 0.5 s", "sensor_dropout", PL, LONG, 0.0, Safe(LATE, FaultTimeout)),
    case("sensor_stuck x, 50 ms", "sensor_stuck", X, SHORT, 0.0, Recovers),
    case("sensor_stuck x, 0.5 s", "sensor_stuck", X, LONG, 0.0, Safe(LATE, FaultTimeout)),
    case("sensor_stuck p_r, 0.5 s", "sensor_stuck", PR, LONG, 0.0, Safe(LATE, FaultTimeout)),
    case("sensor_spike x, 10 mm", "sensor_spike", X, T0, 0.01, Recovers),
    case("sensor_spike p_l, 1.5 bar", "sensor_spike", PL, T0, 1.5e5, Recovers),
    case("sensor_bias x, 0.5 mm", "sensor_bias", X, WINDOW, 5e-4, Tolerated),
    case("sensor_bias x, 30 mm", "sensor_bias", X, WINDOW, 0.03, Safe(BIAS_DEADLINE, TrackingError)),
    case("sensor_bias v, 0.02 m/s", "sensor_bias", Some("v"), WINDOW, 0.02, Tolerated),
    case("sensor_bias p_l, +0.2 bar", "sensor_bias", PL, WINDOW, 0.2e5, Tolerated),
    case("sensor_bias p_l, +0.5 bar", "sensor_bias", PL, WINDOW, 0.5e5, Recovers),
    case("sensor_bias p_r, -0.5 bar", "sensor_bias", PR, WINDOW, -0.5e5, Recovers),
    case("sensor_delay x, 2 ms", "sensor_delay", X, WINDOW, 2e-3, Tolerated),
    case("supply_drop to 6 bar", "supply_drop", None, WINDOW, 6e5, Tolerated),
    case("supply_drop to 2.5 bar", "supply_drop", None, WINDOW, 2.5e5, Safe(1.0, TrackingError)),
    case("valve_stuck l at 0.5", "valve_stuck", L, WINDOW, 0.5, Safe(1.0, TrackingError)),
    case("leak l, 2e-9 m^3/(s Pa)", "leak", L, WINDOW, 2e-9, Tolerated),
    case("leak l, 5e-8 m^3/(s Pa)", "leak", L, WINDOW, 5e-8, Safe(1.0, TrackingError)),
    case("payload +10 kg", "payload", None, WINDOW, 10.0, Tolerated),
    case("nmpc_failure, 0.2 s", "nmpc_failure", None, T0 + NMPC_WINDOW, 0.0, Fallback),
    case("overrun 3 ms", "overrun", None, WINDOW, 3e-3, Safe(0.05, Watchdog)),
];

/// The matrix's moves: 0.155 -> 0.06 -> 0.25 -> 0.155 m at a mean pressure of 4 bar.
pub fn moves() -> Result<Moves> {
    Moves::new(
        0.155,
        4e5,
        vec![
            Move::position(0.5, 1.0, 0.06),
            Move::position(2.0, 1.0, 0.25),
            Move::position(3.5, 1.0, 0.155),
        ],
    )
}

/// The run of `case` on `base` (the rig): its fault, the matrix's duration, every inner sample recorded,
/// the supervisor on or off.
pub fn scenario(base: &SimConfig, case: &Case, supervisor: bool) -> Result<SimConfig> {
    let mut cfg = base.clone();
    cfg.faults = vec![case.fault()?];
    cfg.duration = DURATION;
    cfg.record_interval = cfg.controller.inner_sample_time;
    cfg.supervisor.enabled = supervisor;
    Ok(cfg)
}
