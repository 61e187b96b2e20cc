//! The braking profile of the safe state with sound sensors: the reference is frozen and replaced by a
//! rest-to-rest profile from the measured position and velocity to rest,
//! `v(s) = v_0 (1 - s)^2`, `x(s) = x_0 + v_0 T (1 - (1 - s)^3) / 3`, `s = (t - t_0) / T` in [0, 1], which
//! ends at rest with zero acceleration after the distance `v_0 T / 3`. The duration is the gentler of a
//! peak deceleration [`BRAKE_DECELERATION`] and of stopping [`STOP_CLEARANCE`] before the end stop ahead.

use super::reference::RefSample;

/// Peak deceleration of a braking profile that has room, m/s^2.
pub const BRAKE_DECELERATION: f64 = 4.0;
/// The profile ends at least this far before the end stop it heads for, m.
pub const STOP_CLEARANCE: f64 = 3e-3;
/// Shortest braking profile, s.
pub const MIN_BRAKE_TIME: f64 = 0.02;

/// A braking profile on the inner grid, from inner index `k0` on.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Brake {
    k0: u64,
    dt: f64,
    x0: f64,
    v0: f64,
    duration: f64,
    p_mean: f64,
}

impl Brake {
    /// A profile from `(x0, v0)` at inner index `k0` (grid `dt`) on the stroke `[0, dl_max]`, holding the
    /// mean pressure `p_mean`.
    pub fn new(k0: u64, dt: f64, x0: f64, v0: f64, dl_max: f64, p_mean: f64) -> Self {
        let speed = v0.abs();
        // Room ahead: to the end stop the carriage heads for, less the clearance.
        let ahead = if v0 >= 0.0 { dl_max - x0 } else { x0 };
        let room = (ahead - STOP_CLEARANCE).max(0.0);
        // Peak deceleration 2 v0 / T, distance v0 T / 3.
        let gentle = 2.0 * speed / BRAKE_DECELERATION;
        let fits = if speed > 0.0 {
            3.0 * room / speed
        } else {
            f64::INFINITY
        };
        Brake {
            k0,
            dt,
            x0,
            v0,
            duration: gentle.min(fits).max(MIN_BRAKE_TIME),
            p_mean,
        }
    }

    /// The inner index the profile starts at.
    pub fn start_index(&self) -> u64 {
        self.k0
    }

    /// Its duration, s.
    pub fn duration(&self) -> f64 {
        self.duration
    }

    /// The reference sample at inner index `k` (>= the start; held at rest after the end).
    #[inline]
    pub fn at(&self, k: u64) -> RefSample {
        let tau = k.saturating_sub(self.k0) as f64 * self.dt;
        let s = (tau / self.duration).min(1.0);
        let r = 1.0 - s;
        RefSample {
            x: self.x0 + self.v0 * self.duration * (1.0 - r * r * r) / 3.0,
            v: self.v0 * r * r,
            a: -2.0 * self.v0 * r / self.duration,
            p_mean: self.p_mean,
        }
    }
}
