//! Parameters of the sensors' noise (`[sensors]`); the noise itself is `crate::sensors`.

use crate::error::Result;
use crate::limits::check;

/// Noise standard deviations of the four measurements.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SensorParams {
    /// Position noise, m.
    pub position_noise: f64,
    /// Velocity noise, m/s.
    pub velocity_noise: f64,
    /// Pressure noise, Pa.
    pub pressure_noise: f64,
    /// Seed of the noise generator.
    pub seed: u64,
}

impl SensorParams {
    /// Noise-free sensors, seed 0.
    pub const NONE: SensorParams = SensorParams {
        position_noise: 0.0,
        velocity_noise: 0.0,
        pressure_noise: 0.0,
        seed: 0,
    };

    /// Checks every field (ranges of the schema).
    pub fn validated(self) -> Result<Self> {
        check("sensors.position_noise", self.position_noise)?;
        check("sensors.velocity_noise", self.velocity_noise)?;
        check("sensors.pressure_noise", self.pressure_noise)?;
        Ok(self)
    }
}
