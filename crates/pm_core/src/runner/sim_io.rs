//! The simulated rig ([`crate::sim_rig::SimRig`]) as the runner's IO: each read is the rig's measurement,
//! each write advances it by one sample time with the same code as `simulate`, so a run that is not paced
//! reproduces `simulate` sample for sample.

use super::io::Io;
use crate::error::Result;
use crate::plant::Plant;
use crate::scenario::SimConfig;
use crate::sim_rig::SimRig;
use crate::trajectory::Reference;

/// A simulated plant in the loop.
#[derive(Debug, Clone)]
pub struct SimIo {
    rig: SimRig,
    realtime: bool,
}

impl SimIo {
    /// The simulated rig of `cfg`, started for the controller's `reference`; `realtime` paces the loop
    /// to the wall clock.
    pub fn new(cfg: &SimConfig, reference: &Reference, realtime: bool) -> Result<Self> {
        Ok(SimIo {
            rig: SimRig::new(cfg, reference)?,
            realtime,
        })
    }

    /// The plant (its true state, end-stop flag).
    pub fn plant(&self) -> &Plant {
        self.rig.plant()
    }
}

impl Io for SimIo {
    fn read(&mut self) -> Result<[f64; 4]> {
        self.rig.measure()
    }

    fn write(&mut self, command: [f64; 2]) -> Result<()> {
        self.rig.advance(command)
    }

    fn paced(&self) -> bool {
        self.realtime
    }

    fn period(&self) -> Option<f64> {
        Some(self.rig.sample_time())
    }
}
