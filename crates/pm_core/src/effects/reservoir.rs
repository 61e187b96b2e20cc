//! The supply reservoirs: one compensator reservoir per valve (the paper's rig has one per muscle),
//! each of volume `V_R`, fed from the regulated supply `p_sup` through a linear line restriction of
//! conductance `G` (kg/(s Pa)) and drawn on by its valve when the valve connects the muscle to the
//! supply (`s > 0`; air flows back into the reservoir when the muscle's pressure is the higher one).
//! The gas in the reservoir changes state polytropically with exponent `n_R` (1: isothermal), at the
//! ambient temperature T0 as in (3):
//!
//! `dp_R/dt = n_R R T0 / V_R (G (p_sup - p_R) - mdot_valve)`.
//!
//! With the valve closed the reservoir recovers exponentially with the line's time constant
//! `tau_R = V_R / (n_R R T0 G)`.

use crate::params::ReservoirParams;

impl ReservoirParams {
    /// The line's time constant `tau_R = V_R / (n_R R T0 G)`, s, for the gas constant times temperature
    /// `rt0` (J/kg).
    pub fn time_constant(&self, rt0: f64) -> f64 {
        self.volume / (self.polytropic_exponent * rt0 * self.line_conductance)
    }

    /// `dp_R/dt` at reservoir pressure `p_r`, supply `p_sup` and the valve's draw `mdot` (kg/s).
    #[inline(always)]
    pub fn pressure_rate(&self, rt0: f64, p_r: f64, p_sup: f64, mdot: f64) -> f64 {
        self.polytropic_exponent * rt0 / self.volume
            * (self.line_conductance * (p_sup - p_r) - mdot)
    }
}
