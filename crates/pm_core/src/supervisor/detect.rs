//! The measurement-fault detectors of level 2 and the limits of level 3, with their thresholds.
//!
//! A reading of channel `c` (x_S, v_S, p_l, p_r) is faulty when, in this order:
//! 1. it is not finite (`non_finite`);
//! 2. it is out of range (`out_of_range`): a position more than [`X_RANGE`] outside the stroke, a speed
//!    above [`V_RANGE`], a pressure below [`P_RANGE_LOW`] or above twice the supply: values no sound
//!    sensor of the axis reads;
//! 3. it jumped from the value used at the previous step by more than the physics allows in the time
//!    between them (`spike`): `rate_max(c) * elapsed + noise(c)`, with `rate_max` the fastest the
//!    channel can change on the controller's model (a speed of [`V_PHYSICAL`]; the largest muscle force
//!    over the mass; the largest pressure rate (3) through a fully open valve at that speed) and
//!    `noise(c)` of [`NOISE_MARGIN`]. A faulty channel whose reading is within that bound of its own
//!    previous reading is sound again (two consistent readings in a row), so a step change is a
//!    one-sample fault and then left to the level-3 triggers;
//! 4. it stayed bit-identical for [`STUCK_TIME`] while the model says it must have moved by more than
//!    [`STUCK_TOLERANCE`] over that time (`stuck`): the rates of (5) and (3) at the last used measurement
//!    and command. A stuck channel stays faulty until its reading changes.
//!
//! Level 3 takes sound readings only, so a reading far outside the stroke is a sensor fault and a
//! plausible one near an end stop is a safe-state trigger. The pressure limits of level 3 are
//! [[`P_LIMIT_LOW`] p_atm, [`P_LIMIT_HIGH`] supply], inside the range of step 2.

use super::status::Reason;
use crate::cascade::AxisController;
use crate::consts::P_ATM;
use crate::model::Side;

/// A position reading more than this outside the stroke is out of range, m.
pub const X_RANGE: f64 = 0.02;
/// A speed reading above this is out of range, m/s.
pub const V_RANGE: f64 = 5.0;
/// A pressure reading below this is out of range, Pa (the upper end is twice the supply).
pub const P_RANGE_LOW: f64 = 0.5e5;
/// Largest speed of the carriage the spike test allows, m/s (five times the paper's peak speed).
pub const V_PHYSICAL: f64 = 2.0;
/// Noise allowance of the spike test per channel: position m, velocity m/s, pressures Pa.
pub const NOISE_MARGIN: [f64; 4] = [1e-3, 0.05, 0.3e5, 0.3e5];
/// A reading bit-identical for this long is checked for being stuck, s.
pub const STUCK_TIME: f64 = 0.01;
/// The change over [`STUCK_TIME`] the model must predict for a frozen reading to be stuck: position m,
/// velocity m/s, pressures Pa.
pub const STUCK_TOLERANCE: [f64; 4] = [1e-4, 0.01, 0.05e5, 0.05e5];
/// Level 3 below `P_LIMIT_LOW * p_atm`.
pub const P_LIMIT_LOW: f64 = 0.9;
/// Level 3 above `P_LIMIT_HIGH * supply`.
pub const P_LIMIT_HIGH: f64 = 1.1;
/// A pressure loop at full opening more than this from its desired pressure for `hold_time` has lost
/// its pressure (level 3), Pa.
pub const PRESSURE_LOST: f64 = 1e5;

/// The thresholds of one controller model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limits {
    /// Stroke length, m.
    pub dl_max: f64,
    /// The model's supply pressure, Pa.
    pub supply: f64,
    /// Fastest change of each channel, per s.
    pub rate_max: [f64; 4],
    /// Samples of [`STUCK_TIME`].
    pub stuck_samples: u32,
}

impl Limits {
    /// The limits of the controller's model, its inner sample time `dt`.
    pub fn of(ctrl: &AxisController) -> Self {
        let m = ctrl.model();
        let cfg = ctrl.config();
        let supply = cfg.model.supply_pressure;
        let dt = cfg.inner_sample_time;
        let mut a_max: f64 = 0.0;
        let mut p_rate: f64 = 0.0;
        for i in 0..=20 {
            let x = m.dl_max * i as f64 / 20.0;
            for side in Side::BOTH {
                a_max = a_max.max(m.muscle_force(side, x, supply).abs() / m.mass);
            }
            for p in [P_ATM, 0.5 * (P_ATM + supply), supply] {
                for s in [-1.0, 1.0] {
                    for v in [-V_PHYSICAL, V_PHYSICAL] {
                        let r = ctrl.rates([x, v, p, p], [s, s], 0.0);
                        p_rate = p_rate.max(r[2].abs()).max(r[3].abs());
                    }
                }
            }
        }
        Limits {
            dl_max: m.dl_max,
            supply,
            rate_max: [V_PHYSICAL, a_max, p_rate, p_rate],
            stuck_samples: (STUCK_TIME / dt).ceil().max(3.0) as u32,
        }
    }

    /// True if reading `r` of channel `c` is out of range (step 2).
    #[inline]
    pub fn out_of_range(&self, c: usize, r: f64) -> bool {
        match c {
            0 => r < -X_RANGE || r > self.dl_max + X_RANGE,
            1 => r.abs() > V_RANGE,
            _ => !(P_RANGE_LOW..=2.0 * self.supply).contains(&r),
        }
    }

    /// The largest sound change of channel `c` over `elapsed` s (step 3).
    #[inline]
    pub fn spike_bound(&self, c: usize, elapsed: f64) -> f64 {
        self.rate_max[c] * elapsed + NOISE_MARGIN[c]
    }

    /// True if a sound pressure reading is outside the level-3 limits.
    #[inline]
    pub fn pressure_out_of_limits(&self, p: f64) -> bool {
        p < P_LIMIT_LOW * P_ATM || p > P_LIMIT_HIGH * self.supply
    }
}

/// The state of one channel's detector.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Monitor {
    /// The active fault.
    pub fault: Option<Reason>,
    /// When it began, s.
    pub since: f64,
    /// Steps the reading has been bit-identical to the previous one.
    pub same: u32,
}

impl Monitor {
    /// Steps 1-3 for reading `r` of channel `c`, `used` the value used at the previous step.
    #[inline]
    pub fn check(
        &mut self,
        lim: &Limits,
        c: usize,
        r: f64,
        last_raw: f64,
        used: f64,
        elapsed: f64,
    ) -> Option<Reason> {
        self.same = if r == last_raw {
            self.same.saturating_add(1)
        } else {
            0
        };
        if !r.is_finite() {
            Some(Reason::NonFinite)
        } else if lim.out_of_range(c, r) {
            Some(Reason::OutOfRange)
        } else if (r - used).abs() > lim.spike_bound(c, elapsed)
            && !(self.fault.is_some()
                && last_raw.is_finite()
                && (r - last_raw).abs() <= lim.spike_bound(c, elapsed))
        {
            // A faulty channel whose reading agrees with its previous one is sound again: a step
            // (a large bias) is then left to the tracking-error and range triggers.
            Some(Reason::Spike)
        } else if self.same > 0 && self.fault == Some(Reason::Stuck) {
            Some(Reason::Stuck)
        } else {
            None
        }
    }

    /// True if step 4 must look at this channel (frozen long enough).
    #[inline]
    pub fn frozen(&self, lim: &Limits) -> bool {
        self.same >= lim.stuck_samples
    }
}
