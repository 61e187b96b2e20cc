//! The simulated plant as the runner's IO: the truth plant and its sensors of a scenario, started as
//! `simulate` starts them (at rest at the reference's start, pressures at the flat equilibrium (47) of
//! the controller's model, spools closed). Each write holds the command over one sample time and
//! advances the plant by it (RK4), so a run that is not paced reproduces `simulate` sample for sample.

use super::Io;
use crate::cascade::{start_state_of, Reference};
use crate::error::Result;
use crate::plant::Plant;
use crate::sensors::Sensors;
use crate::simulation::SimConfig;

/// A simulated plant in the loop.
#[derive(Debug, Clone)]
pub struct SimIo {
    plant: Plant,
    sensors: Sensors,
    dt: f64,
    realtime: bool,
}

impl SimIo {
    /// The plant and sensors of `cfg`, started for the controller's `reference`; `realtime` paces the
    /// loop to the wall clock.
    pub fn new(cfg: &SimConfig, reference: &Reference, realtime: bool) -> Result<Self> {
        cfg.controller.validate()?;
        let mut plant = Plant::new(cfg.plant)?;
        plant.set_state(start_state_of(&cfg.controller.model.axis, reference))?;
        Ok(SimIo {
            plant,
            sensors: Sensors::new(cfg.sensors)?,
            dt: cfg.controller.inner_sample_time,
            realtime,
        })
    }

    /// The plant (its true state, end-stop flag).
    pub fn plant(&self) -> &Plant {
        &self.plant
    }
}

impl Io for SimIo {
    fn read(&mut self) -> Result<[f64; 4]> {
        Ok(self.sensors.measure(&self.plant.state()))
    }

    fn write(&mut self, command: [f64; 2]) -> Result<()> {
        self.plant.step(command[0], command[1], self.dt)
    }

    fn paced(&self) -> bool {
        self.realtime
    }

    fn period(&self) -> Option<f64> {
        Some(self.dt)
    }
}
