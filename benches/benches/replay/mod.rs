//! What the cascade and supervisor benches share: the 4 s workout over most of the stroke on the 1 ms
//! grid, and the measurements of one rig closed-loop run over it (rig plant, rig sensor noise), which a
//! deterministic controller fed in order replays state for state, without the plant's cost.
#![allow(dead_code)]

use pm_core::cascade::{start_state, AxisController, CascadeConfig};
use pm_core::params::PlantParams;
use pm_core::params::SensorParams;
use pm_core::plant::Plant;
use pm_core::sensors::Sensors;
use pm_core::trajectory::Reference;
use pm_core::trajectory::{Move, Moves};

/// Inner sample time, s.
pub const DT: f64 = 1e-3;
/// Inner samples per NMPC sample.
pub const RATIO: usize = 5;

/// `duration` s on the 1 ms grid from rest at `x0` (mean pressure 4 bar) through the position moves
/// `(start, duration, target)`.
pub fn reference(x0: f64, moves: &[(f64, f64, f64)], duration: f64) -> Reference {
    let moves = moves
        .iter()
        .map(|&(s, d, x)| Move::position(s, d, x))
        .collect();
    Moves::new(x0, 4e5, moves)
        .expect("valid moves")
        .reference(DT, (duration / DT).round() as usize + 1)
        .expect("valid reference")
}

/// 4 s over most of the stroke.
pub fn workout() -> Reference {
    reference(
        0.155,
        &[(0.3, 1.0, 0.06), (1.6, 1.0, 0.24), (2.9, 0.8, 0.155)],
        4.0,
    )
}

/// The measurements of one rig closed-loop run of the controller `cfg` over the whole reference.
pub fn record(cfg: &CascadeConfig, r: &Reference) -> Vec<[f64; 4]> {
    let mut plant = Plant::new(PlantParams::RIG).expect("valid plant");
    plant.set_state(start_state(r)).expect("valid state");
    let mut sensors = Sensors::new(SensorParams {
        position_noise: 2e-6,
        velocity_noise: 1e-3,
        pressure_noise: 500.0,
        seed: 1,
    })
    .expect("valid sensors");
    let mut ctrl = AxisController::new(cfg.clone(), r.clone()).expect("valid controller");
    let n = r.samples().expect("a sampled reference");
    let mut out = Vec::with_capacity(n);
    for k in 0..n {
        let m = sensors.measure(&plant.state());
        if k == 0 {
            ctrl.reset(m).expect("valid reset");
        }
        out.push(m);
        let s = ctrl.step(k as f64 * DT, m).expect("valid step");
        plant.step(s[0], s[1], DT).expect("valid plant step");
    }
    out
}
