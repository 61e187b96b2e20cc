//! What learning costs the controller's step, in instructions: `cargo run --release --example
//! learning_cost -- on|off [samples]` runs `rig`'s closed loop (`pm_core::simulation::simulate`: the
//! controller, the rig plant and its sensors) for `samples` inner samples (default 20000) with
//! `[controller.learning]` on or off. Run both under `valgrind --tool=callgrind` and divide the difference
//! of the total instruction counts by the samples (benches/RESULTS-learning.md).

use pm_core::scenario_file::ScenarioFile;
use pm_core::simulation::simulate;
use pm_core::trajectory::Reference;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let on = args.get(1).map(String::as_str) == Some("on");
    let samples: u64 = args.get(2).map_or(Ok(20_000), |s| s.parse())?;
    let sc = ScenarioFile::builtin("rig").map_err(|e| e.to_string())?;
    let mut cfg = sc.sim.clone();
    cfg.controller.learning.enabled = on;
    cfg.duration = samples as f64 * cfg.controller.inner_sample_time;
    cfg.record_interval = 0.0;
    let r = Reference::from_moves(sc.moves.clone(), cfg.controller.inner_sample_time)?;
    let out = simulate(&cfg, r)?;
    println!(
        "samples {samples}, learning {}, max |e_x| {:.3} mm",
        if on { "on" } else { "off" },
        out.metrics.max_abs_ex_mm
    );
    Ok(())
}
