//! What the FMUs compute, one inner sample at a time: the controller side and the rig side of
//! `pm_core::simulation::simulate_with`'s loop, split so that a master in Gauss-Seidel order
//! (controller first, then rig, at the inner sample time) runs that loop's steps in its order.
//!
//! `simulate_with` at inner sample `k` (t = k Dt): the rig's measurement of sample `k`; a command of
//! the overrun fault that is due takes effect; the NMPC fault is set; if the host is free, the
//! controller steps with that measurement (the reset first, at k = 0) and its command takes effect now
//! or, with an overrun, later; the rig advances with the command in effect. The controller FMU is all but
//! the rig's lines ([`ControllerModel::sample`]); the rig FMU is the rig's ([`RigModel::sample`]): its
//! outputs after a step are the measurement of the next sample.

use crate::variables::Kind;
use pm_core::error::Result;
use pm_core::scenario::SimConfig;
use pm_core::simulation::{ControllerHost, ScenarioRig};
use pm_core::trajectory::Reference;

/// The controller FMU's model: the scenario's cascade (with its supervisor when enabled), the
/// controller's own faults (`nmpc_failure`, `overrun`) of the scenario and the command timing, all
/// `pm_core::simulation::ControllerHost`, the one `simulate` runs.
#[derive(Debug, Clone)]
pub struct ControllerModel {
    host: ControllerHost,
    k: usize,
}

impl ControllerModel {
    /// The model of `cfg` with the reference `reference`; the start-up calibration of the pressure
    /// sensors (with `[controller.learning] calibrate`) reads the scenario's own simulated rig, as
    /// `simulate` does.
    pub fn new(cfg: &SimConfig, reference: &Reference) -> Result<Self> {
        let rig = ScenarioRig::new(cfg, reference)?;
        Ok(ControllerModel {
            host: ControllerHost::new(cfg, reference.clone(), &rig)?,
            k: 0,
        })
    }

    /// The inner sample `k` with the measurement `meas`. On an error the model is as it was, but for
    /// the reset at k = 0 and the cascade's own rule (an error leaves it as it was).
    pub fn sample(&mut self, meas: [f64; 4]) -> Result<()> {
        if self.k == 0 {
            self.host.reset(meas)?;
        }
        self.host.sample(self.k, meas)?;
        self.k += 1;
        Ok(())
    }

    /// The outputs (the order of `variables::CONTROLLER` after the inputs): the command in effect, the
    /// reference, the level and the diagnostics of the last sample stepped (of sample 0 before any).
    pub fn outputs(&self, out: &mut [f64]) {
        let ctrl = self.host.controller();
        let r = ctrl.reference_at(self.k.saturating_sub(1));
        let d = ctrl.diagnostics();
        let cmd = self.host.command();
        let v = [
            cmd[0],
            cmd[1],
            r.x,
            r.p_mean,
            f64::from(self.host.level()),
            d.f_hat,
            d.f_hat_observer,
            d.p_desired[0],
            d.p_desired[1],
            d.nmpc.map_or(0.0, |i| i.error_norm_after),
        ];
        for (o, v) in out.iter_mut().zip(v) {
            *o = v;
        }
    }
}

/// The rig FMU's model: the scenario's [`ScenarioRig`] (the truth plant from the controller's start
/// state, the measuring chain, the faults on the measurement, the plant and the command).
#[derive(Debug, Clone)]
pub struct RigModel {
    rig: ScenarioRig,
    meas: [f64; 4],
}

impl RigModel {
    /// The rig of `cfg`, its measurement of sample 0 read.
    pub fn new(cfg: &SimConfig, reference: &Reference) -> Result<Self> {
        let mut rig = ScenarioRig::new(cfg, reference)?;
        let meas = rig.measure()?;
        Ok(RigModel { rig, meas })
    }

    /// One inner sample with the command `cmd`, then the measurement of the next sample. On an error
    /// of the advance the rig is as it was (`ScenarioRig::advance` is all or nothing); one of the next
    /// measurement leaves the rig advanced (the instance then refuses to go on).
    pub fn sample(&mut self, cmd: [f64; 2]) -> Result<()> {
        self.rig.advance(cmd)?;
        self.meas = self.rig.measure()?;
        Ok(())
    }

    /// The outputs (the order of `variables::RIG` after the inputs).
    pub fn outputs(&self, out: &mut [f64]) {
        let s = self.rig.plant().state();
        let v = [
            self.meas[0],
            self.meas[1],
            self.meas[2],
            self.meas[3],
            s[0],
            s[1],
            s[2],
            s[3],
            s[4],
            s[5],
        ];
        for (o, v) in out.iter_mut().zip(v) {
            *o = v;
        }
    }
}

/// The model of one FMU.
#[derive(Debug, Clone)]
pub enum Model {
    /// The controller FMU's.
    Controller(Box<ControllerModel>),
    /// The rig FMU's.
    Rig(Box<RigModel>),
}

impl Model {
    /// The model of `kind` for the scenario `cfg` and its trajectory's moves.
    pub fn new(kind: Kind, cfg: &SimConfig, reference: &Reference) -> Result<Self> {
        Ok(match kind {
            Kind::Controller => Model::Controller(Box::new(ControllerModel::new(cfg, reference)?)),
            Kind::Rig => Model::Rig(Box::new(RigModel::new(cfg, reference)?)),
        })
    }

    /// One inner sample with the inputs `u` (the kind's inputs, in order).
    pub fn sample(&mut self, u: &[f64]) -> Result<()> {
        match self {
            Model::Controller(c) => c.sample([u[0], u[1], u[2], u[3]]),
            Model::Rig(r) => r.sample([u[0], u[1]]),
        }
    }

    /// The outputs into `out`.
    pub fn outputs(&self, out: &mut [f64]) {
        match self {
            Model::Controller(c) => c.outputs(out),
            Model::Rig(r) => r.outputs(out),
        }
    }
}
