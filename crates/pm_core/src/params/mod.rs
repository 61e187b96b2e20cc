//! Parameter sets of the model (1)-(5): the datasheet muscles, the martens map and the rig, validated at
//! construction.
//!
//! The axis model (volume (2), force (4), mass and gas constants) is shared by the truth plant and the
//! controller; the plant adds the valve (ISO 6358), friction on the guideways and the end stops.
//! Field names in errors are the scenario key paths of the section the values came from (`plant.mass`,
//! `controller.model.force_map.fbar`, ...); the ranges are those of [`crate::limits`].

mod effects;
mod sensors;

pub use effects::{
    HysteresisKeys, HysteresisParams, LoopEffects, PlantEffects, ReservoirParams, VelocitySource,
    CONTROLLER_HYSTERESIS, MAX_ELEMENTS, PLANT_HYSTERESIS,
};
pub use sensors::SensorParams;

use crate::consts::{DL_MAX, GAS_CONSTANT, POLYTROPIC_EXPONENT, P_ATM, P_SUP, RHO0, T0};
use crate::error::{non_negative, positive, Error, Result};
use crate::limits::{check, check_in, Section};
use crate::poly::Cubic;

/// Force characteristic (4): `F = Fbar(dl) * p - f(dl)`, p absolute in Pa, dl in m.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ForceMap {
    /// `Fbar(dl)`, coefficients in m^(2-k).
    pub fbar: Cubic,
    /// `f(dl)`, coefficients in N/m^k.
    pub f: Cubic,
}

impl ForceMap {
    /// The datasheet map: the controller's model.
    pub const DATASHEET: ForceMap = ForceMap {
        fbar: Cubic([2.5386e-3, -3.2732e-3, -1.9008e-2, 3.8435e-2]),
        f: Cubic([267.9, 3646.5, -23010.0, 38763.0]),
    };
    /// The `martens` map: a measured map of another muscle of the same class (the "rig").
    pub const MARTENS: ForceMap = ForceMap {
        fbar: Cubic([2.73691e-3, -6.08237e-3, -1.012903e-2, 3.714008e-2]),
        f: Cubic([283.774, 5621.918, -41205.699, 84176.565]),
    };

    /// Unclipped force (4) at contraction `dl` and absolute pressure `p`.
    #[inline(always)]
    pub fn force(&self, dl: f64, p: f64) -> f64 {
        self.fbar.eval(dl) * p - self.f.eval(dl)
    }

    /// Checks finiteness and `Fbar > 0` on `[0, dl_max]`; errors name `section`'s keys.
    pub fn validate(&self, section: Section, dl_max: f64) -> Result<()> {
        let (fbar, f) = (section.path("force_map.fbar"), section.path("force_map.f"));
        if !self.fbar.is_finite() {
            return Err(Error::invalid(
                fbar,
                "coefficients must be finite",
                f64::NAN,
            ));
        }
        if !self.f.is_finite() {
            return Err(Error::invalid(f, "coefficients must be finite", f64::NAN));
        }
        let m = self.fbar.min_on(0.0, dl_max);
        if m <= 0.0 {
            return Err(Error::invalid(
                fbar,
                "Fbar must be > 0 on [0, dl_max = 0.31 m]",
                m,
            ));
        }
        Ok(())
    }
}

/// Volume characteristic (2): `V = A(dl) * (b0 + b1 p)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VolumeMap {
    /// `A(dl)`, coefficients a0..a3 in m^3, m^2, m, 1.
    pub a: Cubic,
    /// Dimensionless constant part.
    pub b0: f64,
    /// Pressure dependence, 1/Pa.
    pub b1: f64,
}

impl VolumeMap {
    /// The identified volume map of the paper's muscles.
    pub const NOMINAL: VolumeMap = VolumeMap {
        a: Cubic([4.886e-4, 2.620e-3, -2.822e-3, -3.786e-4]),
        b0: 0.99,
        b1: 1.0e-7,
    };

    /// Checks finiteness, the ranges of b0 and b1, and `A > 0` on `[0, dl_max]`.
    pub fn validate(&self, section: Section, dl_max: f64) -> Result<()> {
        let a = section.path("volume_map.a");
        if !self.a.is_finite() {
            return Err(Error::invalid(a, "coefficients must be finite", f64::NAN));
        }
        check_in(section, "volume_map.b0", self.b0)?;
        check_in(section, "volume_map.b1", self.b1)?;
        let amin = self.a.min_on(0.0, dl_max);
        if amin <= 0.0 {
            return Err(Error::invalid(
                a,
                "A(dl) must be > 0 on [0, dl_max = 0.31 m]",
                amin,
            ));
        }
        Ok(())
    }
}

/// The axis model shared by plant and controller: geometry (1), volume (2), gas (3), force (4), mass (5).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AxisModel {
    /// Carriage mass, kg.
    pub mass: f64,
    /// Polytropic exponent n.
    pub n: f64,
    /// Gas constant R times temperature T0, J/kg.
    pub rt0: f64,
    /// Maximum contraction length (stroke), m.
    pub dl_max: f64,
    /// Volume map (2).
    pub volume: VolumeMap,
    /// Force map (4).
    pub force_map: ForceMap,
}

impl AxisModel {
    /// The controller's model: datasheet map, nominal volume and gas, mass 30 kg.
    pub const NOMINAL: AxisModel = AxisModel {
        mass: 30.0,
        n: POLYTROPIC_EXPONENT,
        rt0: GAS_CONSTANT * T0,
        dl_max: DL_MAX,
        volume: VolumeMap::NOMINAL,
        force_map: ForceMap::DATASHEET,
    };

    /// The nominal model with another mass.
    pub fn nominal_with_mass(mass: f64) -> Result<Self> {
        let m = AxisModel {
            mass,
            ..Self::NOMINAL
        };
        m.validate(Section::ControllerModel)?;
        Ok(m)
    }

    /// Air temperature T0 of the pressure dynamics, K.
    pub fn temperature(&self) -> f64 {
        self.rt0 / GAS_CONSTANT
    }

    /// Checks every field; errors name `section`'s keys.
    pub fn validate(&self, section: Section) -> Result<()> {
        check_in(section, "mass", self.mass)?;
        check_in(section, "polytropic_exponent", self.n)?;
        check_in(section, "temperature", self.temperature())?;
        positive("dl_max", self.dl_max)?;
        self.volume.validate(section, self.dl_max)?;
        self.force_map.validate(section, self.dl_max)
    }
}

/// ISO 6358 valve parameters (the spool lag included).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ValveParams {
    /// Sonic conductance C, m^3/(s Pa).
    pub sonic_conductance: f64,
    /// Critical pressure ratio b, in (0, 1).
    pub critical_ratio: f64,
    /// Spool time constant tau, s (0: no lag).
    pub time_constant: f64,
}

impl ValveParams {
    /// The nominal valve (ISO 6358 parameters of the paper's proportional valves), without lag.
    pub const NOMINAL: ValveParams = ValveParams {
        sonic_conductance: 2.75e-8,
        critical_ratio: 0.3,
        time_constant: 0.0,
    };

    /// Checks every field; errors name `section`'s keys.
    pub fn validate(&self, section: Section) -> Result<()> {
        check_in(section, "valve.sonic_conductance", self.sonic_conductance)?;
        check_in(section, "valve.critical_ratio", self.critical_ratio)?;
        check_in(section, "valve.time_constant", self.time_constant)?;
        Ok(())
    }
}

/// Guideway friction `F_R = d_v v + (F_C + (F_S - F_C) exp(-(v/v_s)^2)) tanh(v/1e-3)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrictionParams {
    /// Coulomb force F_C, N.
    pub coulomb: f64,
    /// Static (breakaway) force F_S, N.
    pub static_force: f64,
    /// Stribeck velocity v_s, m/s.
    pub stribeck_velocity: f64,
    /// Viscous coefficient d_v, N s/m.
    pub viscous: f64,
}

impl FrictionParams {
    /// The rig's guideway friction.
    pub const RIG: FrictionParams = FrictionParams {
        coulomb: 15.0,
        static_force: 20.0,
        stribeck_velocity: 0.02,
        viscous: 50.0,
    };

    /// Checks every field; errors name `section`'s keys.
    pub fn validate(&self, section: Section) -> Result<()> {
        check_in(section, "friction.coulomb", self.coulomb)?;
        check_in(section, "friction.static", self.static_force)?;
        check_in(
            section,
            "friction.stribeck_velocity",
            self.stribeck_velocity,
        )?;
        check_in(section, "friction.viscous", self.viscous)?;
        Ok(())
    }
}

/// The model keys shared by `[plant]` and `[controller.model]`: the axis (force and volume maps, mass,
/// gas), the valves, the friction and the supply.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ModelParams {
    /// Geometry, volume, gas, force map and mass.
    pub axis: AxisModel,
    /// The two valves.
    pub valve: ValveParams,
    /// Guideway friction (None: frictionless).
    pub friction: Option<FrictionParams>,
    /// Supply pressure, Pa (absolute).
    pub supply_pressure: f64,
}

impl ModelParams {
    /// The datasheet model: the controller's default.
    pub const NOMINAL: ModelParams = ModelParams {
        axis: AxisModel::NOMINAL,
        valve: ValveParams::NOMINAL,
        friction: None,
        supply_pressure: P_SUP,
    };

    /// Checks every field; errors name `section`'s keys.
    pub fn validate(&self, section: Section) -> Result<()> {
        self.axis.validate(section)?;
        self.valve.validate(section)?;
        if let Some(fr) = &self.friction {
            fr.validate(section)?;
        }
        check_in(section, "supply_pressure", self.supply_pressure)?;
        Ok(())
    }
}

/// The truth plant's parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlantParams {
    /// Geometry, volume, gas, force map and mass of the true axis.
    pub axis: AxisModel,
    /// The two valves.
    pub valve: ValveParams,
    /// Guideway friction (None: frictionless).
    pub friction: Option<FrictionParams>,
    /// Supply pressure, Pa (absolute).
    pub supply_pressure: f64,
    /// Atmospheric pressure, Pa (absolute).
    pub atmospheric_pressure: f64,
    /// ISO 6358 reference density, kg/m^3.
    pub rho0: f64,
    /// End-stop spring, N/m.
    pub end_stop_stiffness: f64,
    /// End-stop damper, N s/m.
    pub end_stop_damping: f64,
    /// Fixed RK4 step, s.
    pub integration_step: f64,
    /// Hysteresis and supply reservoirs (off in the built-in sets).
    pub effects: PlantEffects,
}

impl PlantParams {
    /// The `nominal` plant: the controller's model, no friction, no lag.
    pub const NOMINAL: PlantParams = PlantParams {
        axis: AxisModel::NOMINAL,
        valve: ValveParams::NOMINAL,
        friction: None,
        supply_pressure: P_SUP,
        atmospheric_pressure: P_ATM,
        rho0: RHO0,
        end_stop_stiffness: 1e6,
        end_stop_damping: 2e3,
        integration_step: 1e-3,
        effects: PlantEffects::NONE,
    };

    /// The `rig` plant: martens map, friction, 3 ms spool lag.
    pub const RIG: PlantParams = PlantParams {
        axis: AxisModel {
            force_map: ForceMap::MARTENS,
            ..AxisModel::NOMINAL
        },
        valve: ValveParams {
            time_constant: 3e-3,
            ..ValveParams::NOMINAL
        },
        friction: Some(FrictionParams::RIG),
        ..PlantParams::NOMINAL
    };

    /// The model keys of this plant.
    pub fn model(&self) -> ModelParams {
        ModelParams {
            axis: self.axis,
            valve: self.valve,
            friction: self.friction,
            supply_pressure: self.supply_pressure,
        }
    }

    /// The nominal plant with the model keys `m`.
    pub fn with_model(m: ModelParams) -> Self {
        PlantParams {
            axis: m.axis,
            valve: m.valve,
            friction: m.friction,
            supply_pressure: m.supply_pressure,
            ..PlantParams::NOMINAL
        }
    }

    /// Checks every field; returns the parameters unchanged if they are valid.
    pub fn validated(self) -> Result<Self> {
        self.model().validate(Section::Plant)?;
        positive("plant.atmospheric_pressure", self.atmospheric_pressure)?;
        if self.supply_pressure <= self.atmospheric_pressure {
            return Err(Error::invalid(
                "plant.supply_pressure",
                "must be above the atmospheric pressure 1e5 Pa",
                self.supply_pressure,
            ));
        }
        positive("rho0", self.rho0)?;
        self.effects.validate()?;
        positive("end_stop_stiffness", self.end_stop_stiffness)?;
        non_negative("end_stop_damping", self.end_stop_damping)?;
        check("plant.integration_step", self.integration_step)?;
        Ok(self)
    }
}

#[cfg(test)]
#[allow(clippy::panic, clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;

    #[test]
    fn builtin_sets_are_valid() {
        assert!(PlantParams::NOMINAL.validated().is_ok());
        assert!(PlantParams::RIG.validated().is_ok());
    }

    fn field_of(r: Result<PlantParams>) -> &'static str {
        match r {
            Err(Error::InvalidInput { field, .. }) => field,
            other => panic!("expected InvalidInput, got {other:?}"),
        }
    }

    #[test]
    fn impossible_values_name_their_field() {
        let mut p = PlantParams::NOMINAL;
        p.axis.mass = 0.0;
        assert_eq!(field_of(p.validated()), "plant.mass");
        let mut p = PlantParams::NOMINAL;
        p.axis.dl_max = -0.1;
        assert_eq!(field_of(p.validated()), "dl_max");
        let mut p = PlantParams::NOMINAL;
        p.supply_pressure = 1e5;
        assert_eq!(field_of(p.validated()), "plant.supply_pressure");
        let mut p = PlantParams::NOMINAL;
        p.valve.time_constant = -1e-3;
        assert_eq!(field_of(p.validated()), "plant.valve.time_constant");
        let mut p = PlantParams::NOMINAL;
        p.axis.force_map.fbar = Cubic([1e-3, -1e-2, 0.0, 0.0]); // zero at dl = 0.1
        assert_eq!(field_of(p.validated()), "plant.force_map.fbar");
        let mut p = PlantParams::NOMINAL;
        p.integration_step = f64::NAN;
        assert_eq!(field_of(p.validated()), "plant.integration_step");
        let mut p = PlantParams::NOMINAL;
        p.friction = Some(FrictionParams {
            stribeck_velocity: 0.0,
            ..FrictionParams::RIG
        });
        assert_eq!(field_of(p.validated()), "plant.friction.stribeck_velocity");
    }
}
