//! Gain scheduling of the pressure law: the coefficients k1..k4 of (13) and the power-series expansion
//! (14) of its right-hand side about the absolute pressure p = 0.
//!
//! With `V = A(dl) (b0 + b1 p)` the pressure equation (3) is, for `u = R T0 mdot`,
//! `dp/dt = n (u - k1 p - k2 p^2) / (k3 + k4 p)` with
//! `k1 = A'(dl) ddl/dx v b0`, `k2 = A'(dl) ddl/dx v b1`, `k3 = A(dl) b0`, `k4 = (1 + n) A(dl) b1`
//! (`V + n dV/dp p = A b0 + (1 + n) A b1 p` and `dV/ddl ddl/dx p v = k1 p + k2 p^2`).
//!
//! Inside the series the pressure is in bar and `u` in bar m^3/s ([`PRESSURE_SCALE`]): then
//! `dx/dt = n (u~ - k1 x - k2 s x^2) / (k3 + k4 s x)` with `x = p / s`, `u~ = u / s`, `s = 1e5 Pa/bar`,
//! whose series coefficients are all of moderate size. The scaling never leaves this module and
//! [`super::ScheduledLaw`].

use crate::error::{Error, Result};
use crate::lukes::N_COEFF;
use crate::model::Side;
use crate::params::AxisModel;

/// Pa per internal pressure unit (bar).
pub const PRESSURE_SCALE: f64 = 1e5;

/// The coefficients of (13) at one operating point, SI: `k1` m^3/s, `k2` m^3/(s Pa), `k3` m^3,
/// `k4` m^3/Pa.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Schedule {
    /// `A'(dl) ddl/dx v b0`.
    pub k1: f64,
    /// `A'(dl) ddl/dx v b1`.
    pub k2: f64,
    /// `A(dl) b0`.
    pub k3: f64,
    /// `(1 + n) A(dl) b1`.
    pub k4: f64,
    /// Polytropic exponent n.
    pub n: f64,
}

impl Schedule {
    /// The coefficients for muscle `side` at carriage position `x_s` (m) and velocity `v_s` (m/s).
    /// Fails with [`Error::InvalidInput`] on `x_S` where the volume map is not positive (`A(dl) <= 0`).
    #[inline]
    pub fn at(model: &AxisModel, side: Side, x_s: f64, v_s: f64) -> Result<Self> {
        let dl = model.contraction(side, x_s);
        let vm = &model.volume;
        let (a, da) = vm.a.eval_deriv(dl);
        if a.is_nan() || a <= 0.0 {
            return Err(Error::invalid(
                "x_S",
                "outside the range where the volume map A(dl) is positive",
                x_s,
            ));
        }
        let m = da * side.ddl_dx() * v_s;
        Ok(Schedule {
            k1: m * vm.b0,
            k2: m * vm.b1,
            k3: a * vm.b0,
            k4: (1.0 + model.n) * a * vm.b1,
            n: model.n,
        })
    }

    /// The right-hand side of (13), `dp/dt` in Pa/s, for `u = R T0 mdot` (W) and pressure `p` (Pa).
    #[inline]
    pub fn rate(&self, u: f64, p: f64) -> f64 {
        self.n * (u - self.k1 * p - self.k2 * p * p) / (self.k3 + self.k4 * p)
    }

    /// Power series (14) of the scaled system `dx/dt = f(x) + g(x) u~` (x in bar, u~ in bar m^3/s)
    /// about x = 0, into `f[0..=degree]` and `g[0..=degree]` (`f[0] = 0`); entries above `degree` are 0.
    /// `degree` is clamped to the array size.
    #[inline]
    pub fn expand(&self, degree: usize, f: &mut [f64; N_COEFF], g: &mut [f64; N_COEFF]) {
        let d = degree.min(N_COEFF - 1);
        let s = PRESSURE_SCALE;
        let (k1, k2) = (self.k1, self.k2 * s);
        // 1 / (k3 + k4 s x) = (1/k3) sum (-rho)^j x^j, rho = k4 s / k3.
        let rho = self.k4 * s / self.k3;
        *f = [0.0; N_COEFF];
        *g = [0.0; N_COEFF];
        let mut gj = self.n / self.k3;
        for gk in g.iter_mut().take(d + 1) {
            *gk = gj;
            gj *= -rho;
        }
        // f = -(k1 x + k2 x^2) g.
        for k in 1..=d {
            let mut fk = -k1 * g[k - 1];
            if k >= 2 {
                fk -= k2 * g[k - 2];
            }
            f[k] = fk;
        }
    }
}
