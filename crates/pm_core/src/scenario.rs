//! One closed-loop experiment as the core runs it ([`SimConfig`], a scenario file resolved): the truth
//! plant and its sensors, the measuring chain's effects, the controller, the supervisor, the faults, the
//! run's length and what is recorded, with the bounds of the work and memory a run may take.

use crate::cascade::CascadeConfig;
use crate::error::{Error, Result};
use crate::faults::Fault;
use crate::limits::{check, sample_count, MAX_RECORDS};
use crate::params::{LoopEffects, PlantParams, SensorParams};
use crate::supervisor::SupervisorConfig;

/// One closed-loop experiment.
#[derive(Debug, Clone, PartialEq)]
pub struct SimConfig {
    /// The truth plant.
    pub plant: PlantParams,
    /// Its sensors.
    pub sensors: SensorParams,
    /// The controller.
    pub controller: CascadeConfig,
    /// Simulated time, s.
    pub duration: f64,
    /// Interval of the recorded arrays, s: a whole multiple of the inner sample time, or 0 (no arrays).
    pub record_interval: f64,
    /// Sensor delays, quantisation, the velocity reading and the computation delay (all off:
    /// [`LoopEffects::NONE`]).
    pub effects: LoopEffects,
    /// The supervisor (`[supervisor]`; it runs when enabled).
    pub supervisor: SupervisorConfig,
    /// Faults injected into the run (`[[faults]]`).
    pub faults: Vec<Fault>,
}

impl SimConfig {
    /// Number of inner samples and inner samples per record (0: nothing recorded), after checking the
    /// run's bounds: at most 1e8 inner samples and 5e6 records, errors naming `duration` or
    /// `record_interval`.
    pub fn samples(&self) -> Result<(usize, usize)> {
        let dt = self.controller.inner_sample_time;
        let n = sample_count(
            "duration",
            self.duration,
            dt,
            "needs more than 1e8 inner samples (duration / controller.inner_sample_time)",
        )? as f64;
        let ri = check("record_interval", self.record_interval)?;
        if ri == 0.0 {
            return Ok((n as usize, 0));
        }
        let every = ri / dt;
        if every < 1.0 - 1e-9 || (every - every.round()).abs() > 1e-6 * every {
            return Err(Error::invalid(
                "record_interval",
                "must be 0 or a whole multiple of controller.inner_sample_time",
                ri,
            ));
        }
        let every = every.round() as usize;
        if (n / every as f64).ceil() > MAX_RECORDS {
            return Err(Error::invalid(
                "duration",
                "would record more than 5e6 samples: raise record_interval (or set it to 0)",
                self.duration,
            ));
        }
        Ok((n as usize, every))
    }
}
