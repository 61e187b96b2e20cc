//! The fault matrix's cases and rules (included with `mod`), shared by `fault_matrix.rs` (the paper's
//! controller, with the supervisor on and off) and `learning.rs` (the same cases with online learning
//! on): every fault kind, starting in the middle of a move at peak speed, on the rig plant. With the
//! supervisor on, in every case: no non-finite command, commands within [-1, 1], pressures within
//! [p_atm, supply in force] (a compressed closed muscle up to 1.1x that supply; while the supply is down,
//! no muscle above 1.1x the dropped supply unless it held more air at the drop, and then never above what
//! it held), no end-stop hit, and the outcome of the fault's kind: the safe state within its deadline and
//! for its reason, the level-1 fallback for an NMPC failure; recoverable faults return within 1.5 mm of
//! the reference within 1 s of the fault's end.
#![allow(dead_code, clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use pm_core::cascade::CascadeConfig;
use pm_core::consts::{P_ATM, P_SUP};
use pm_core::faults::Fault;
use pm_core::params::PlantParams;
use pm_core::params::SensorParams;
use pm_core::scenario::SimConfig;
use pm_core::simulation::SimOutput;
use pm_core::supervisor::{Reason, SupervisorConfig};
use pm_core::trajectory::Reference;
use pm_core::trajectory::{Move, Moves};

/// Inner sample time, s.
pub const DT: f64 = 1e-3;
/// The fault's start: the middle of the move 0.06 -> 0.25 m (peak speed 0.42 m/s toward the 0.31 m end).
pub const T0: f64 = 2.5;
/// Length of each run, s.
pub const DURATION: f64 = 5.5;
/// How long the `nmpc_failure` case makes the NMPC fail, s.
pub const NMPC_WINDOW: f64 = 0.2;
/// The deadline of the 30 mm position bias, s from its start (the same in `python/pm_axis/faults.py`).
pub const BIAS_DEADLINE: f64 = 0.05;

/// The moves of the matrix: 0.155 -> 0.06 -> 0.25 -> 0.155 m.
pub fn reference() -> Reference {
    let moves = Moves::new(
        0.155,
        4e5,
        vec![
            Move::position(0.5, 1.0, 0.06),
            Move::position(2.0, 1.0, 0.25),
            Move::position(3.5, 1.0, 0.155),
        ],
    )
    .unwrap();
    Reference::from_moves(moves, DT).unwrap()
}

/// The run of the matrix: the rig plant with its sensor noise, the controller `controller`, the
/// supervisor on or off, the faults `faults`, every inner sample recorded.
pub fn sim_config(faults: Vec<Fault>, supervisor: bool, controller: CascadeConfig) -> SimConfig {
    SimConfig {
        effects: pm_core::params::LoopEffects::NONE,
        plant: PlantParams::RIG,
        sensors: SensorParams {
            position_noise: 2e-6,
            velocity_noise: 1e-3,
            pressure_noise: 500.0,
            seed: 0,
        },
        controller,
        duration: DURATION,
        record_interval: DT,
        supervisor: SupervisorConfig {
            enabled: supervisor,
            ..SupervisorConfig::default()
        },
        faults,
    }
}

/// What a case must do.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Outcome {
    /// Level 2 (or 1), then back to 0, no safe state.
    Recovers,
    /// Tolerated: no safe state.
    Tolerated,
    /// Level 1 (the NMPC's fallback, counted once per failed step), then back to 0, no safe state.
    Fallback,
    /// The safe state within this long of the fault's start, s, for this reason.
    Safe(f64, Reason),
}

/// One case of the matrix.
pub struct Case {
    /// Its name.
    pub name: &'static str,
    /// The fault.
    pub fault: Fault,
    /// What must happen.
    pub outcome: Outcome,
}

fn f(kind: &str, ch: Option<&str>, start: f64, end: f64, value: f64) -> Fault {
    Fault::new(kind, ch, start, end, value).unwrap()
}

/// Every case.
pub fn cases() -> Vec<Case> {
    let hold = SupervisorConfig::default().hold_time;
    let late = hold + 0.05;
    let short = T0 + 0.5 * hold;
    let long = T0 + 5.0 * hold;
    let window = T0 + 1.0;
    vec![
        Case {
            name: "dropout x short",
            fault: f("sensor_dropout", Some("x"), T0, short, 0.0),
            outcome: Outcome::Recovers,
        },
        Case {
            name: "dropout x long",
            fault: f("sensor_dropout", Some("x"), T0, long, 0.0),
            outcome: Outcome::Safe(late, Reason::FaultTimeout),
        },
        Case {
            name: "dropout p_l short",
            fault: f("sensor_dropout", Some("p_l"), T0, short, 0.0),
            outcome: Outcome::Recovers,
        },
        Case {
            name: "dropout p_l long",
            fault: f("sensor_dropout", Some("p_l"), T0, long, 0.0),
            outcome: Outcome::Safe(late, Reason::FaultTimeout),
        },
        Case {
            name: "stuck x short",
            fault: f("sensor_stuck", Some("x"), T0, short, 0.0),
            outcome: Outcome::Recovers,
        },
        Case {
            name: "stuck x long",
            fault: f("sensor_stuck", Some("x"), T0, long, 0.0),
            outcome: Outcome::Safe(late, Reason::FaultTimeout),
        },
        Case {
            name: "stuck p_r long",
            fault: f("sensor_stuck", Some("p_r"), T0, long, 0.0),
            outcome: Outcome::Safe(late, Reason::FaultTimeout),
        },
        Case {
            name: "spike x 10 mm",
            fault: f("sensor_spike", Some("x"), T0, T0, 0.01),
            outcome: Outcome::Recovers,
        },
        Case {
            name: "spike p_l 1.5 bar",
            fault: f("sensor_spike", Some("p_l"), T0, T0, 1.5e5),
            outcome: Outcome::Recovers,
        },
        Case {
            name: "bias x 0.5 mm",
            fault: f("sensor_bias", Some("x"), T0, window, 5e-4),
            outcome: Outcome::Tolerated,
        },
        Case {
            name: "bias x 30 mm",
            fault: f("sensor_bias", Some("x"), T0, window, 0.03),
            outcome: Outcome::Safe(BIAS_DEADLINE, Reason::TrackingError),
        },
        Case {
            name: "bias v 0.02 m/s",
            fault: f("sensor_bias", Some("v"), T0, window, 0.02),
            outcome: Outcome::Tolerated,
        },
        Case {
            name: "bias p_l +0.2 bar",
            fault: f("sensor_bias", Some("p_l"), T0, window, 0.2e5),
            outcome: Outcome::Tolerated,
        },
        Case {
            name: "bias p_l +0.5 bar",
            fault: f("sensor_bias", Some("p_l"), T0, window, 0.5e5),
            outcome: Outcome::Recovers,
        },
        Case {
            name: "bias p_r -0.5 bar",
            fault: f("sensor_bias", Some("p_r"), T0, window, -0.5e5),
            outcome: Outcome::Recovers,
        },
        Case {
            name: "delay x 2 ms",
            fault: f("sensor_delay", Some("x"), T0, window, 2e-3),
            outcome: Outcome::Tolerated,
        },
        Case {
            name: "supply 6 bar",
            fault: f("supply_drop", None, T0, window, 6e5),
            outcome: Outcome::Tolerated,
        },
        Case {
            name: "supply 2.5 bar",
            fault: f("supply_drop", None, T0, window, 2.5e5),
            outcome: Outcome::Safe(1.0, Reason::TrackingError),
        },
        Case {
            name: "valve l stuck 0.5",
            fault: f("valve_stuck", Some("l"), T0, window, 0.5),
            outcome: Outcome::Safe(1.0, Reason::TrackingError),
        },
        Case {
            name: "leak l 2e-9",
            fault: f("leak", Some("l"), T0, window, 2e-9),
            outcome: Outcome::Tolerated,
        },
        Case {
            name: "leak l 5e-8",
            fault: f("leak", Some("l"), T0, window, 5e-8),
            outcome: Outcome::Safe(1.0, Reason::TrackingError),
        },
        Case {
            name: "payload +10 kg",
            fault: f("payload", None, T0, window, 10.0),
            outcome: Outcome::Tolerated,
        },
        Case {
            name: "nmpc fails 0.2 s",
            fault: f("nmpc_failure", None, T0, T0 + NMPC_WINDOW, 0.0),
            outcome: Outcome::Fallback,
        },
        Case {
            name: "overrun 3 ms",
            fault: f("overrun", None, T0, window, 3e-3),
            outcome: Outcome::Safe(0.05, Reason::Watchdog),
        },
    ]
}

/// The time of the first sample at the safe state (level 3), s.
pub fn first_safe(out: &SimOutput) -> Option<f64> {
    out.t
        .iter()
        .zip(&out.supervisor_level)
        .find(|(_, &l)| l == 3.0)
        .map(|(&t, _)| t)
}

/// The supply in force at `t` under `fault`, Pa.
fn supply_at(fault: &Fault, t: f64) -> f64 {
    if fault.kind.name() == "supply_drop" && fault.active(t) {
        fault.value.min(P_SUP)
    } else {
        P_SUP
    }
}

/// The first sample whose pressure breaks the rule of the module doc, as a message.
pub fn pressure_violation(fault: &Fault, out: &SimOutput) -> Option<String> {
    let mut at_drop: Option<[f64; 2]> = None;
    for (i, &t) in out.t.iter().enumerate() {
        let p = [out.p_l[i], out.p_r[i]];
        let supply = supply_at(fault, t);
        let dropped = supply < P_SUP;
        let held = if dropped {
            *at_drop.get_or_insert(p)
        } else {
            at_drop = None;
            [0.0; 2]
        };
        for side in 0..2 {
            let bound = (1.1 * supply).max(held[side]);
            if !(p[side] >= P_ATM && p[side] <= bound) {
                return Some(format!(
                    "p[{side}] = {:.3} bar at {t:.3} s outside [{:.3}, {:.3}] bar (supply {:.2} bar)",
                    p[side] * 1e-5,
                    P_ATM * 1e-5,
                    bound * 1e-5,
                    supply * 1e-5
                ));
            }
        }
    }
    None
}

/// The largest |e_x| from 1 s after the fault's end on, mm.
pub fn error_after(c: &Case, on: &SimOutput) -> f64 {
    let end = c.fault.end.max(c.fault.start + DT);
    on.t.iter()
        .zip(&on.ex_mm)
        .filter(|(&t, _)| t >= end + 1.0)
        .map(|(_, e)| e.abs())
        .fold(0.0, f64::max)
}

/// The rules of the module doc that the run `on` (the supervisor on) of case `c` breaks, as messages.
pub fn rule_failures(c: &Case, on: &SimOutput) -> Vec<String> {
    let mut failures = Vec::new();
    let after = error_after(c, on);
    let status = on.supervisor.expect("the supervisor's status");
    let reason = status.safe_reason;
    let nmpc_failures = status.counts[Reason::NmpcFailure as usize];
    let safe_at = first_safe(on).map(|t| t - c.fault.start);
    let mut fail = |what: String| failures.push(format!("{}: {what}", c.name));
    if !on
        .valve_l
        .iter()
        .chain(&on.valve_r)
        .all(|s| s.is_finite() && (-1.0..=1.0).contains(s))
    {
        fail("a command non-finite or outside [-1, 1]".into());
    }
    if on.metrics.end_stop_hit {
        fail("end stop hit".into());
    }
    if let Some(v) = pressure_violation(&c.fault, on) {
        fail(v);
    }
    let back = *on.supervisor_level.last().unwrap() == 0.0;
    match c.outcome {
        Outcome::Recovers | Outcome::Fallback => {
            let level = if c.outcome == Outcome::Fallback { 1 } else { 2 };
            if on.metrics.supervisor_level_max != level || !back {
                fail(format!(
                    "level {}, not {level} and back to 0",
                    on.metrics.supervisor_level_max
                ));
            }
        }
        Outcome::Tolerated | Outcome::Safe(..) => {}
    }
    match c.outcome {
        Outcome::Recovers | Outcome::Tolerated | Outcome::Fallback => {
            if on.metrics.safe_state_entered {
                fail(format!("safe state for {:?}", reason.map(Reason::name)));
            }
            if after > 1.5 {
                fail(format!("|e_x| {after} mm 1 s after the fault"));
            }
        }
        Outcome::Safe(within, why) => match safe_at {
            None => fail("no safe state".into()),
            Some(at) if at > within + 1e-9 => fail(format!("safe state after {at} s")),
            Some(_) if reason != Some(why) => fail(format!(
                "safe state for {:?}, not {}",
                reason.map(Reason::name),
                why.name()
            )),
            Some(_) => {}
        },
    }
    // Every NMPC sample of the window fails (and is retried at each inner sample until it runs).
    let expected = if c.outcome == Outcome::Fallback {
        (NMPC_WINDOW / CascadeConfig::default().nmpc.sample_time).round() as u64
    } else {
        0
    };
    if (c.outcome == Outcome::Fallback && nmpc_failures < expected)
        || (c.outcome != Outcome::Fallback && nmpc_failures != 0)
    {
        fail(format!("{nmpc_failures} NMPC failures"));
    }
    failures
}
