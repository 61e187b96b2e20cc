//! The rules of the fault matrix (see the parent module): the figures of a run with the supervisor on
//! ([`summarise`]) and what they break of the case's rules ([`violations`]).

use super::cases::{Case, FaultSpec, Outcome, ERROR_BOUND_MM, NMPC_WINDOW, REST_SPEED};
use crate::consts::DL_MAX;
use crate::scenario::SimConfig;
use crate::simulation::SimOutput;
use crate::supervisor::Reason;

/// A recorded run (every inner sample) with the supervisor on, and the plant's pressures.
#[derive(Debug, Clone, Copy)]
pub struct Run<'a> {
    /// Time, s.
    pub t: &'a [f64],
    /// True position, m.
    pub x: &'a [f64],
    /// True velocity, m/s.
    pub v: &'a [f64],
    /// True left pressure, Pa.
    pub p_l: &'a [f64],
    /// True right pressure, Pa.
    pub p_r: &'a [f64],
    /// Position error, mm.
    pub ex_mm: &'a [f64],
    /// Left spool command.
    pub valve_l: &'a [f64],
    /// Right spool command.
    pub valve_r: &'a [f64],
    /// The supervisor's level at each sample.
    pub level: &'a [f64],
    /// True if the carriage touched an end stop.
    pub end_stop_hit: bool,
    /// The reason of the safe state, if it was entered.
    pub safe_reason: Option<Reason>,
    /// NMPC failures the supervisor counted.
    pub nmpc_failures: u64,
    /// The plant's atmospheric pressure, Pa.
    pub p_atm: f64,
    /// The plant's supply pressure, Pa.
    pub supply: f64,
    /// The NMPC sample time, s.
    pub nmpc_sample_time: f64,
}

impl<'a> Run<'a> {
    /// The run `out` of the scenario `cfg` (the supervisor on).
    pub fn of(out: &'a SimOutput, cfg: &SimConfig) -> Self {
        Run {
            t: &out.t,
            x: &out.x,
            v: &out.v,
            p_l: &out.p_l,
            p_r: &out.p_r,
            ex_mm: &out.ex_mm,
            valve_l: &out.valve_l,
            valve_r: &out.valve_r,
            level: &out.supervisor_level,
            end_stop_hit: out.metrics.end_stop_hit,
            safe_reason: out.supervisor.and_then(|s| s.safe_reason),
            nmpc_failures: out
                .supervisor
                .map_or(0, |s| s.counts[Reason::NmpcFailure as usize]),
            p_atm: cfg.plant.atmospheric_pressure,
            supply: cfg.plant.supply_pressure,
            nmpc_sample_time: cfg.controller.nmpc.sample_time,
        }
    }
}

/// Where a case that ended in the safe state came to rest.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rest {
    /// From the fault to rest, s (None: still moving at the end of the run).
    pub after_s: Option<f64>,
    /// The peak speed after the fault, m/s.
    pub peak_speed: f64,
    /// The distance to the nearer end stop at rest (or at the end of the run), mm.
    pub end_stop_mm: f64,
}

/// The figures of a run that the rules judge.
#[derive(Debug, Clone, PartialEq)]
pub struct Summary {
    /// The highest level reached.
    pub level_max: u8,
    /// True if the level is 0 at the end.
    pub back_to_zero: bool,
    /// The largest |e_x| from 1 s after the fault's end on, mm.
    pub error_after_mm: f64,
    /// From the fault's start to the first sample at the safe state, s.
    pub safe_after_s: Option<f64>,
    /// The safe state's reason.
    pub safe_reason: Option<Reason>,
    /// NMPC failures counted.
    pub nmpc_failures: u64,
    /// The first pressure outside its bounds, as a message.
    pub pressure_violation: Option<String>,
    /// True if every command is finite and within [-1, 1].
    pub commands_ok: bool,
    /// True if the carriage touched an end stop.
    pub end_stop_hit: bool,
    /// With a safe state: where the carriage came to rest.
    pub rest: Option<Rest>,
}

fn peak(v: impl Iterator<Item = f64>) -> f64 {
    v.map(f64::abs).fold(0.0, f64::max)
}

/// The figures of `run` for `case`.
pub fn summarise(case: &Case, run: &Run) -> Summary {
    let f = &case.fault;
    let end = f.end.max(f.start + 1e-3);
    let after = run.t.iter().zip(run.ex_mm).filter(|(&t, _)| t >= end + 1.0);
    let safe = run.level.iter().position(|&l| l == 3.0);
    let level_max = run.level.iter().fold(0.0, |a: f64, &l| a.max(l)) as u8;
    Summary {
        level_max,
        back_to_zero: run.level.last().is_some_and(|&l| l == 0.0),
        error_after_mm: peak(after.map(|(_, &e)| e)),
        safe_after_s: safe.map(|i| run.t[i] - f.start),
        safe_reason: run.safe_reason,
        nmpc_failures: run.nmpc_failures,
        pressure_violation: pressure_violation(f, run),
        commands_ok: run
            .valve_l
            .iter()
            .chain(run.valve_r)
            .all(|s| s.is_finite() && (-1.0..=1.0).contains(s)),
        end_stop_hit: run.end_stop_hit,
        rest: safe.map(|_| rest(f.start, run)),
    }
}

fn rest(start: f64, run: &Run) -> Rest {
    let n = run.t.len();
    let i = run
        .v
        .iter()
        .rposition(|v| v.abs() >= REST_SPEED)
        .map_or(0, |i| i + 1);
    let from = run.t.partition_point(|&t| t < start);
    let at = i.max(from);
    let x = run
        .x
        .get(at.min(n.saturating_sub(1)))
        .copied()
        .unwrap_or(f64::NAN);
    Rest {
        after_s: (i < n).then(|| run.t[at] - start),
        peak_speed: peak(run.v[from.min(n)..].iter().copied()),
        end_stop_mm: x.min(DL_MAX - x) * 1e3,
    }
}

/// The supply in force at `t` under `f`, Pa.
fn supply_at(f: &FaultSpec, t: f64, supply: f64) -> f64 {
    if f.kind == "supply_drop" && t >= f.start && t < f.end {
        f.value.min(supply)
    } else {
        supply
    }
}

/// The first sample of `run` whose pressure breaks the pressure rule under the fault `f`, as a message.
pub fn pressure_violation(f: &FaultSpec, run: &Run) -> Option<String> {
    let mut at_drop: Option<[f64; 2]> = None;
    for (i, &t) in run.t.iter().enumerate() {
        let p = [run.p_l[i], run.p_r[i]];
        let supply = supply_at(f, t, run.supply);
        let held = if supply < run.supply {
            *at_drop.get_or_insert(p)
        } else {
            [0.0; 2]
        };
        for (side, name) in ["p_l", "p_r"].into_iter().enumerate() {
            let bound = (1.1 * supply).max(held[side]);
            if !(p[side] >= run.p_atm && p[side] <= bound) {
                return Some(format!(
                    "{name} = {:.3} bar at {t:.3} s outside [{:.3}, {:.3}] bar (supply {:.2} bar)",
                    p[side] * 1e-5,
                    run.p_atm * 1e-5,
                    bound * 1e-5,
                    supply * 1e-5
                ));
            }
        }
    }
    None
}

/// What `s` (of a run of `case` with the NMPC sample time `t_s`) breaks of the rules, as messages
/// (empty: the case passes).
pub fn violations(case: &Case, s: &Summary, t_s: f64) -> Vec<String> {
    let mut out = Vec::new();
    if !s.commands_ok {
        out.push("a command was non-finite or outside [-1, 1]".to_string());
    }
    if s.end_stop_hit {
        out.push("end stop hit".to_string());
    }
    if let Some(v) = &s.pressure_violation {
        out.push(v.clone());
    }
    let reason = |r: Option<Reason>| r.map_or("none", Reason::name);
    if !matches!(case.outcome, Outcome::Safe(..)) {
        if s.safe_after_s.is_some() {
            out.push(format!("safe state entered ({})", reason(s.safe_reason)));
        }
        if s.error_after_mm > ERROR_BOUND_MM {
            out.push(format!(
                "|e_x| {:.2} mm 1 s after the fault's end",
                s.error_after_mm
            ));
        }
    }
    let level = match case.outcome {
        Outcome::Recovers => Some(2),
        Outcome::Fallback => Some(1),
        _ => None,
    };
    if let Some(level) = level {
        if !(s.level_max == level && s.back_to_zero) {
            out.push(format!(
                "level {}, not level {level} and back to 0",
                s.level_max
            ));
        }
    }
    // Every NMPC sample of the window fails (retried at each inner sample until it runs).
    let expected = (NMPC_WINDOW / t_s).round() as u64;
    let fallback = case.outcome == Outcome::Fallback;
    if (fallback && s.nmpc_failures < expected) || (!fallback && s.nmpc_failures != 0) {
        out.push(format!("{} NMPC failures", s.nmpc_failures));
    }
    if let Outcome::Safe(within, why) = case.outcome {
        match s.safe_after_s {
            Some(at) if at <= within + 1e-9 => {
                if s.safe_reason != Some(why) {
                    out.push(format!(
                        "safe state for {}, not {}",
                        reason(s.safe_reason),
                        why.name()
                    ));
                }
            }
            _ => out.push(format!("no safe state within {within:.3} s")),
        }
        if s.rest.is_some_and(|r| r.after_s.is_none()) {
            out.push("still moving at the end of the run".to_string());
        }
    }
    out
}
