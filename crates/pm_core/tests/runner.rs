//! The real-time runner without the wall clock: an unpaced run with the simulated plant reproduces
//! `simulate` command for command; the period is checked; stop, an IO failure and a controller error
//! all end with both valves closed; the status snapshot is always whole; the loop allocates nothing.
//! (Paced runs are measured by `benches/bench_runner_timing.py`, never timed here.)
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic, missing_docs)]

mod alloc_counter;
use pm_core::cancel::Cancel;
use pm_core::cascade::{AxisController, CascadeConfig};
use pm_core::params::LoopEffects;
use pm_core::params::PlantParams;
use pm_core::params::SensorParams;
use pm_core::runner::{
    run_loop, End, Io, LoopConfig, LoopSample, Phase, SampleRing, Shared, SimIo, Wait, CLOSED,
};
use pm_core::scenario::SimConfig;
use pm_core::simulation::simulate;
use pm_core::supervisor::{Supervisor, SupervisorConfig};
use pm_core::trajectory::Reference;
use pm_core::trajectory::{Move, Moves};
use pm_core::Error;
use std::sync::Arc;

const DT: f64 = 1e-3;

fn sim_config(duration: f64) -> SimConfig {
    SimConfig {
        supervisor: Default::default(),
        faults: Vec::new(),
        plant: PlantParams::RIG,
        sensors: SensorParams {
            position_noise: 2e-6,
            velocity_noise: 1e-3,
            pressure_noise: 200.0,
            seed: 7,
        },
        controller: CascadeConfig::default(),
        duration,
        record_interval: DT,
        effects: LoopEffects::NONE,
    }
}

fn reference() -> Reference {
    let moves = Moves::new(0.155, 4e5, vec![Move::position(0.2, 0.6, 0.10)]).unwrap();
    Reference::from_moves(moves, DT).unwrap()
}

fn loop_config(cycles: u64) -> LoopConfig {
    LoopConfig {
        period: DT,
        cycles: Some(cycles),
        wait: Wait::Sleep,
        settle_limit: 1.0,
    }
}

/// The IO under test, recording every command written; optionally failing at a given read.
struct Recording<I: Io> {
    io: I,
    commands: Vec<[f64; 2]>,
    fail_read_at: Option<usize>,
    nan_at: Option<usize>,
    reads: usize,
}

impl<I: Io> Recording<I> {
    fn new(io: I) -> Self {
        Recording {
            io,
            commands: Vec::new(),
            fail_read_at: None,
            nan_at: None,
            reads: 0,
        }
    }
}

impl<I: Io> Io for Recording<I> {
    fn read(&mut self) -> pm_core::Result<[f64; 4]> {
        self.reads += 1;
        if Some(self.reads) == self.fail_read_at {
            return Err(Error::Solver {
                reason: "the sensor bus failed",
            });
        }
        let mut m = self.io.read()?;
        if Some(self.reads) == self.nan_at {
            m[0] = f64::NAN;
        }
        Ok(m)
    }
    fn write(&mut self, command: [f64; 2]) -> pm_core::Result<()> {
        self.commands.push(command);
        self.io.write(command)
    }
    fn paced(&self) -> bool {
        self.io.paced()
    }
    fn period(&self) -> Option<f64> {
        self.io.period()
    }
}

fn parts(duration: f64) -> (AxisController, Recording<SimIo>) {
    let cfg = sim_config(duration);
    let r = reference();
    let io = SimIo::new(&cfg, &r, false).unwrap();
    (
        AxisController::new(cfg.controller.clone(), r).unwrap(),
        Recording::new(io),
    )
}

#[test]
fn unpaced_run_with_loop_effects_reproduces_simulate() {
    let n = 1200;
    let mut cfg = sim_config(n as f64 * DT);
    cfg.effects = LoopEffects {
        position_delay: 2e-3,
        pressure_resolution: 100.0,
        compute_delay: 4e-4,
        ..LoopEffects::NONE
    };
    let out = simulate(&cfg, reference()).unwrap();
    let r = reference();
    let mut io = Recording::new(SimIo::new(&cfg, &r, false).unwrap());
    let mut ctrl = AxisController::new(cfg.controller.clone(), r).unwrap();
    run_loop(
        &mut ctrl,
        &mut io,
        &loop_config(n),
        &Shared::new(),
        &Cancel::new(),
    )
    .unwrap();
    for k in 0..n as usize {
        assert_eq!(
            io.commands[k],
            [out.valve_l[k], out.valve_r[k]],
            "sample {k}"
        );
    }
}

#[test]
fn unpaced_run_reproduces_simulate_and_closes_the_valves() {
    let n = 1500;
    let out = simulate(&sim_config(n as f64 * DT), reference()).unwrap();
    let (mut ctrl, mut io) = parts(1.5);
    let shared = Shared::new();
    let end = run_loop(&mut ctrl, &mut io, &loop_config(n), &shared, &Cancel::new()).unwrap();
    assert_eq!(end, End::Completed);
    assert_eq!(io.commands.len(), n as usize + 1);
    for k in 0..n as usize {
        assert_eq!(
            io.commands[k],
            [out.valve_l[k], out.valve_r[k]],
            "sample {k}"
        );
    }
    assert_eq!(io.commands[n as usize], CLOSED);
    let s = shared.status();
    assert_eq!((s.phase, s.cycles, s.command), (Phase::Stopped, n, CLOSED));
    assert!((s.t - (n - 1) as f64 * DT).abs() < 1e-12);
    // The move was tracked: the last reading is near the target 0.10 m.
    assert!(
        (s.measurement[0] - 0.10).abs() < 2e-3,
        "{:?}",
        s.measurement
    );
    assert!(s.lateness.is_nan(), "an unpaced run has no lateness");
    assert!(shared.compute.histogram().quantile(1.0) > 0.0);
    assert!(!io.io.plant().end_stop_hit());
}

#[test]
fn a_period_other_than_the_inner_sample_time_is_refused() {
    let (mut ctrl, mut io) = parts(0.1);
    let cfg = LoopConfig {
        period: 2e-3,
        ..loop_config(10)
    };
    let e = run_loop(&mut ctrl, &mut io, &cfg, &Shared::new(), &Cancel::new()).unwrap_err();
    assert!(
        matches!(
            e,
            Error::InvalidInput {
                field: "period",
                ..
            }
        ),
        "{e}"
    );
    assert_eq!(
        io.commands,
        vec![CLOSED],
        "nothing but closed valves written"
    );
}

#[test]
fn io_failure_and_bad_measurement_close_the_valves_and_report_the_error() {
    let (mut ctrl, mut io) = parts(0.5);
    io.fail_read_at = Some(101);
    let shared = Shared::new();
    let e = run_loop(
        &mut ctrl,
        &mut io,
        &loop_config(400),
        &shared,
        &Cancel::new(),
    )
    .unwrap_err();
    assert!(matches!(e, Error::Solver { .. }), "{e}");
    assert_eq!(io.commands.len(), 101);
    assert_eq!(*io.commands.last().unwrap(), CLOSED);
    assert_eq!(shared.status().phase, Phase::Failed);

    let (mut ctrl, mut io) = parts(0.5);
    io.nan_at = Some(50);
    let shared = Shared::new();
    let e = run_loop(
        &mut ctrl,
        &mut io,
        &loop_config(400),
        &shared,
        &Cancel::new(),
    )
    .unwrap_err();
    assert!(
        matches!(
            e,
            Error::InvalidInput {
                field: "measurement.x_S",
                ..
            }
        ),
        "{e}"
    );
    assert_eq!(io.commands.len(), 50);
    assert_eq!(*io.commands.last().unwrap(), CLOSED);
    let s = shared.status();
    assert_eq!((s.phase, s.cycles, s.command), (Phase::Failed, 49, CLOSED));
}

#[test]
fn cancel_stops_an_endless_run_with_the_valves_closed_and_snapshots_are_whole() {
    let (mut ctrl, mut io) = parts(1.0);
    let shared = Arc::new(Shared::new());
    let cancel = Cancel::new();
    let cfg = LoopConfig {
        cycles: None,
        ..loop_config(0)
    };
    let (sh, c) = (shared.clone(), cancel.clone());
    let reader = std::thread::spawn(move || {
        let mut seen = 0u64;
        let mut torn = 0;
        while seen < 3000 {
            let s = sh.status();
            // One snapshot is one cycle: its time is (cycles - 1) periods (unpaced: nothing missed).
            if s.cycles > 0 && s.phase == Phase::Running {
                let want = (s.cycles - 1) as f64 * DT;
                if (s.t - want).abs() > 1e-9 {
                    torn += 1;
                }
            }
            seen = s.cycles;
            std::thread::yield_now();
        }
        c.cancel();
        torn
    });
    let end = run_loop(&mut ctrl, &mut io, &cfg, &shared, &cancel).unwrap();
    assert_eq!(reader.join().unwrap(), 0, "torn snapshots");
    assert_eq!(end, End::Stopped);
    assert_eq!(*io.commands.last().unwrap(), CLOSED);
    assert!(shared.status().cycles >= 3000);
}

/// An IO that cancels the run at a given read: a stop at a known cycle, without the wall clock.
struct CancelAt {
    io: SimIo,
    at: usize,
    reads: usize,
    cancel: Cancel,
}

impl Io for CancelAt {
    fn read(&mut self) -> pm_core::Result<[f64; 4]> {
        self.reads += 1;
        if self.reads == self.at {
            self.cancel.cancel();
        }
        self.io.read()
    }
    fn write(&mut self, command: [f64; 2]) -> pm_core::Result<()> {
        self.io.write(command)
    }
    fn paced(&self) -> bool {
        self.io.paced()
    }
    fn period(&self) -> Option<f64> {
        self.io.period()
    }
}

#[test]
fn a_supervised_stop_reports_the_safe_level_whether_the_carriage_moves_or_rests() {
    // Stopped at rest (0.1 s, before the move) the safe state is reached at once; stopped mid-move
    // (0.4 s) the supervisor brakes first. Either way the last snapshot shows level 3.
    for (at, must_brake) in [(100, false), (400, true)] {
        let cfg = sim_config(1.0);
        let r = reference();
        let cancel = Cancel::new();
        let mut io = CancelAt {
            io: SimIo::new(&cfg, &r, false).unwrap(),
            at,
            reads: 0,
            cancel: cancel.clone(),
        };
        let mut sup =
            Supervisor::new(SupervisorConfig::default(), cfg.controller.clone(), r).unwrap();
        let shared = Arc::new(Shared::new());
        let end = run_loop(&mut sup, &mut io, &loop_config(1000), &shared, &cancel).unwrap();
        let s = shared.status();
        assert_eq!(end, End::Stopped, "stop at read {at}");
        assert_eq!(s.level, 3, "stop at read {at}: level");
        assert_eq!(
            s.cycles > at as u64,
            must_brake,
            "stop at read {at}: cycles {}",
            s.cycles
        );
        assert!(s.measurement[1].abs() < 5e-3, "stop at read {at}: at rest");
    }
}

#[test]
fn the_loop_allocates_nothing() {
    let (mut ctrl, mut io) = parts(2.0);
    io.commands.reserve(2001);
    let shared = Shared::new();
    let cancel = Cancel::new();
    let (end, counts) = alloc_counter::measure(|| {
        run_loop(&mut ctrl, &mut io, &loop_config(2000), &shared, &cancel)
    });
    assert_eq!(end.unwrap(), End::Completed);
    assert_eq!(counts.tuple(), (0, 0, 0));
}

#[test]
fn a_paced_run_serves_every_deadline_or_counts_it_missed() {
    let (mut ctrl, mut io) = parts(0.1);
    let cfg = LoopConfig {
        wait: Wait::Spin { margin_ns: 100_000 },
        ..loop_config(100)
    };
    let sim = SimIo::new(&sim_config(0.1), &reference(), true).unwrap();
    io.io = sim;
    let shared = Shared::new();
    run_loop(&mut ctrl, &mut io, &cfg, &shared, &Cancel::new()).unwrap();
    let s = shared.status();
    assert!(s.cycles > 0);
    // Served plus missed is every deadline (no wall-clock threshold: only the bookkeeping).
    assert_eq!(s.cycles + s.missed, 100);
    // Every served deadline has its lateness recorded.
    let late = shared.lateness.histogram();
    assert_eq!(late.count(), s.cycles);
    assert!(s.overruns <= s.cycles);
}

#[test]
fn the_loop_allocates_nothing_with_recording_and_fills_the_ring_in_order() {
    let (mut ctrl, mut io) = parts(2.0);
    io.commands.reserve(2001);
    let ring = std::sync::Arc::new(SampleRing::new(4096));
    let shared = Shared::with_recording(ring.clone());
    let cancel = Cancel::new();
    let (end, counts) = alloc_counter::measure(|| {
        run_loop(&mut ctrl, &mut io, &loop_config(2000), &shared, &cancel)
    });
    assert_eq!(end.unwrap(), End::Completed);
    assert_eq!(counts.tuple(), (0, 0, 0));
    assert_eq!((ring.pushed(), ring.dropped()), (2000, 0));
    for k in 0..2000u64 {
        let s = ring.pop().unwrap();
        assert_eq!(s.k, k);
        assert_eq!(s.command, io.commands[k as usize]);
    }
    assert!(ring.pop().is_none());
}

#[test]
fn a_full_ring_drops_and_counts_and_frees_slots_as_they_are_popped() {
    let ring = SampleRing::new(3);
    let s = |k: u64| LoopSample {
        k,
        t: k as f64,
        ..LoopSample::default()
    };
    assert!(ring.push(&s(0)) && ring.push(&s(1)) && ring.push(&s(2)));
    assert!(!ring.push(&s(3)));
    assert_eq!(ring.dropped(), 1);
    assert_eq!(ring.pop().map(|x| x.k), Some(0));
    assert!(ring.push(&s(4)));
    let ks: Vec<u64> = std::iter::from_fn(|| ring.pop()).map(|x| x.k).collect();
    assert_eq!(ks, [1, 2, 4]);
}

#[test]
fn a_consumer_thread_gets_every_sample_a_producer_pushes_in_order() {
    let ring = std::sync::Arc::new(SampleRing::new(64));
    let consumer = {
        let ring = ring.clone();
        std::thread::spawn(move || {
            let mut got = Vec::new();
            while got.len() < 100_000 {
                if let Some(s) = ring.pop() {
                    assert_eq!(s.t, s.k as f64 * 0.5);
                    got.push(s.k);
                } else {
                    std::thread::yield_now();
                }
            }
            got
        })
    };
    let mut k = 0u64;
    while k < 100_000 {
        let s = LoopSample {
            k,
            t: k as f64 * 0.5,
            ..LoopSample::default()
        };
        if ring.push(&s) {
            k += 1;
        } else {
            std::thread::yield_now();
        }
    }
    let got = consumer.join().unwrap();
    assert!(got.iter().copied().eq(0..100_000));
}

#[test]
fn a_sample_crosses_the_ring_whole_with_its_nmpc_supervisor_and_learning_parts() {
    use pm_core::learning::{InUse, Reason as LearningReason, State};
    use pm_core::runner::{LearningSample, NmpcSample, SupervisorSample};
    use pm_core::supervisor::{Reason, SafeAction};
    let ring = SampleRing::new(2);
    let full = LoopSample {
        k: 17,
        t: 0.017,
        measurement: [0.1, -0.2, 3e5, 4e5],
        command: [0.25, -1.0],
        level: 3,
        reference: [0.15, 0.3, -2.0, 4e5],
        p_desired: [3.1e5, 4.2e5],
        f_hat: [-12.5, -13.0],
        nmpc: Some(NmpcSample {
            error_norm_before: 1.5,
            error_norm_after: f64::NAN,
            iterations: 2,
            u_apply: [3e5, 4e5],
            step_width: 0.5,
            mu: 1e-3,
        }),
        supervisor: Some(SupervisorSample {
            safe: true,
            reason: Some(Reason::Stopped),
            action: Some(SafeAction::CloseValves),
        }),
        learning: Some(LearningSample {
            in_use: Some(InUse::LastGood),
            state: Some(State::Reverted),
            reason: Some(LearningReason::TrackingError),
            reverts: 2,
            pressure_offset: -1.25e4,
        }),
        times_ns: [1000, 2500, 300],
        lateness: 2.5e-6,
    };
    let plain = LoopSample {
        k: 18,
        nmpc: None,
        supervisor: Some(SupervisorSample::default()),
        learning: None,
        ..full
    };
    assert!(ring.push(&full) && ring.push(&plain));
    let a = ring.pop().unwrap();
    let n = a.nmpc.unwrap();
    assert!(n.error_norm_after.is_nan());
    let nan_free = |s: LoopSample| LoopSample { nmpc: None, ..s };
    assert_eq!(nan_free(a), nan_free(full));
    assert_eq!(
        NmpcSample {
            error_norm_after: 0.0,
            ..n
        },
        NmpcSample {
            error_norm_after: 0.0,
            ..full.nmpc.unwrap()
        }
    );
    assert_eq!(ring.pop().unwrap(), plain);
}

#[test]
fn an_unpaced_push_waits_for_room_and_a_closed_ring_drops_instead() {
    let ring = Arc::new(SampleRing::new(4));
    let consumer = {
        let ring = ring.clone();
        std::thread::spawn(move || {
            let mut got = Vec::new();
            while got.len() < 1000 {
                match ring.pop() {
                    Some(s) => got.push(s.k),
                    None => std::thread::yield_now(),
                }
            }
            ring.close();
            got
        })
    };
    for k in 0..1000u64 {
        assert!(ring.push_waiting(&LoopSample {
            k,
            ..LoopSample::default()
        }));
    }
    let got = consumer.join().unwrap();
    assert!(got.iter().copied().eq(0..1000));
    assert_eq!(ring.dropped(), 0);
    // Closed by its consumer: every later push drops (and is counted) rather than wait, room or not:
    // nothing would take the sample.
    for k in 0..6u64 {
        ring.push_waiting(&LoopSample {
            k,
            ..LoopSample::default()
        });
    }
    assert_eq!((ring.pushed(), ring.dropped()), (1000, 6));
}
