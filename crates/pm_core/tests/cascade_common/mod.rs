//! Shared helpers of the cascade integration tests (included with `mod`): references from rest-to-rest
//! moves on the inner grid, and a plant started the way `simulate` starts it.
#![allow(dead_code, clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use pm_core::cascade::{start_state, AxisController, CascadeConfig};
use pm_core::metrics::Metrics;
use pm_core::nmpc::{Discretisation, Initialisation, NmpcConfig};
use pm_core::params::PlantParams;
use pm_core::params::SensorParams;
use pm_core::plant::Plant;
use pm_core::pressure::{PressureOptions, PressureTuning};
use pm_core::scenario::SimConfig;
use pm_core::simulation::{simulate, SimOutput};
pub use pm_core::trajectory::Move;
use pm_core::trajectory::Moves;
use pm_core::trajectory::Reference;
use pm_core::Error;

/// Inner sample time of the default controller, s.
pub const DT: f64 = 1e-3;

/// A position move (start s, duration s, target m).
pub fn mv_x(start: f64, duration: f64, target: f64) -> Move {
    Move::position(start, duration, target)
}

/// A mean-pressure move (start s, duration s, target Pa).
pub fn mv_p(start: f64, duration: f64, target: f64) -> Move {
    Move::mean_pressure(start, duration, target)
}

/// The reference arrays on the grid `t = k DT`, `k = 0..=round(duration/DT)`, starting at rest at `x0`
/// with mean pressure `p_mean0` (the core's move sampler, as `pm_axis.Trajectory` uses it).
pub fn reference(x0: f64, p_mean0: f64, moves: &[Move], duration: f64) -> Reference {
    let n = (duration / DT).round() as usize + 1;
    Moves::new(x0, p_mean0, moves.to_vec())
        .unwrap()
        .reference(DT, n)
        .unwrap()
}

/// The short test move: 0.155 m -> 0.10 m in 1 s starting at 1 s, mean pressure 4 bar, `duration` s.
pub fn one_move(duration: f64) -> Reference {
    reference(0.155, 4e5, &[mv_x(1.0, 1.0, 0.10)], duration)
}

/// A 5 s workout over most of the stroke with one mean-pressure move.
pub fn five_seconds() -> Reference {
    reference(
        0.155,
        4e5,
        &[
            mv_x(0.6, 1.0, 0.05),
            mv_x(2.0, 1.0, 0.25),
            mv_p(2.0, 1.0, 4.5e5),
            mv_x(3.3, 0.7, 0.155),
        ],
        5.0,
    )
}

/// A plant started as `simulate` starts it: at rest at the reference's first position, the pressures at
/// the flat equilibrium (47) of the nominal model with F_U = 0, the spools closed.
pub fn start_plant(params: PlantParams, r: &Reference) -> Plant {
    let mut plant = Plant::new(params).unwrap();
    plant.set_state(start_state(r)).unwrap();
    plant
}

/// The noise-free measurement `(x_S, v_S, p_l, p_r)` of a plant.
pub fn measure(plant: &Plant) -> [f64; 4] {
    let s = plant.state();
    [s[0], s[1], s[2], s[3]]
}

/// The cascade with every NMPC option on (intermediate points [5, 10], the input penalty, the mean-pressure
/// row, inverse-model initialisation, two iterations) and discretisation `disc`; with intermediate points
/// the default 80 1/s pressure loops do not track (cascade_alloc.rs), so 400 1/s.
pub fn every_option(disc: Discretisation) -> CascadeConfig {
    CascadeConfig {
        nmpc: NmpcConfig {
            intermediate_points: vec![5, 10],
            constraint_penalty: Some(1e-6),
            mean_pressure_weight: 1e-7,
            initialisation: Initialisation::InverseModel,
            discretisation: disc,
            iterations: 2,
            ..NmpcConfig::default()
        },
        pressure: PressureOptions {
            tuning: PressureTuning::Bandwidth(400.0),
            ..PressureOptions::default()
        },
        ..CascadeConfig::default()
    }
}

/// FNV-1a over the bits of a sequence of numbers.
pub struct Fnv(pub u64);

impl Fnv {
    /// Starts at FNV-1a's offset basis.
    pub fn new() -> Self {
        Fnv(0xcbf2_9ce4_8422_2325)
    }

    /// Takes the eight bytes of `x`.
    pub fn eat(&mut self, x: f64) {
        for b in x.to_bits().to_le_bytes() {
            self.0 ^= u64::from(b);
            self.0 = self.0.wrapping_mul(0x0000_0100_0000_01b3);
        }
    }
}

/// [`Fnv`] over the bits of every spool command, desired pressure (and rate), disturbance estimate and
/// NMPC input of 5000 inner samples of `ctrl`'s closed loop on the rig plant (noise-free measurements), and
/// the final state: a fingerprint that changes with any bit of the controller's behaviour.
pub fn closed_loop_fingerprint(mut ctrl: AxisController) -> u64 {
    let r = ctrl.reference().clone();
    let mut plant = start_plant(PlantParams::RIG, &r);
    ctrl.reset(measure(&plant)).unwrap();
    let mut h = Fnv::new();
    for k in 0..5000 {
        let s = ctrl.step(k as f64 * DT, measure(&plant)).unwrap();
        let d = ctrl.diagnostics();
        for x in [
            s[0],
            s[1],
            d.p_desired[0],
            d.p_desired[1],
            d.dp_desired[0],
            d.dp_desired[1],
            d.f_hat,
        ] {
            h.eat(x);
        }
        if let Some(i) = d.nmpc {
            for x in [
                i.u_apply[0],
                i.u_apply[1],
                i.u_next[0],
                i.u_next[1],
                i.mu,
                i.step_norm,
            ] {
                h.eat(x);
            }
        }
        plant.step(s[0], s[1], DT).unwrap();
    }
    for x in plant.state() {
        h.eat(x);
    }
    h.0
}

/// The sensors of the `rig` scenario.
pub fn rig_sensors(seed: u64) -> SensorParams {
    SensorParams {
        position_noise: 2e-6,
        velocity_noise: 1e-3,
        pressure_noise: 500.0,
        seed,
    }
}

/// `simulate` of `controller` on `plant` with `sensors` over `r`, recorded every NMPC sample.
pub fn sim(
    plant: PlantParams,
    sensors: SensorParams,
    controller: CascadeConfig,
    r: Reference,
) -> SimOutput {
    let duration = (r.samples().expect("sampled reference") - 1) as f64 * DT;
    let cfg = SimConfig {
        plant,
        sensors,
        record_interval: controller.nmpc.sample_time,
        effects: pm_core::params::LoopEffects::NONE,
        supervisor: Default::default(),
        faults: Vec::new(),
        controller,
        duration,
    };
    simulate(&cfg, r).unwrap()
}

/// Prints a run's metrics.
pub fn print_metrics(name: &str, m: &Metrics) {
    println!(
        "{name}: max|ex| {:.4} mm, rms {:.4} mm, max|ep| {:.5} bar, ss|ex| {:.5} mm, ss|ep| {:.6} bar, end stop {}",
        m.max_abs_ex_mm, m.rms_ex_mm, m.max_abs_ep_bar, m.ss_abs_ex_mm, m.ss_abs_ep_bar, m.end_stop_hit
    );
}

/// The field of an `InvalidInput`, or a panic naming what came instead.
pub fn invalid_field<T: std::fmt::Debug>(r: Result<T, Error>) -> &'static str {
    match r {
        Err(Error::InvalidInput { field, .. }) => field,
        other => panic!("expected InvalidInput, got {other:?}"),
    }
}
