//! ISO 6358 proportional valve with flow in both directions, and its inverse characteristic (paper §5.2).
//!
//! `s > 0` connects the muscle to the supply, `s < 0` to the atmosphere, with opening `|s|`. Air flows
//! from the higher to the lower pressure: `|mdot| = |s| C rho0 p_up psi(p_down / p_up)`, positive into
//! the muscle when the port is the higher one. `psi(r) = 1` for `r <= b` (choked),
//! `sqrt(1 - ((r - b)/(1 - b))^2)` for `b < r <= 0.999`, and linear to 0 at `r = 1` (laminar tail).

use crate::consts::{P_ATM, P_SUP, RHO0};
use crate::params::{PlantParams, ValveParams};

/// Pressure ratio where the laminar tail begins.
pub const LAMINAR_RATIO: f64 = 0.999;

/// A valve together with the pressures it connects.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Valve {
    /// Sonic conductance C, m^3/(s Pa).
    pub c: f64,
    /// Critical pressure ratio b.
    pub b: f64,
    /// Reference density rho0, kg/m^3.
    pub rho0: f64,
    /// Supply pressure, Pa.
    pub p_sup: f64,
    /// Atmospheric pressure, Pa.
    pub p_atm: f64,
}

impl Valve {
    /// The nominal valve on the nominal supply (the controller's valve model).
    pub const NOMINAL: Valve = Valve {
        c: 2.75e-8,
        b: 0.3,
        rho0: RHO0,
        p_sup: P_SUP,
        p_atm: P_ATM,
    };

    /// The valve of a plant parameter set.
    pub fn of_plant(p: &PlantParams) -> Self {
        Self::from_params(&p.valve, p.rho0, p.supply_pressure, p.atmospheric_pressure)
    }

    /// A valve from its parameters and the pressures it connects.
    pub fn from_params(v: &ValveParams, rho0: f64, p_sup: f64, p_atm: f64) -> Self {
        Valve {
            c: v.sonic_conductance,
            b: v.critical_ratio,
            rho0,
            p_sup,
            p_atm,
        }
    }

    /// Flow function psi of the pressure ratio `r = p_down / p_up` in [0, 1].
    #[inline(always)]
    pub fn psi(&self, r: f64) -> f64 {
        let b = self.b;
        if r <= b {
            1.0
        } else if r <= LAMINAR_RATIO {
            let u = (r - b) / (1.0 - b);
            (1.0 - u * u).sqrt()
        } else {
            let u = (LAMINAR_RATIO - b) / (1.0 - b);
            let psi_l = (1.0 - u * u).sqrt();
            (psi_l * (1.0 - r) / (1.0 - LAMINAR_RATIO)).max(0.0)
        }
    }

    /// Mass flow for a fully open port at pressure `port` into a muscle at pressure `p`: signed,
    /// positive into the muscle.
    #[inline(always)]
    fn full_flow(&self, port: f64, p: f64) -> f64 {
        if port >= p {
            self.c * self.rho0 * port * self.psi(p / port)
        } else {
            -self.c * self.rho0 * p * self.psi(port / p)
        }
    }

    /// Mass flow (kg/s, positive into the muscle) for spool position `s` in [-1, 1] and muscle pressure `p`.
    #[inline(always)]
    pub fn mass_flow(&self, s: f64, p: f64) -> f64 {
        if s > 0.0 {
            s * self.full_flow(self.p_sup, p)
        } else if s < 0.0 {
            -s * self.full_flow(self.p_atm, p)
        } else {
            0.0
        }
    }

    /// Largest inflow the valve can deliver at muscle pressure `p` (s = +1), kg/s (>= 0).
    #[inline(always)]
    pub fn fill_capacity(&self, p: f64) -> f64 {
        self.full_flow(self.p_sup, p).max(0.0)
    }

    /// Largest outflow the valve can deliver at muscle pressure `p` (s = -1), kg/s (>= 0).
    #[inline(always)]
    pub fn vent_capacity(&self, p: f64) -> f64 {
        (-self.full_flow(self.p_atm, p)).max(0.0)
    }

    /// Inverse valve characteristic: the spool command that delivers `mdot` at the measured pressure `p`,
    /// saturated to [-1, 1]. Returns `(s, capped)`, `capped` true where the valve cannot deliver `mdot`
    /// (the command is then the full opening in the right direction, or closed where no flow in that
    /// direction is possible at all).
    #[inline(always)]
    pub fn inverse(&self, mdot: f64, p: f64) -> (f64, bool) {
        if mdot > 0.0 {
            let cap = self.fill_capacity(p);
            if mdot < cap {
                (mdot / cap, false)
            } else if cap > 0.0 {
                (1.0, true)
            } else {
                (0.0, true)
            }
        } else if mdot < 0.0 {
            let cap = self.vent_capacity(p);
            if -mdot < cap {
                (mdot / cap, false)
            } else if cap > 0.0 {
                (-1.0, true)
            } else {
                (0.0, true)
            }
        } else {
            (0.0, false)
        }
    }
}

#[cfg(test)]
#[allow(clippy::panic, clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;

    #[test]
    fn choked_fill_and_subsonic_vent() {
        let v = Valve::NOMINAL;
        assert!((v.mass_flow(1.0, 1e5) - 0.022811).abs() < 5e-7);
        assert!((v.mass_flow(-1.0, 2e5) + 0.0062458).abs() < 5e-8);
    }

    #[test]
    fn psi_is_continuous_at_both_joins() {
        let v = Valve::NOMINAL;
        assert!((v.psi(0.3) - v.psi(0.3 + 1e-12)).abs() < 1e-9);
        let a = v.psi(LAMINAR_RATIO);
        let b = v.psi(LAMINAR_RATIO + 1e-12);
        assert!((a - b).abs() < 1e-8);
        assert_eq!(v.psi(1.0), 0.0);
    }
}
