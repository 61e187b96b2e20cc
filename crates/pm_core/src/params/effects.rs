//! Parameters of the rig's effects that the paper's model (1)-(5) leaves out (docs/effects.md): the
//! muscles' force hysteresis (`plant.hysteresis`), the supply reservoirs (`plant.supply_reservoir`) and
//! the measuring and computing chain (delays, quantisation, velocity reading, computation delay). The
//! physics that uses them is in `crate::effects`; the ranges are those of `crate::limits`.

use crate::error::{Error, Result};
use crate::limits::check;

/// Largest number of elements per muscle (fixed storage, no allocation).
pub const MAX_ELEMENTS: usize = 64;

/// Parameters of the hysteresis of each muscle (`plant.hysteresis`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HysteresisParams {
    /// Slip force of all elements together, N, at `reference_pressure` (half the saturated loop's height).
    pub force: f64,
    /// Contraction over which the loop saturates (largest break-away deflection), m.
    pub deflection: f64,
    /// Number of elements `N`.
    pub elements: usize,
    /// Gauge pressure at which the slip force is `force`, Pa.
    pub reference_pressure: f64,
}

impl HysteresisParams {
    /// The schema's defaults.
    pub const DEFAULT: HysteresisParams = HysteresisParams {
        force: 25.0,
        deflection: 5e-3,
        elements: 8,
        reference_pressure: 5e5,
    };

    /// Checks every field against the schema's ranges (the keys of `plant.hysteresis`).
    pub fn validated(self) -> Result<Self> {
        self.validated_at(&PLANT_HYSTERESIS)
    }

    /// Checks every field against the schema's ranges, errors naming the keys `keys`
    /// ([`PLANT_HYSTERESIS`] or [`CONTROLLER_HYSTERESIS`]).
    pub fn validated_at(self, keys: &HysteresisKeys) -> Result<Self> {
        check(keys.force, self.force)?;
        check(keys.deflection, self.deflection)?;
        check(keys.elements, self.elements as f64)?;
        check(keys.reference_pressure, self.reference_pressure)?;
        if self.elements > MAX_ELEMENTS {
            return Err(Error::invalid(
                keys.elements,
                "at most 64 elements",
                self.elements as f64,
            ));
        }
        Ok(self)
    }
}

/// The scenario keys of a hysteresis table.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct HysteresisKeys {
    /// The slip force's key.
    pub force: &'static str,
    /// The deflection's key.
    pub deflection: &'static str,
    /// The element count's key.
    pub elements: &'static str,
    /// The reference pressure's key.
    pub reference_pressure: &'static str,
}

/// The keys of `plant.hysteresis`.
pub const PLANT_HYSTERESIS: HysteresisKeys = HysteresisKeys {
    force: "plant.hysteresis.force",
    deflection: "plant.hysteresis.deflection",
    elements: "plant.hysteresis.elements",
    reference_pressure: "plant.hysteresis.reference_pressure",
};

/// The keys of `controller.model.hysteresis`.
pub const CONTROLLER_HYSTERESIS: HysteresisKeys = HysteresisKeys {
    force: "controller.model.hysteresis.force",
    deflection: "controller.model.hysteresis.deflection",
    elements: "controller.model.hysteresis.elements",
    reference_pressure: "controller.model.hysteresis.reference_pressure",
};

/// Parameters of each supply reservoir (`plant.supply_reservoir`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReservoirParams {
    /// Volume V_R, m^3.
    pub volume: f64,
    /// Conductance G of the line from the supply, kg/(s Pa).
    pub line_conductance: f64,
    /// Polytropic exponent n_R (1: isothermal).
    pub polytropic_exponent: f64,
}

impl ReservoirParams {
    /// The schema's defaults.
    pub const DEFAULT: ReservoirParams = ReservoirParams {
        volume: 2e-3,
        line_conductance: 2e-7,
        polytropic_exponent: 1.0,
    };

    /// Checks every field against the schema's ranges.
    pub fn validated(self) -> Result<Self> {
        check("plant.supply_reservoir.volume", self.volume)?;
        check(
            "plant.supply_reservoir.line_conductance",
            self.line_conductance,
        )?;
        check(
            "plant.supply_reservoir.polytropic_exponent",
            self.polytropic_exponent,
        )?;
        Ok(self)
    }
}

/// The plant's own effects (`plant.hysteresis`, `plant.supply_reservoir`).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PlantEffects {
    /// Force hysteresis of each muscle (None: none).
    pub hysteresis: Option<HysteresisParams>,
    /// One supply reservoir per valve (None: the supply pressure is constant).
    pub reservoir: Option<ReservoirParams>,
}

impl PlantEffects {
    /// No effect.
    pub const NONE: PlantEffects = PlantEffects {
        hysteresis: None,
        reservoir: None,
    };

    /// Checks every field.
    pub fn validate(&self) -> Result<()> {
        if let Some(h) = self.hysteresis {
            h.validated()?;
        }
        if let Some(r) = self.reservoir {
            r.validated()?;
        }
        Ok(())
    }
}

/// How the velocity reading is formed (`sensors.velocity`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum VelocitySource {
    /// A velocity sensor: the true velocity (delayed with the position) plus its noise.
    #[default]
    Measured,
    /// Derived from the quantised encoder reading, as a rig without a velocity sensor does: the
    /// backward difference over the inner sample time, through a first-order filter
    /// (`sensors.velocity_filter`).
    Encoder,
}

impl VelocitySource {
    /// From the scenario's name.
    pub fn from_name(name: &str) -> Result<Self> {
        match name {
            "measured" => Ok(VelocitySource::Measured),
            "encoder" => Ok(VelocitySource::Encoder),
            _ => Err(Error::invalid(
                "sensors.velocity",
                "must be \"measured\" or \"encoder\"",
                f64::NAN,
            )),
        }
    }
}

/// The measuring and computing chain's effects.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LoopEffects {
    /// Delay of the position (and velocity) reading, s.
    pub position_delay: f64,
    /// Delay of both pressure readings, s.
    pub pressure_delay: f64,
    /// Encoder resolution, m (0: not quantised).
    pub position_resolution: f64,
    /// Step of the pressure converter, Pa (0: not quantised).
    pub pressure_resolution: f64,
    /// How the velocity reading is formed.
    pub velocity: VelocitySource,
    /// Time constant of the encoder velocity's first-order filter, s (0: no filter).
    pub velocity_filter: f64,
    /// Valve commands take effect this long after the measurement they were computed from, s.
    pub compute_delay: f64,
}

impl LoopEffects {
    /// No effect.
    pub const NONE: LoopEffects = LoopEffects {
        position_delay: 0.0,
        pressure_delay: 0.0,
        position_resolution: 0.0,
        pressure_resolution: 0.0,
        velocity: VelocitySource::Measured,
        velocity_filter: 0.0,
        compute_delay: 0.0,
    };

    /// Checks every field against the schema's ranges.
    pub fn validated(self) -> Result<Self> {
        check("sensors.position_delay", self.position_delay)?;
        check("sensors.pressure_delay", self.pressure_delay)?;
        check("sensors.position_resolution", self.position_resolution)?;
        check("sensors.pressure_resolution", self.pressure_resolution)?;
        check("sensors.velocity_filter", self.velocity_filter)?;
        check("controller.compute_delay", self.compute_delay)?;
        Ok(self)
    }

    /// True if a delayed reading needs the plant's history.
    pub fn delays(&self) -> bool {
        self.position_delay > 0.0 || self.pressure_delay > 0.0
    }
}
