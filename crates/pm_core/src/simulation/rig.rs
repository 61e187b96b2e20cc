//! The simulated rig of a scenario with its `[[faults]]` and its metrics: the one step sequence of
//! `simulation::simulate` and of the C ABI's `pmx_rig`. Each inner sample has one measurement (the
//! measuring chain and sensors of [`SimRig`], then the faults on the measurement) and one command
//! (through the command faults, with the plant faults in force), and at the NMPC samples the metrics
//! take the true state before the move (`metrics`). A sample is all or nothing: an advance that fails
//! changes nothing.

use crate::error::Result;
use crate::faults::FaultInjector;
use crate::metrics::{errors, Metrics, MetricsAccumulator};
use crate::plant::{check_command, Plant};
use crate::scenario::SimConfig;
use crate::sim_rig::SimRig;
use crate::trajectory::Reference;

/// A scenario's simulated rig, faults and metrics on the inner grid.
#[derive(Debug, Clone)]
pub struct ScenarioRig {
    rig: SimRig,
    faults: FaultInjector,
    reference: Reference,
    acc: MetricsAccumulator,
    ratio: usize,
    k: usize,
    /// The measurement of sample `k` once read (a sample has one measurement).
    measured: Option<[f64; 4]>,
}

impl ScenarioRig {
    /// The rig, faults and metrics of `cfg`, started for the controller's `reference` (the metrics
    /// are taken against it).
    pub fn new(cfg: &SimConfig, reference: &Reference) -> Result<Self> {
        let dt = cfg.controller.inner_sample_time;
        Ok(ScenarioRig {
            rig: SimRig::new(cfg, reference)?,
            faults: FaultInjector::new(&cfg.faults, dt, cfg.plant)?,
            reference: reference.clone(),
            acc: MetricsAccumulator::new(cfg.duration),
            ratio: cfg.controller.ratio()?,
            k: 0,
            measured: None,
        })
    }

    /// The index of the current sample.
    pub fn sample(&self) -> usize {
        self.k
    }

    /// The time of the current sample, s.
    pub fn time(&self) -> f64 {
        self.k as f64 * self.rig.sample_time()
    }

    /// The inner sample time, s.
    pub fn sample_time(&self) -> f64 {
        self.rig.sample_time()
    }

    /// The truth plant.
    pub fn plant(&self) -> &Plant {
        self.rig.plant()
    }

    /// The scenario's faults (the controller's own, `nmpc_failure` and `overrun`, are for the loop to
    /// inject).
    pub fn faults(&self) -> &FaultInjector {
        &self.faults
    }

    /// The measurement `(x_S, v_S, p_l, p_r)` of the current sample: the measuring chain and sensors,
    /// then the active faults. Calling again before [`ScenarioRig::advance`] gives the same values.
    pub fn measure(&mut self) -> Result<[f64; 4]> {
        if let Some(m) = self.measured {
            return Ok(m);
        }
        let clean = self.rig.measure()?;
        let m = if self.faults.is_empty() {
            clean
        } else {
            self.faults.measure(self.time(), clean)
        };
        self.measured = Some(m);
        Ok(m)
    }

    /// Applies the spool commands `cmd` (through the command and plant faults) for one inner sample and
    /// moves to the next; at NMPC samples the metrics take the true state before the move. Reads the
    /// sample's measurement first if the caller did not (the chain and the noise advance once per
    /// sample). On an error the rig is as it was (its measurement read, if it was not).
    pub fn advance(&mut self, cmd: [f64; 2]) -> Result<()> {
        check_command("command[0]", cmd[0])?;
        check_command("command[1]", cmd[1])?;
        self.measure()?;
        let t = self.time();
        let s = self.rig.plant().state();
        if self.faults.is_empty() {
            self.rig.advance(cmd)?;
        } else {
            let effects = self.faults.plant_effects(t);
            self.rig
                .advance_with(self.faults.command(t, cmd), Some(effects))?;
        }
        if self.k % self.ratio == 0 {
            let r = self.reference.at(self.k);
            self.acc.add(t, errors(&s, r.x, r.p_mean));
        }
        self.k += 1;
        self.measured = None;
        Ok(())
    }

    /// What the pressure sensors read with both muscles vented, averaged over `n` readings, with the
    /// faults in force at t = 0: the start-up calibration's reading (its noise from a stream of its own).
    /// `None` when a reading is not finite (a sensor out at the start).
    pub fn vented_reading(&self, n: usize, p_atm: f64) -> Option<[f64; 2]> {
        let [p_l, p_r] = self.rig.vented_reading(n, p_atm);
        let y = self.faults.static_effects(0.0, [0.0, 0.0, p_l, p_r]);
        (y[2].is_finite() && y[3].is_finite()).then_some([y[2], y[3]])
    }

    /// The metrics so far (`docs/metrics.md`), from the true state at the NMPC samples; the supervisor's
    /// figures are the loop's to add.
    pub fn metrics(&self) -> Metrics {
        self.acc.finish(self.rig.plant().end_stop_hit())
    }
}
