//! The simulated plant as the runner's IO: the truth plant, its measurement chain (delays, quantisation,
//! the velocity reading, the computation delay of the scenario's loop effects) and its sensors, started as
//! `simulate` starts them (at rest at the reference's start, pressures at the flat equilibrium (47) of
//! the controller's model, spools closed). Each write advances the plant by one sample time with the
//! same code as `simulate`, so a run that is not paced reproduces `simulate` sample for sample.

use super::Io;
use crate::cascade::{start_state_of, Reference};
use crate::effects::{CommandQueue, MeasurementChain};
use crate::error::Result;
use crate::plant::Plant;
use crate::sensors::Sensors;
use crate::simulation::{advance_sample, SimConfig};

/// A simulated plant in the loop.
#[derive(Debug, Clone)]
pub struct SimIo {
    plant: Plant,
    sensors: Sensors,
    chain: MeasurementChain,
    queue: CommandQueue,
    compute_delay: f64,
    k: usize,
    dt: f64,
    realtime: bool,
}

impl SimIo {
    /// The plant, measurement chain and sensors of `cfg`, started for the controller's `reference`;
    /// `realtime` paces the loop to the wall clock.
    pub fn new(cfg: &SimConfig, reference: &Reference, realtime: bool) -> Result<Self> {
        cfg.controller.validate()?;
        let dt = cfg.controller.inner_sample_time;
        let mut plant = Plant::new(cfg.plant)?;
        plant.set_state(start_state_of(&cfg.controller.model.axis, reference))?;
        let chain = MeasurementChain::new(
            cfg.effects,
            dt,
            cfg.plant.integration_step,
            &plant.state(),
            cfg.plant.atmospheric_pressure,
        )?;
        Ok(SimIo {
            plant,
            sensors: Sensors::new(cfg.sensors)?,
            chain,
            queue: CommandQueue::new(cfg.effects.compute_delay, dt),
            compute_delay: cfg.effects.compute_delay,
            k: 0,
            dt,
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
        let s = self.plant.state();
        self.chain
            .measure(self.k as f64 * self.dt, &s, &mut self.sensors)
    }

    fn write(&mut self, command: [f64; 2]) -> Result<()> {
        advance_sample(
            &mut self.plant,
            &mut self.chain,
            &mut self.queue,
            self.compute_delay,
            self.k,
            self.dt,
            command,
        )?;
        self.k += 1;
        Ok(())
    }

    fn paced(&self) -> bool {
        self.realtime
    }

    fn period(&self) -> Option<f64> {
        Some(self.dt)
    }
}
