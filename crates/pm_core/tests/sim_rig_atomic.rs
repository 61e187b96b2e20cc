//! A sample of the simulated rig is all or nothing (`sim_rig::SimRig::advance_with`, under
//! `ScenarioRig::advance` and the C ABI's `pmx_rig_advance`): an advance whose plant integration fails
//! leaves the rig exactly as it was, so that the next, good, advance continues as if the failed one had
//! never been called. The rig is the `rig` scenario with sensor and computation delays (the measuring
//! chain's history and the command queue both take part); the failing advance carries a non-finite
//! carriage mass as its fault effect, which makes the integration diverge.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic, missing_docs)]

use pm_core::faults::FaultEffects;
use pm_core::scenario_file::ScenarioFile;
use pm_core::sim_rig::SimRig;
use pm_core::simulation::ScenarioRig;
use pm_core::trajectory::Reference;

const TOML: &str = r#"
base = "rig"
[sensors]
position_delay = 0.002
pressure_delay = 0.003
[controller]
compute_delay = 0.0004
"#;

fn config() -> (pm_core::scenario::SimConfig, Reference) {
    let s = ScenarioFile::from_toml(TOML).unwrap_or_else(|e| panic!("{e}"));
    let dt = s.sim.controller.inner_sample_time;
    (
        s.sim.clone(),
        Reference::from_moves(s.moves.clone(), dt).unwrap(),
    )
}

/// A command that moves the carriage back and forth.
fn command(k: usize) -> [f64; 2] {
    let s = 0.4 * (k as f64 * 0.02).sin();
    [s, -s]
}

#[test]
fn a_failed_advance_changes_nothing() {
    let (cfg, reference) = config();
    let (mut a, mut b) = (
        SimRig::new(&cfg, &reference).unwrap(),
        SimRig::new(&cfg, &reference).unwrap(),
    );
    let broken = FaultEffects {
        extra_mass: f64::NAN,
        ..FaultEffects::NONE
    };
    for k in 0..600 {
        let m = a.measure().unwrap();
        assert_eq!(m, b.measure().unwrap(), "sample {k}");
        if k % 7 == 3 {
            let before = a.plant().state();
            a.advance_with(command(k + 40), Some(broken)).unwrap_err();
            assert_eq!(a.plant().state(), before, "sample {k}");
            assert_eq!(a.plant().time(), b.plant().time(), "sample {k}");
            a.advance_with([2.0, 0.0], None).unwrap_err();
        }
        a.advance(command(k)).unwrap();
        b.advance(command(k)).unwrap();
        assert_eq!(a.plant().state(), b.plant().state(), "sample {k}");
    }
    assert_ne!(
        a.plant().state()[0],
        reference.at(0).x,
        "the carriage moved"
    );
}

#[test]
fn a_refused_command_leaves_the_scenario_rig_as_it_was() {
    let (cfg, reference) = config();
    let mut a = ScenarioRig::new(&cfg, &reference).unwrap();
    let mut b = a.clone();
    for k in 0..300 {
        let m = a.measure().unwrap();
        if k % 5 == 0 {
            for bad in [[f64::NAN, 0.0], [0.0, -1.5]] {
                let err = a.advance(bad).unwrap_err().to_string();
                assert!(err.contains("command["), "{err}");
            }
            assert_eq!((a.sample(), a.metrics()), (b.sample(), b.metrics()));
        }
        assert_eq!(m, b.measure().unwrap(), "sample {k}");
        a.advance(command(k)).unwrap();
        b.advance(command(k)).unwrap();
    }
    assert_eq!(a.metrics(), b.metrics());
}
