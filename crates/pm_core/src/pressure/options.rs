//! The options of the pressure loops (`[controller]` keys `lukes_degree`, `pressure_bandwidth`,
//! `pressure_weights`, `pressure_law`): how the weights (15) are chosen and which law runs.

use super::coupled;
use crate::consts::P_SUP;
use crate::error::Result;
use crate::limits::{check, check_in, Section};
use crate::params::ValveParams;

/// Default degree of the Lukes law (the paper: 3).
pub const DEFAULT_LUKES_DEGREE: usize = 3;
/// Default bandwidth of the linearised pressure loop, 1/s.
pub const DEFAULT_PRESSURE_BANDWIDTH: f64 = 80.0;

/// How the weights (15) are chosen.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum PressureTuning {
    /// Bandwidth sigma (1/s) of the linearised loop at every operating point:
    /// `r_p = 1`, `q_p = (sigma^2 - f_1^2) / g_0^2`.
    Bandwidth(f64),
    /// Constant weights for pressure in bar and `u` in bar m^3/s.
    Weights {
        /// State weight q_p (> 0).
        q: f64,
        /// Input weight r_p (> 0).
        r: f64,
    },
}

/// Which feedback law the two pressure loops use.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum PressureLaw {
    /// The paper's two scheduled scalar laws (13)-(15) with the feedforward (16) (default).
    #[default]
    Scalar,
    /// One coupled law for both loops from the multivariable Lukes method in error coordinates, with
    /// the bandwidth `mean_bandwidth` (1/s) for the mean-pressure error and `difference_bandwidth` for
    /// the pressure-difference error (see [`CoupledLaw`]); its degree is `lukes_degree` (`<= 7`). The
    /// scalar laws are still scheduled (and their tuning checked) but not applied.
    Coupled {
        /// Bandwidth sigma_M of the mean-pressure error, 1/s.
        mean_bandwidth: f64,
        /// Bandwidth sigma_D of the pressure-difference error, 1/s.
        difference_bandwidth: f64,
    },
}

/// Options of the pressure controller (the `[controller]` keys `lukes_degree`, `pressure_bandwidth`,
/// `pressure_weights`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PressureOptions {
    /// Degree K of the Lukes law, `1..=MAX_DEGREE` (default 3).
    pub lukes_degree: usize,
    /// Weights of (15) (default: bandwidth 80 1/s).
    pub tuning: PressureTuning,
    /// Use the measured velocity in the scheduling and the motion term of (16) (default true). Off:
    /// scheduling at `v_S = 0` and no motion term (for comparisons).
    pub motion_terms: bool,
    /// Supply pressure of the controller's valve model, Pa (`controller.model.supply_pressure`,
    /// default 7e5).
    pub supply_pressure: f64,
    /// The controller's valve model (`controller.model.valve`; its time constant is not used: the
    /// inverse valve characteristic is static).
    pub valve: ValveParams,
    /// The feedback law (default: the paper's scalar laws).
    pub law: PressureLaw,
}

impl Default for PressureOptions {
    fn default() -> Self {
        PressureOptions {
            lukes_degree: DEFAULT_LUKES_DEGREE,
            tuning: PressureTuning::Bandwidth(DEFAULT_PRESSURE_BANDWIDTH),
            motion_terms: true,
            supply_pressure: P_SUP,
            valve: ValveParams::NOMINAL,
            law: PressureLaw::Scalar,
        }
    }
}

impl PressureOptions {
    /// Checks every field (ranges of the schema; errors name the `controller` keys).
    pub fn validate(&self) -> Result<()> {
        check("controller.lukes_degree", self.lukes_degree as f64)?;
        match self.tuning {
            PressureTuning::Bandwidth(s) => {
                check("controller.pressure_bandwidth", s)?;
            }
            PressureTuning::Weights { q, r } => {
                check("controller.pressure_weights.q", q)?;
                check("controller.pressure_weights.r", r)?;
            }
        }
        if let PressureLaw::Coupled {
            mean_bandwidth,
            difference_bandwidth,
        } = self.law
        {
            coupled::check_options(mean_bandwidth, difference_bandwidth, self.lukes_degree)?;
        }
        check_in(
            Section::ControllerModel,
            "supply_pressure",
            self.supply_pressure,
        )?;
        self.valve.validate(Section::ControllerModel)?;
        Ok(())
    }
}
