//! The cascade's settings (`[controller]`): the NMPC's, the pressure loops', the observer's, the inner
//! sample time and the controller's model, and how the desired pressures are formed between NMPC samples.

use crate::error::{positive, Error, Result};
use crate::learning::{LearningConfig, Model, OnlineEstimator};
use crate::limits::{check_horizon, Section};
use crate::nmpc::{check_friction, NmpcConfig};
use crate::observer::{DisturbanceObserver, ObserverEstimate};
use crate::params::{HysteresisParams, ModelParams, CONTROLLER_HYSTERESIS};
use crate::pressure::PressureOptions;

/// How the desired pressures of the inner loops are formed between two NMPC samples.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum PressureReference {
    /// The default: from the applied input `u_1` toward the next one `u_2` of the improved horizon,
    /// `p_d(t) = u_1 + (t - t_k)(u_2 - u_1)/t_s`, with the rate `(u_2 - u_1)/t_s` in the feedforward (16).
    #[default]
    Ramp,
    /// The applied input held over the sample, `p_d = u_1`, `dp_d/dt = 0`: exactly what the NMPC model's
    /// zero-order hold assumes (an option of pm-axis; better for long samples).
    Hold,
}

impl PressureReference {
    /// The scenario name.
    pub fn name(self) -> &'static str {
        match self {
            PressureReference::Ramp => "ramp",
            PressureReference::Hold => "hold",
        }
    }

    /// From the scenario name (`"ramp"` | `"hold"`).
    pub fn from_name(name: &str) -> Result<Self> {
        match name {
            "ramp" => Ok(PressureReference::Ramp),
            "hold" => Ok(PressureReference::Hold),
            _ => Err(Error::invalid(
                "controller.pressure_reference",
                "must be \"ramp\" or \"hold\"",
                f64::NAN,
            )),
        }
    }
}

/// Settings of the whole cascade.
#[derive(Debug, Clone, PartialEq)]
pub struct CascadeConfig {
    /// The outer loop.
    pub nmpc: NmpcConfig,
    /// Inner sample time Dt, s (`controller.inner_sample_time`); t_s is a whole multiple of it.
    pub inner_sample_time: f64,
    /// The pressure loops.
    pub pressure: PressureOptions,
    /// Disturbance compensation on (`controller.observer`).
    pub observer: bool,
    /// Observer bandwidth lambda, 1/s (`controller.observer_bandwidth`).
    pub observer_bandwidth: f64,
    /// Desired pressures between NMPC samples (`controller.pressure_reference`).
    pub pressure_reference: PressureReference,
    /// Which Euler form of the observer a sample uses (`controller.observer_estimate`).
    pub observer_estimate: ObserverEstimate,
    /// The controller's model of the axis, valves, supply and friction (`[controller.model]`; its valve
    /// time constant is not used). Its friction, if any, enters the flat inputs (47), the NMPC's prediction
    /// model and the observer, smoothed at zero velocity.
    pub model: ModelParams,
    /// The hysteresis of the controller's force model (`controller.model.hysteresis`; None: none).
    pub hysteresis: Option<HysteresisParams>,
    /// Online learning of the model (`[controller.learning]`; off by default).
    pub learning: LearningConfig,
}

impl Default for CascadeConfig {
    fn default() -> Self {
        CascadeConfig {
            nmpc: NmpcConfig::default(),
            inner_sample_time: 1e-3,
            pressure: PressureOptions::default(),
            observer: true,
            observer_bandwidth: 60.0,
            pressure_reference: PressureReference::Ramp,
            observer_estimate: ObserverEstimate::AfterUpdate,
            model: ModelParams::NOMINAL,
            hysteresis: None,
            learning: LearningConfig::OFF,
        }
    }
}

impl CascadeConfig {
    /// Number of inner samples per NMPC sample, after checking that t_s is a whole multiple of Dt.
    pub fn ratio(&self) -> Result<usize> {
        let dt = positive("controller.inner_sample_time", self.inner_sample_time)?;
        let ts = positive("controller.sample_time", self.nmpc.sample_time)?;
        let r = ts / dt;
        if r < 1.0 - 1e-9 || (r - r.round()).abs() > 1e-6 {
            return Err(Error::invalid(
                "controller.sample_time",
                "must be a whole multiple of controller.inner_sample_time",
                ts,
            ));
        }
        Ok(r.round() as usize)
    }

    /// The pressure-loop options with the controller model's valve and supply.
    pub fn pressure_options(&self) -> PressureOptions {
        PressureOptions {
            valve: self.model.valve,
            supply_pressure: self.model.supply_pressure,
            ..self.pressure
        }
    }

    /// Checks every setting by building the parts once.
    pub fn validate(&self) -> Result<()> {
        self.ratio()?;
        self.model.validate(Section::ControllerModel)?;
        if let Some(f) = &self.model.friction {
            check_friction(f, self.nmpc.sample_time, self.model.axis.mass)?;
        }
        check_horizon(self.nmpc.horizon, self.nmpc.sample_time)?;
        self.nmpc.validate()?;
        self.pressure_options().validate()?;
        DisturbanceObserver::new(
            self.model.axis,
            self.observer_bandwidth,
            self.inner_sample_time,
        )?;
        if let Some(h) = self.hysteresis {
            h.validated_at(&CONTROLLER_HYSTERESIS)?;
        }
        if self.learning.enabled {
            let start = Model {
                axis: self.model.axis,
                friction: self.model.friction,
                hysteresis: self.hysteresis,
            };
            OnlineEstimator::new(
                self.learning,
                &start,
                self.inner_sample_time,
                self.nmpc.sample_time,
            )?;
        } else {
            self.learning.validate(self.inner_sample_time)?;
        }
        Ok(())
    }
}
