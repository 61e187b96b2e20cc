//! The controller's side of one inner sample of the closed loop: what `simulation::simulate_with` runs
//! against its [`ScenarioRig`], and what the controller FMU (crates/pm_fmu) runs against a rig it does
//! not own, so that the two take the same steps in the same order.
//!
//! At inner sample `k` (t = k Dt), with the rig's measurement of sample `k`: a command of the overrun
//! fault that is due takes effect; the NMPC fault is set; if the host is free, the controller steps with
//! the measurement and its command takes effect now or, with an overrun, later (the next step then
//! comes when the host is free again, on the inner grid). The rig then advances with
//! [`ControllerHost::command`], the command in effect.

use super::rig::ScenarioRig;
use crate::cascade::AxisController;
use crate::error::{Error, Result};
use crate::faults::FaultInjector;
use crate::scenario::SimConfig;
use crate::supervisor::{Status, Supervisor};
use crate::trajectory::Reference;
use std::time::Instant;

/// Readings averaged by the start-up calibration (0.1 s at 1 kHz).
const CALIBRATION_READINGS: usize = 100;

/// The start-up calibration of the pressure sensors (`[controller.learning] calibrate`): before the
/// run the muscles are vented and the sensors read, with the faults in force at t = 0. A reading that
/// is not finite (a sensor out at the start) calibrates nothing; one more than 1 bar off is the
/// controller's `InvalidInput`.
fn calibrate(cfg: &SimConfig, rig: &ScenarioRig, ctrl: &mut AxisController) -> Result<()> {
    let l = &cfg.controller.learning;
    if !(l.enabled && l.calibrate) {
        return Ok(());
    }
    let p_atm = cfg.plant.atmospheric_pressure;
    match rig.vented_reading(CALIBRATION_READINGS, p_atm) {
        Some(p) => ctrl.calibrate_pressure_offsets(p, p_atm),
        None => Ok(()),
    }
}

/// The command in effect and the overrun fault's timing: a late step's command reaches the valves late,
/// and the next step comes when the host is free again (on the inner grid).
#[derive(Debug, Clone, Copy, Default)]
struct StepTiming {
    /// The command in effect.
    cmd: [f64; 2],
    /// A late command and the inner index it takes effect at.
    pending: Option<([f64; 2], usize)>,
    /// The first inner index at which the host can step again.
    free_at: usize,
}

impl StepTiming {
    /// A pending command that is due at inner index `k` takes effect.
    fn deliver(&mut self, k: usize) {
        if let Some((c, at)) = self.pending {
            if k >= at {
                self.cmd = c;
                self.pending = None;
            }
        }
    }

    /// The command `c` of the step at inner index `k`, delayed by `delay` s (an overrun fault; 0: none).
    fn issue(&mut self, k: usize, c: [f64; 2], delay: f64, dt: f64) {
        if delay > 0.0 {
            let q = ((delay / dt) - 1e-9).ceil().max(1.0) as usize;
            self.pending = Some((c, k + q));
            self.free_at = k + q;
        } else {
            self.cmd = c;
            self.free_at = k + 1;
        }
    }
}

/// What steps the loop: the cascade alone, or the supervisor around it.
#[derive(Debug, Clone)]
enum Driver {
    /// The plain cascade; `true` when faults are injected: a refused measurement then keeps the previous
    /// command (what a loop without the supervisor does) instead of ending the run.
    Plain(Box<AxisController>, bool),
    Supervised(Box<Supervisor>),
}

/// The controller of a scenario with its host's timing (see the module doc).
#[derive(Debug, Clone)]
pub struct ControllerHost {
    driver: Driver,
    /// The scenario's faults: those of the controller's host (`nmpc_failure`, `overrun`) are read here.
    faults: FaultInjector,
    timing: StepTiming,
    dt: f64,
}

impl ControllerHost {
    /// The controller of `cfg` on `reference` (the supervisor around it when `[supervisor] enabled`),
    /// its pressure sensors calibrated against `rig` vented when `[controller.learning] calibrate`.
    pub fn new(cfg: &SimConfig, reference: Reference, rig: &ScenarioRig) -> Result<Self> {
        let mut ctrl = AxisController::new(cfg.controller.clone(), reference)?;
        calibrate(cfg, rig, &mut ctrl)?;
        let faults = rig.faults().clone();
        let driver = if cfg.supervisor.enabled {
            Driver::Supervised(Box::new(Supervisor::with_controller(cfg.supervisor, ctrl)?))
        } else {
            Driver::Plain(Box::new(ctrl), !faults.is_empty())
        };
        Ok(ControllerHost {
            driver,
            faults,
            timing: StepTiming::default(),
            dt: cfg.controller.inner_sample_time,
        })
    }

    /// The start from the first measurement.
    pub fn reset(&mut self, meas: [f64; 4]) -> Result<()> {
        match &mut self.driver {
            Driver::Plain(c, _) => c.reset(meas),
            Driver::Supervised(s) => s.reset(meas),
        }
    }

    /// Inner sample `k` with its measurement (see the module doc). Returns the step's wall-clock time,
    /// ns, when the controller stepped (None while an overrun keeps the host busy). On an error the
    /// command and its timing are as they were (the cascade's own rule keeps it as it was too).
    pub fn sample(&mut self, k: usize, meas: [f64; 4]) -> Result<Option<u64>> {
        let t = k as f64 * self.dt;
        let mut timing = self.timing;
        timing.deliver(k);
        if !self.faults.is_empty() {
            let on = self.faults.nmpc_failure(t);
            match &mut self.driver {
                Driver::Plain(c, _) => c.set_nmpc_fault(on),
                Driver::Supervised(s) => s.set_nmpc_fault(on),
            }
        }
        let mut stepped = None;
        if k >= timing.free_at {
            let clock = Instant::now();
            let c = match &mut self.driver {
                Driver::Plain(c, tolerant) => {
                    c.skip_to(k as u64);
                    match c.step(t, meas) {
                        Ok(cmd) => cmd,
                        Err(Error::InvalidInput { .. }) | Err(Error::Solver { .. })
                            if *tolerant =>
                        {
                            timing.cmd
                        }
                        Err(e) => return Err(e),
                    }
                }
                Driver::Supervised(s) => s.step(t, meas)?,
            };
            stepped = Some(clock.elapsed().as_nanos() as u64);
            timing.issue(k, c, self.faults.overrun(t), self.dt);
        }
        self.timing = timing;
        Ok(stepped)
    }

    /// The command in effect.
    pub fn command(&self) -> [f64; 2] {
        self.timing.cmd
    }

    /// The cascade.
    pub fn controller(&self) -> &AxisController {
        match &self.driver {
            Driver::Plain(c, _) => c,
            Driver::Supervised(s) => s.controller(),
        }
    }

    /// The supervisor (None without it).
    pub fn supervisor(&self) -> Option<&Supervisor> {
        match &self.driver {
            Driver::Plain(..) => None,
            Driver::Supervised(s) => Some(s),
        }
    }

    /// The supervisor's status (None without it).
    pub fn status(&self) -> Option<Status> {
        self.supervisor().map(Supervisor::status)
    }

    /// The supervisor's level (0 without it).
    pub fn level(&self) -> u8 {
        self.supervisor().map_or(0, Supervisor::level)
    }
}
