//! What recording costs the real-time loop, in instructions: `cargo run --release --example
//! loop_record_cost -- on|off [cycles]` runs the runner's loop unpaced on the `rig` scenario's simulated
//! plant for `cycles` (default 20000) with or without a recording ring (large enough that nothing waits,
//! and no writer thread: only the loop's side is counted). Run both under `valgrind --tool=callgrind` and
//! divide the difference of the total instruction counts by the cycles (benches/RESULTS-runner.md).

use pm_core::cancel::Cancel;
use pm_core::cascade::AxisController;
use pm_core::runner::{run_loop, LoopConfig, SampleRing, Shared, SimIo, Wait};
use pm_core::scenario_file::ScenarioFile;
use pm_core::trajectory::Reference;
use std::sync::Arc;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let on = args.get(1).map(String::as_str) == Some("on");
    let cycles: u64 = args.get(2).map_or(Ok(20_000), |s| s.parse())?;
    let sc = ScenarioFile::builtin("rig").map_err(|e| e.to_string())?;
    let mut cfg = sc.sim.clone();
    cfg.duration = cycles as f64 * cfg.controller.inner_sample_time + 1.0;
    let dt = cfg.controller.inner_sample_time;
    let r = Reference::from_moves(sc.moves.clone(), dt)?;
    let mut io = SimIo::new(&cfg, &r, false)?;
    let mut ctrl = AxisController::new(cfg.controller.clone(), r)?;
    let shared = if on {
        Shared::with_recording(Arc::new(SampleRing::new(cycles as usize + 1)))
    } else {
        Shared::new()
    };
    let lc = LoopConfig {
        period: dt,
        cycles: Some(cycles),
        wait: Wait::Sleep,
        settle_limit: 1.0,
    };
    run_loop(&mut ctrl, &mut io, &lc, &shared, &Cancel::new())?;
    let pushed = shared.recording().map_or(0, |r| r.pushed());
    println!(
        "cycles {cycles}, recording {}, pushed {pushed}",
        if on { "on" } else { "off" }
    );
    Ok(())
}
