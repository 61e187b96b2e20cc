//! Physical constants and the rig's nominal pressures and stroke (section 2 of the paper): the values
//! the parameter structs, the ranges of the scenario keys and the models share.

/// Polytropic exponent n of the nominal model.
pub const POLYTROPIC_EXPONENT: f64 = 1.26;
/// Gas constant of air, J/(kg K).
pub const GAS_CONSTANT: f64 = 287.0;
/// Ambient temperature T0, K.
pub const T0: f64 = 293.15;
/// Reference density of ISO 6358, kg/m^3.
pub const RHO0: f64 = 1.185;
/// Atmospheric pressure, Pa.
pub const P_ATM: f64 = 1e5;
/// Nominal supply pressure, Pa.
pub const P_SUP: f64 = 7e5;
/// Stroke dl_max, m.
pub const DL_MAX: f64 = 0.31;
