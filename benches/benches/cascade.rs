//! The cascade controller (paper Fig. 3): one `AxisController::step` at an inner sample
//! (pressure loops and observer only), one at an NMPC sample (plus the NMPC iteration), one NMPC period
//! of 5 consecutive steps, and the whole rig closed loop of 1 s (1000 inner samples, plant included).
//!
//! The single-step benches replay measurements recorded once from the rig closed loop (rig plant, rig
//! sensor noise): the controller is deterministic, so fed the recorded measurements in order it goes
//! through exactly the states of the closed loop, without the plant's cost in the measurement. Only
//! the steps of the kind being measured are timed; the others run untimed in between, and so does the
//! `reset` at the end of the 4 s recording.
#![allow(clippy::expect_used, missing_docs)]

use criterion::{criterion_group, criterion_main, Criterion};
use pm_core::cascade::{start_state, AxisController, CascadeConfig};
use pm_core::learning::LearningConfig;
use pm_core::nmpc::{Discretisation, Initialisation, NmpcConfig};
use pm_core::params::{HysteresisParams, PlantParams};
use pm_core::plant::Plant;
use pm_core::pressure::{PressureOptions, PressureTuning};
use pm_core::trajectory::Reference;
use std::hint::black_box;
use std::time::{Duration, Instant};

mod replay;
use replay::{record, workout, DT, RATIO};

/// A controller replaying recorded closed-loop measurements, restarting at the end.
struct Replay {
    ctrl: AxisController,
    meas: Vec<[f64; 4]>,
    k: usize,
}

impl Replay {
    fn new(cfg: CascadeConfig, r: Reference) -> Self {
        let mut meas = record(&cfg, &r);
        // Whole NMPC periods only, so that a 5-step block never runs past the end.
        meas.truncate(meas.len() - meas.len() % RATIO);
        let mut ctrl = AxisController::new(cfg, r).expect("valid controller");
        ctrl.reset(meas[0]).expect("valid reset");
        Replay { ctrl, meas, k: 0 }
    }

    /// Restarts at the end of the recording.
    #[inline]
    fn restart_if_done(&mut self) {
        if self.k == self.meas.len() {
            self.ctrl.reset(self.meas[0]).expect("valid reset");
            self.k = 0;
        }
    }

    #[inline]
    fn step(&mut self) -> [f64; 2] {
        let s = self
            .ctrl
            .step(black_box(self.k as f64 * DT), black_box(self.meas[self.k]))
            .expect("valid step");
        self.k += 1;
        s
    }

    /// Advances untimed until the next step is (`nmpc`) or is not (`!nmpc`) an NMPC sample.
    fn skip_to(&mut self, nmpc: bool) {
        loop {
            self.restart_if_done();
            if (self.k % RATIO == 0) == nmpc {
                return;
            }
            black_box(self.step());
        }
    }

    /// Total time of `iters` steps of one kind.
    fn time_steps(&mut self, iters: u64, nmpc: bool) -> Duration {
        let mut total = Duration::ZERO;
        for _ in 0..iters {
            self.skip_to(nmpc);
            let t0 = Instant::now();
            black_box(self.step());
            total += t0.elapsed();
        }
        total
    }

    /// Total time of `iters` steps in order (NMPC samples and inner samples alike), each step's time
    /// appended to `each` (ns).
    fn time_each(&mut self, iters: u64, each: &mut Vec<u64>) -> Duration {
        let mut total = Duration::ZERO;
        for _ in 0..iters {
            self.restart_if_done();
            let t0 = Instant::now();
            black_box(self.step());
            let e = t0.elapsed();
            total += e;
            each.push(e.as_nanos() as u64);
        }
        total
    }

    /// Total time of `iters` NMPC periods (5 consecutive steps from an NMPC sample).
    fn time_periods(&mut self, iters: u64) -> Duration {
        let mut total = Duration::ZERO;
        for _ in 0..iters {
            self.skip_to(true);
            let t0 = Instant::now();
            for _ in 0..RATIO {
                black_box(self.step());
            }
            total += t0.elapsed();
        }
        total
    }
}

fn every_option() -> CascadeConfig {
    CascadeConfig {
        nmpc: NmpcConfig {
            constraint_penalty: Some(1e-6),
            intermediate_points: vec![5, 10],
            discretisation: Discretisation::Heun,
            initialisation: Initialisation::InverseModel,
            mean_pressure_weight: 1e-7,
            iterations: 3,
            ..NmpcConfig::default()
        },
        // The 80 1/s default loops are unstable with intermediate error points (see the tests).
        pressure: PressureOptions {
            tuning: PressureTuning::Bandwidth(400.0),
            ..PressureOptions::default()
        },
        ..CascadeConfig::default()
    }
}

/// The default cascade with online learning on (force map, friction, hysteresis' slip force).
fn learning() -> CascadeConfig {
    CascadeConfig {
        learning: LearningConfig {
            enabled: true,
            ..LearningConfig::OFF
        },
        ..CascadeConfig::default()
    }
}

/// The default cascade with the hysteresis feedforward (the plant's default Maxwell-slip model).
fn hysteresis() -> CascadeConfig {
    CascadeConfig {
        hysteresis: Some(HysteresisParams::DEFAULT),
        ..CascadeConfig::default()
    }
}

fn cascade_step(c: &mut Criterion) {
    let r = workout();
    let mut g = c.benchmark_group("cascade_step");
    let mut rp = Replay::new(CascadeConfig::default(), r.clone());
    g.bench_function("inner_sample", |b| {
        b.iter_custom(|iters| rp.time_steps(iters, false))
    });
    g.bench_function("nmpc_sample", |b| {
        b.iter_custom(|iters| rp.time_steps(iters, true))
    });
    g.bench_function("nmpc_period_5_steps", |b| {
        b.iter_custom(|iters| rp.time_periods(iters))
    });
    let mut all = Replay::new(every_option(), r.clone());
    g.bench_function("nmpc_sample_every_option", |b| {
        b.iter_custom(|iters| all.time_steps(iters, true))
    });
    let mut learn = Replay::new(learning(), r.clone());
    g.bench_function("learning_period_5_steps", |b| {
        b.iter_custom(|iters| learn.time_periods(iters))
    });
    let mut hyst = Replay::new(hysteresis(), r);
    g.bench_function("hysteresis_period_5_steps", |b| {
        b.iter_custom(|iters| hyst.time_periods(iters))
    });
    g.finish();
}

/// The tail of the step time: every step of the replay in order (the NMPC's samples and the others),
/// each timed; criterion reports the mean, and the median, p99, p99.9 and max of the steps it timed are
/// printed beside it (`step tail` lines), for the paper's controller and the learning one.
fn step_tail(c: &mut Criterion) {
    let r = workout();
    let mut g = c.benchmark_group("cascade_step_tail");
    for (name, cfg) in [
        ("default", CascadeConfig::default()),
        ("learning", learning()),
    ] {
        let mut rp = Replay::new(cfg, r.clone());
        let mut each = Vec::with_capacity(1 << 22);
        g.bench_function(format!("any_step_{name}"), |b| {
            b.iter_custom(|iters| rp.time_each(iters, &mut each))
        });
        each.sort_unstable();
        let q = |p: f64| each[((each.len() - 1) as f64 * p).round() as usize];
        if !each.is_empty() {
            println!(
                "step tail {name}: {} steps, median {} ns, p99 {} ns, p99.9 {} ns, max {} ns",
                each.len(),
                q(0.5),
                q(0.99),
                q(0.999),
                each[each.len() - 1]
            );
        }
    }
    g.finish();
}

fn closed_loop(c: &mut Criterion) {
    let r = workout();
    let s0 = start_state(&r);
    let mut plant = Plant::new(PlantParams::RIG).expect("valid plant");
    let mut ctrl = AxisController::new(CascadeConfig::default(), r).expect("valid controller");
    c.bench_function("cascade_closed_loop_1s/rig", |b| {
        b.iter(|| {
            plant.set_state(s0).expect("valid state");
            plant.set_time(0.0).expect("valid time");
            let m0 = [s0[0], s0[1], s0[2], s0[3]];
            ctrl.reset(m0).expect("valid reset");
            for k in 0..1000 {
                let st = plant.state();
                let s = ctrl
                    .step(k as f64 * DT, [st[0], st[1], st[2], st[3]])
                    .expect("valid step");
                plant.step(s[0], s[1], DT).expect("valid plant step");
            }
            black_box(plant.state())
        })
    });
}

criterion_group!(benches, cascade_step, step_tail, closed_loop);
criterion_main!(benches);
