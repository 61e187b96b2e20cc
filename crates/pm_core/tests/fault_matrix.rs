//! The fault matrix on the rig plant (the cases and rules in `fault_common`): every fault kind, starting
//! in the middle of a move at peak speed, with the supervisor on and off. With it on, in every case: no
//! non-finite command, commands within [-1, 1], pressures within [p_atm, supply in force] (a compressed
//! closed muscle up to 1.1x that supply; while the supply is down, no muscle above 1.1x the dropped
//! supply unless it held more air at the drop, and then never above what it held), no end-stop hit, and
//! the outcome of the fault's kind: the safe state within its deadline and for its reason, the level-1
//! fallback for an NMPC failure; recoverable faults return within 1.5 mm of the reference within 1 s of
//! the fault's end.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic, missing_docs)]

mod fault_common;
use fault_common::{check, run};
use pm_core::cascade::CascadeConfig;
use pm_core::simulation::fault_matrix::CASES;

#[test]
fn fault_matrix_with_and_without_the_supervisor() {
    let mut off_end_stops = Vec::new();
    let mut failures = Vec::new();
    for c in &CASES {
        let (cfg, on) = run(c, true, CascadeConfig::default());
        let (_, off) = run(c, false, CascadeConfig::default());
        let (s, broken) = check(c, &cfg, &on);
        println!(
            "{:28} level {} safe after {:?} s for {:?} | nmpc failures {} | max ex {:.2} mm, 1 s after the end {:.3} mm | without: max ex {:.2} mm, end stop {}",
            c.name,
            s.level_max,
            s.safe_after_s,
            s.safe_reason.map(|r| r.name()),
            s.nmpc_failures,
            on.metrics.max_abs_ex_mm,
            s.error_after_mm,
            off.ex_mm.iter().fold(0.0f64, |a, e| a.max(e.abs())),
            off.metrics.end_stop_hit
        );
        failures.extend(broken);
        if off.metrics.end_stop_hit {
            off_end_stops.push(c.name);
        }
    }
    assert!(failures.is_empty(), "{failures:#?}");
    // What the supervisor prevents: without it, a position sensor stuck at peak speed drives the
    // carriage into an end stop.
    assert!(
        off_end_stops.contains(&"sensor_stuck x, 0.5 s"),
        "{off_end_stops:?}"
    );
}
