//! The muscle and carriage model: contraction geometry (1), volume (2), pressure dynamics (3) with
//! theta = T0, force (4), motion (5), guideway friction and end stops.

use crate::params::{AxisModel, FrictionParams};

/// Which muscle.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Side {
    /// Left muscle: `dl_l = x_S`.
    Left,
    /// Right muscle: `dl_r = dl_max - x_S`.
    Right,
}

impl Side {
    /// Both sides, left first (the order of every pair in pm-axis).
    pub const BOTH: [Side; 2] = [Side::Left, Side::Right];

    /// `d(dl)/d(x_S)` of (1): +1 left, -1 right.
    #[inline(always)]
    pub fn ddl_dx(self) -> f64 {
        match self {
            Side::Left => 1.0,
            Side::Right => -1.0,
        }
    }
}

impl AxisModel {
    /// Contraction length (1) of muscle `side` at carriage position `x`.
    #[inline(always)]
    pub fn contraction(&self, side: Side, x: f64) -> f64 {
        match side {
            Side::Left => x,
            Side::Right => self.dl_max - x,
        }
    }

    /// Unclipped force (4) of muscle `side` (the controller's model).
    #[inline(always)]
    pub fn muscle_force(&self, side: Side, x: f64, p: f64) -> f64 {
        self.force_map.force(self.contraction(side, x), p)
    }

    /// Net unclipped model force `F_l - F_r` at position `x`.
    #[inline(always)]
    pub fn net_force(&self, x: f64, p_l: f64, p_r: f64) -> f64 {
        self.muscle_force(Side::Left, x, p_l) - self.muscle_force(Side::Right, x, p_r)
    }

    /// Volume (2) at contraction `dl` and pressure `p`.
    #[inline(always)]
    pub fn volume(&self, dl: f64, p: f64) -> f64 {
        self.volume.a.eval(dl) * (self.volume.b0 + self.volume.b1 * p)
    }

    /// `(V, dV/d(dl), dV/dp)` at contraction `dl` and pressure `p`.
    #[inline(always)]
    pub fn volume_partials(&self, dl: f64, p: f64) -> (f64, f64, f64) {
        let (a, da) = self.volume.a.eval_deriv(dl);
        let bp = self.volume.b0 + self.volume.b1 * p;
        (a * bp, da * bp, a * self.volume.b1)
    }

    /// Pressure dynamics (3) with theta = T0: `dp/dt` of muscle `side` at position `x`, velocity `v`,
    /// pressure `p` and mass flow `mdot` (kg/s, positive into the muscle).
    #[inline(always)]
    pub fn pressure_rate(&self, side: Side, x: f64, v: f64, p: f64, mdot: f64) -> f64 {
        let dl = self.contraction(side, x);
        let (vol, dv_ddl, dv_dp) = self.volume_partials(dl, p);
        self.n / (vol + self.n * dv_dp * p) * (self.rt0 * mdot - dv_ddl * side.ddl_dx() * p * v)
    }
}

/// `|z|` from which `tanh(z)` is `+-1` in f64 (`1 - tanh(z) < 2^-54` from `|z| > 19.06`).
const TANH_IS_ONE: f64 = 20.0;
/// `x` from which `exp(-x)` is 0 in f64 (below half the smallest subnormal from `x > 745.14`).
const EXP_IS_ZERO: f64 = 746.0;

/// Width of the plant's zero-velocity transition: `tanh(v / 1e-3)` in [`FrictionParams::force`].
pub const PLANT_FRICTION_SMOOTHING: f64 = 1e-3;

/// Width `v_eps` of the zero-velocity transition of the NMPC's friction model, m/s: its prediction
/// model (44) uses [`FrictionParams::smoothed`] with `tanh(v / v_eps)` in place of the plant's
/// `tanh(v / 1e-3)` (the observer and the flat inputs (47) use [`OBSERVER_FRICTION_SMOOTHING`] and
/// [`FEEDFORWARD_FRICTION_SMOOTHING`]).
///
/// Why wider than the plant's: the NMPC's Euler step (45) of `m dv/dt = -F_R(v)` near `v = 0` multiplies
/// the velocity by `1 - t_s F_R'(0)/m`, `F_R'(0) = d_v + F_S / v_eps`; with the plant's 1e-3 m/s that factor
/// is -2.3 at t_s = 5 ms (the predicted velocity flips sign and grows every sample), with 0.01 m/s it is
/// 0.66 (the rule of `nmpc::check_friction`).
pub const CONTROLLER_FRICTION_SMOOTHING: f64 = 0.01;

/// The observer's and the online estimator's `v_eps`: they evaluate the model's friction at the measured
/// velocity, and the plant's friction rises to the breakaway force within a few mm/s. With the NMPC's
/// 0.01 m/s the observer took the difference at every start, below about 0.02 m/s, and gave it back as an
/// over-compensation once the carriage moved: on `rig` with the plant's force map and friction in the
/// model and (47) at 3 mm/s, the paper's settings reached 0.585 mm and `tuned` 0.255 mm max |e_x|, with
/// 3 mm/s 0.506 and 0.221 mm, with 2 mm/s 0.506 and 0.216 mm, with 1 mm/s 0.506 and 0.214 mm. 2 mm/s
/// rather than 1: at rest the rig's 1 mm/s of velocity noise moves `F_S tanh(v / v_eps)` by 9 N with
/// 2 mm/s, by 15 N with 1 mm/s. No sample time limits it: the observer's Euler step does not integrate the
/// friction.
pub const OBSERVER_FRICTION_SMOOTHING: f64 = 0.002;

/// The `v_eps` of the friction feedforward in the flat inputs (47), `F_R(v_d)` of the reference
/// velocity, which has no noise: close to the plant's, within the velocity the reference passes in one
/// inner sample at the start of a move. On `rig_hard` with the plant's friction in the model (observer at
/// 2 mm/s) `tuned` reached 0.414 mm max |e_x| with 10 mm/s, 0.387 mm with 3 mm/s, 0.374 mm with 1 mm/s, and
/// the paper's settings 1.436, 1.435 and 1.459 mm: 3 mm/s serves both.
pub const FEEDFORWARD_FRICTION_SMOOTHING: f64 = 0.003;

impl FrictionParams {
    /// Guideway friction force at velocity `v` (acts against the motion): the plant's,
    /// `tanh(v / 1e-3)` at zero velocity.
    #[inline(always)]
    pub fn force(&self, v: f64) -> f64 {
        self.smoothed(v, PLANT_FRICTION_SMOOTHING)
    }

    /// `F_R = d_v v + (F_C + (F_S - F_C) exp(-(v/v_s)^2)) tanh(v / v_eps)` at velocity `v`.
    #[inline(always)]
    pub fn smoothed(&self, v: f64, v_eps: f64) -> f64 {
        let r = v / self.stribeck_velocity;
        let z = v / v_eps;
        // Where tanh(z) rounds to +-1 (|z| >= 19.1) and exp(-r^2) to 0 (r^2 > 745.9) neither is evaluated:
        // the same value, bit for bit, without the two transcendental calls.
        let direction = if z.abs() >= TANH_IS_ONE {
            z.signum()
        } else {
            z.tanh()
        };
        let r2 = r * r;
        let stribeck = if r2 >= EXP_IS_ZERO { 0.0 } else { (-r2).exp() };
        self.viscous * v
            + (self.coulomb + (self.static_force - self.coulomb) * stribeck) * direction
    }

    /// [`FrictionParams::smoothed`] and its derivative `dF_R/dv` at velocity `v`.
    #[inline(always)]
    pub fn smoothed_with_slope(&self, v: f64, v_eps: f64) -> (f64, f64) {
        let r = v / self.stribeck_velocity;
        let z = v / v_eps;
        // tanh(z) = +-1 and its derivative 1 - tanh^2 below 2^-54 from |z| >= 20: taken as 0.
        let (direction, d_direction) = if z.abs() >= TANH_IS_ONE {
            (z.signum(), 0.0)
        } else {
            let t = z.tanh();
            (t, (1.0 - t * t) / v_eps)
        };
        let r2 = r * r;
        let stribeck = if r2 >= EXP_IS_ZERO { 0.0 } else { (-r2).exp() };
        let jump = self.static_force - self.coulomb;
        let level = self.coulomb + jump * stribeck;
        // d/dv exp(-(v/v_s)^2) = -2 r / v_s exp(-r^2).
        let d_level = -2.0 * jump * stribeck * r / self.stribeck_velocity;
        (
            self.viscous * v + level * direction,
            self.viscous + d_level * direction + level * d_direction,
        )
    }

    /// An upper bound of `|dF_R/dv|` of [`FrictionParams::smoothed`] over all velocities:
    /// `d_v + max(F_C, F_S) / v_eps + |F_S - F_C| sqrt(2/e) / v_s` (the tanh term's slope is largest at 0,
    /// the Stribeck term's at `v_s / sqrt(2)`).
    pub fn max_slope(&self, v_eps: f64) -> f64 {
        let peak = self.coulomb.max(self.static_force);
        let stribeck = (self.static_force - self.coulomb).abs()
            * (2.0 / std::f64::consts::E).sqrt()
            / self.stribeck_velocity;
        self.viscous + peak / v_eps + stribeck
    }

    /// The same friction with every force scaled by `k` (e.g. `1/m`: the friction's acceleration).
    #[inline]
    pub fn scaled(&self, k: f64) -> FrictionParams {
        FrictionParams {
            coulomb: self.coulomb * k,
            static_force: self.static_force * k,
            stribeck_velocity: self.stribeck_velocity,
            viscous: self.viscous * k,
        }
    }
}

/// Force of the end stops (positive pushes toward +x) for position `x` and velocity `v` on a stroke of
/// `dl_max`: a stiff spring-damper that only pushes, never pulls.
#[inline(always)]
pub fn end_stop_force(x: f64, v: f64, dl_max: f64, stiffness: f64, damping: f64) -> f64 {
    if x < 0.0 {
        (-stiffness * x - damping * v).max(0.0)
    } else if x > dl_max {
        (-stiffness * (x - dl_max) - damping * v).min(0.0)
    } else {
        0.0
    }
}

#[cfg(test)]
#[allow(clippy::panic, clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;

    #[test]
    fn friction_skips_tanh_and_exp_only_where_they_are_exact() {
        let f = crate::params::FrictionParams::RIG;
        let formula = |v: f64| {
            let r = v / f.stribeck_velocity;
            f.viscous * v
                + (f.coulomb + (f.static_force - f.coulomb) * (-r * r).exp()) * (v / 1e-3).tanh()
        };
        for k in -300_000..=300_000 {
            // velocities up to 3 m/s, finely spaced around both thresholds
            let v = f64::from(k) * 1e-5;
            assert_eq!(f.force(v).to_bits(), formula(v).to_bits(), "v = {v}");
        }
        for v in [
            0.0199999, 0.02, 0.0200001, 0.5462, 0.5463, 0.5464, -0.5463, 1e3, -1e3, -0.0, 1e300,
            -1e300,
        ] {
            assert_eq!(f.force(v).to_bits(), formula(v).to_bits(), "v = {v}");
        }
    }

    #[test]
    fn the_smoothed_friction_is_the_formula_and_its_slope_the_derivative() {
        let rig = FrictionParams::RIG;
        // Static force below the Coulomb force: the Stribeck term rises with the speed.
        let odd = FrictionParams {
            coulomb: 30.0,
            static_force: 10.0,
            stribeck_velocity: 0.05,
            viscous: 5.0,
        };
        let v_eps = CONTROLLER_FRICTION_SMOOTHING;
        for f in [rig, odd] {
            let formula = |v: f64| {
                let r = v / f.stribeck_velocity;
                f.viscous * v
                    + (f.coulomb + (f.static_force - f.coulomb) * (-r * r).exp())
                        * (v / v_eps).tanh()
            };
            let bound = f.max_slope(v_eps);
            let mut steepest: f64 = 0.0;
            for k in -40_000..=40_000 {
                let v = f64::from(k) * 1e-5;
                let (force, slope) = f.smoothed_with_slope(v, v_eps);
                assert_eq!(force.to_bits(), f.smoothed(v, v_eps).to_bits(), "v = {v}");
                assert!(
                    (force - formula(v)).abs() <= 1e-12 * (1.0 + force.abs()),
                    "v = {v}"
                );
                let h = 1e-7;
                let fd = (formula(v + h) - formula(v - h)) / (2.0 * h);
                assert!(
                    (slope - fd).abs() <= 1e-5 * (1.0 + slope.abs()),
                    "v = {v}: {slope} vs {fd}"
                );
                assert!(slope <= bound, "v = {v}: {slope} above the bound {bound}");
                steepest = steepest.max(slope);
            }
            if f == rig {
                // The bound is not far above the steepest slope (at v = 0: d_v + F_S / v_eps).
                assert!(steepest > 0.9 * bound, "{steepest} vs {bound}");
            }
        }
        // The plant's friction is the smoothed one at 1e-3 m/s.
        for v in [-0.3, -1e-3, 0.0, 2e-4, 0.015, 1.0] {
            assert_eq!(rig.force(v).to_bits(), rig.smoothed(v, 1e-3).to_bits());
        }
    }

    #[test]
    fn datasheet_sanity_figures() {
        let m = AxisModel::NOMINAL;
        assert!((m.net_force(0.02, 4e5, 4e5) - 618.8).abs() < 0.05);
        assert!(m.net_force(0.155, 4e5, 4e5).abs() < 1e-9);
        assert!((m.net_force(0.29, 4e5, 4e5) + 618.8).abs() < 0.05);
    }

    #[test]
    fn friction_is_odd_and_has_a_breakaway_peak() {
        let f = FrictionParams::RIG;
        assert!((f.force(0.01) + f.force(-0.01)).abs() < 1e-12);
        assert!(f.force(0.005) > f.force(0.1) - 50.0 * 0.1);
        assert!(f.force(0.0).abs() < 1e-12);
    }

    #[test]
    fn end_stops_push_out_and_never_pull() {
        assert!(end_stop_force(-1e-3, 0.0, 0.31, 1e6, 2e3) > 0.0);
        assert_eq!(end_stop_force(-1e-4, 1.0, 0.31, 1e6, 2e3), 0.0);
        assert!(end_stop_force(0.311, 0.0, 0.31, 1e6, 2e3) < 0.0);
        assert_eq!(end_stop_force(0.1, 5.0, 0.31, 1e6, 2e3), 0.0);
    }
}
