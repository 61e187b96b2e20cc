//! A driver that owns the clock (`Io::now_ns`): the loop does not sleep, its read returns with each
//! sample, and the deadlines, lateness, overruns and missed deadlines are counted on the driver's clock.
//! The driver here is a virtual clock over the simulated rig: every sample is on time (lateness 0) but
//! one, which comes 3.5 periods late: one overrun, three missed deadlines, the next cycle on the grid again.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic, missing_docs)]

use pm_core::cancel::Cancel;
use pm_core::cascade::{AxisController, CascadeConfig};
use pm_core::params::{LoopEffects, PlantParams, SensorParams};
use pm_core::runner::{run_loop, End, Io, LoopConfig, Shared, SimIo, Wait};
use pm_core::scenario::SimConfig;
use pm_core::trajectory::{Move, Moves, Reference};

const DT: f64 = 1e-3;
const P_NS: u64 = 1_000_000;

/// The simulated rig on a virtual clock: sample `k` comes at `k` periods, but sample `late_at`, which
/// comes 3.5 periods late (the samples it covers are not read).
struct Clocked {
    rig: SimIo,
    now: u64,
    k: u64,
    late_at: u64,
}

impl Io for Clocked {
    fn read(&mut self) -> pm_core::Result<[f64; 4]> {
        if self.k == self.late_at {
            self.now += 3 * P_NS + P_NS / 2;
        }
        let y = self.rig.read();
        self.k += 1;
        y
    }
    fn write(&mut self, c: [f64; 2]) -> pm_core::Result<()> {
        // The next sample of the virtual hardware: one period on, then on the grid again.
        self.now = (self.now / P_NS + 1) * P_NS;
        self.rig.write(c)
    }
    fn paced(&self) -> bool {
        true
    }
    fn period(&self) -> Option<f64> {
        Some(DT)
    }
    fn now_ns(&mut self) -> Option<u64> {
        Some(self.now)
    }
}

#[test]
fn a_driver_that_owns_the_clock_paces_the_loop_and_its_lateness_is_counted_on_it() {
    let cfg = SimConfig {
        supervisor: Default::default(),
        faults: Vec::new(),
        plant: PlantParams::RIG,
        sensors: SensorParams::default(),
        controller: CascadeConfig::default(),
        duration: 1.0,
        record_interval: DT,
        effects: LoopEffects::NONE,
    };
    let moves = Moves::new(0.155, 4e5, vec![Move::position(0.1, 0.3, 0.12)]).unwrap();
    let r = Reference::from_moves(moves, DT).unwrap();
    let mut ctrl = AxisController::new(cfg.controller.clone(), r.clone()).unwrap();
    let mut io = Clocked {
        rig: SimIo::new(&cfg, &r, false).unwrap(),
        now: 0,
        k: 0,
        late_at: 100,
    };
    let shared = Shared::new();
    let lc = LoopConfig {
        period: DT,
        cycles: Some(500),
        wait: Wait::Sleep,
        settle_limit: 1.0,
    };
    let end = run_loop(&mut ctrl, &mut io, &lc, &shared, &Cancel::new()).unwrap();
    assert_eq!(end, End::Completed);
    let s = shared.status();
    assert_eq!((s.overruns, s.missed), (1, 3), "{s:?}");
    assert_eq!(s.cycles + s.missed, 500);
    let late = shared.histograms()[3].histogram();
    // Every cycle on time on the driver's clock, but the late one (3.5 periods).
    assert_eq!(late.quantile(0.5), 0.0);
    assert!((late.max() - 3.5e6).abs() <= 0.05 * 3.5e6, "{}", late.max());
}
