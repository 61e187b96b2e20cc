//! The settings of online learning (`[controller.learning]`) and the bounds of the learned parameters,
//! resolved against the controller's model.

use super::basis::{Slot, N_SLOTS};
use crate::error::{Error, Result};
use crate::limits::check;
use crate::model::CONTROLLER_FRICTION_SMOOTHING;
use crate::params::{AxisModel, FrictionParams};

/// What the estimator learns and how (`[controller.learning]`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LearningConfig {
    /// Learning on (`enabled`; off by default: the paper's controller).
    pub enabled: bool,
    /// Learn the force map (4): Fbar at four contractions and the odd part of f about mid-stroke.
    pub force_map: bool,
    /// Learn the guideway friction's Coulomb force and viscous coefficient.
    pub friction: bool,
    /// Learn the slip force of the muscles' hysteresis.
    pub hysteresis: bool,
    /// Learn the mass (only with `force_map` off: (5) determines only the ratio of forces to mass).
    pub mass: bool,
    /// Calibrate both pressure sensors' offsets before the run from a reading with the muscles vented
    /// (`simulate` does it; `AxisController::calibrate_pressure_offsets` on a rig).
    pub calibrate: bool,
    /// Learn the difference of the pressure sensors' offsets (the controller then uses the corrected
    /// pressures).
    pub offsets: bool,
    /// RLS forgetting factor per update, in (0, 1].
    pub forgetting_factor: f64,
    /// The least filtered speed |v| (m/s) at which a sample updates the estimate.
    pub excitation: f64,
    /// Interval of the updates, s (a whole multiple of the inner sample time).
    pub update_interval: f64,
    /// Time constant of the regressors' low-pass filter (and the acceleration's), s.
    pub filter_time_constant: f64,
    /// Least information `phi^T P phi` (normalised) of a sample that updates the estimate.
    pub min_information: f64,
    /// The residual gate: a sample whose prediction error exceeds this many standard deviations is
    /// refused as an outlier.
    pub residual_gate: f64,
    /// Memory of the pressure offset's estimate, s of excited motion (offsets drift or appear: a change
    /// must be learned by the offset, not by the force map).
    pub offset_memory: f64,
    /// Time in which the model in use may move by one prior standard deviation of each value, s.
    pub model_rate: f64,
    /// The filtered |e_x| (m) above which a learned model in use is reverted.
    pub max_tracking_error: f64,
    /// How much larger (relative) the learned model's prediction residual may be than the prior's before
    /// it is reverted.
    pub residual_margin: f64,
    /// The bounds given (None: the defaults of [`LearningConfig::bounds_for`]).
    pub bounds: BoundsGiven,
}

/// Bounds of the learned parameters as given in `[controller.learning.bounds]`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct BoundsGiven {
    /// Factors on the model's Fbar at each of the four contractions.
    pub fbar: Option<[f64; 2]>,
    /// The odd part of f about mid-stroke that is learned, N (both of its coefficients).
    pub f_odd: Option<[f64; 2]>,
    /// Coulomb force, N.
    pub coulomb: Option<[f64; 2]>,
    /// Static excess F_S - F_C, N.
    pub static_excess: Option<[f64; 2]>,
    /// Viscous coefficient, N s/m.
    pub viscous: Option<[f64; 2]>,
    /// Slip force of the hysteresis, N.
    pub hysteresis: Option<[f64; 2]>,
    /// Mass, kg.
    pub mass: Option<[f64; 2]>,
    /// Difference of the pressure sensors' offsets b_l - b_r, Pa.
    pub offset: Option<[f64; 2]>,
}

impl LearningConfig {
    /// Off: the paper's controller.
    pub const OFF: LearningConfig = LearningConfig {
        enabled: false,
        force_map: true,
        friction: true,
        hysteresis: true,
        mass: false,
        offsets: true,
        calibrate: true,
        forgetting_factor: 0.9999,
        excitation: 0.02,
        update_interval: 5e-3,
        filter_time_constant: 0.04,
        min_information: 1e-6,
        residual_gate: 5.0,
        offset_memory: 0.5,
        model_rate: 0.02,
        max_tracking_error: 1e-3,
        residual_margin: 1.0,
        bounds: BoundsGiven {
            fbar: None,
            f_odd: None,
            coulomb: None,
            static_excess: None,
            viscous: None,
            hysteresis: None,
            mass: None,
            offset: None,
        },
    };

    /// The default factor range of Fbar.
    pub const FBAR_FACTORS: [f64; 2] = [0.5, 2.0];
    /// The default upper bound of the viscous coefficient, N s/m (or the model's, if larger).
    pub const VISCOUS_MAX: f64 = 200.0;
    /// The default upper bound of the static excess F_S - F_C, N (or twice the model's, if larger).
    pub const STATIC_EXCESS_MAX: f64 = 10.0;
    /// The default upper bound of the hysteresis' slip force, N (or twice the model's, if larger).
    pub const HYSTERESIS_MAX: f64 = 200.0;
    /// The default bound of the pressure sensors' offsets, Pa (10 % of a 10-bar span).
    pub const OFFSET_MAX: f64 = 1e5;

    /// Which slots learn.
    pub fn active(&self) -> [bool; N_SLOTS] {
        let mut a = [false; N_SLOTS];
        for s in Slot::ALL {
            a[s as usize] = match s {
                Slot::Fbar0
                | Slot::Fbar1
                | Slot::Fbar2
                | Slot::Fbar3
                | Slot::FOdd1
                | Slot::FOdd3 => self.force_map,
                Slot::Coulomb | Slot::Static | Slot::Viscous => self.friction,
                Slot::Hysteresis => self.hysteresis,
                Slot::Mass => self.mass,
                Slot::Offset => self.offsets,
            };
        }
        a
    }

    /// Checks the settings that need no model: ranges, the forgetting factor, the pair that cannot both
    /// learn, something to learn, the update interval on the grid of `dt`.
    pub fn validate(&self, dt: f64) -> Result<()> {
        check("controller.learning.excitation", self.excitation)?;
        check("controller.learning.update_interval", self.update_interval)?;
        check(
            "controller.learning.filter_time_constant",
            self.filter_time_constant,
        )?;
        check("controller.learning.min_information", self.min_information)?;
        check("controller.learning.residual_gate", self.residual_gate)?;
        check("controller.learning.model_rate", self.model_rate)?;
        check("controller.learning.offset_memory", self.offset_memory)?;
        check(
            "controller.learning.max_tracking_error",
            self.max_tracking_error,
        )?;
        check("controller.learning.residual_margin", self.residual_margin)?;
        let lam = self.forgetting_factor;
        if !(lam > 0.0 && lam <= 1.0) {
            return Err(Error::invalid(
                "controller.learning.forgetting_factor",
                "must be within (0, 1]",
                lam,
            ));
        }
        if self.force_map && self.mass {
            return Err(Error::invalid(
                "controller.learning.mass",
                "cannot learn together with controller.learning.force_map: the carriage equation (5) determines only the ratio of the forces to the mass, so one of them stays fixed (set force_map = false to learn the mass)",
                f64::NAN,
            ));
        }
        if self.enabled
            && !(self.force_map || self.friction || self.hysteresis || self.mass || self.offsets)
        {
            return Err(Error::invalid(
                "controller.learning.enabled",
                "learning is on but force_map, friction, hysteresis, mass and offsets are all false: nothing to learn",
                f64::NAN,
            ));
        }
        let r = self.update_interval / dt;
        if r < 1.0 - 1e-9 || (r - r.round()).abs() > 1e-6 {
            return Err(Error::invalid(
                "controller.learning.update_interval",
                "must be a whole multiple of controller.inner_sample_time",
                self.update_interval,
            ));
        }
        Ok(())
    }

    /// Inner samples per update.
    pub fn update_every(&self, dt: f64) -> u64 {
        (self.update_interval / dt).round().max(1.0) as u64
    }

    /// The bounds `[lo, hi]` of each slot's physical value (see [`super::basis`]) for the controller's
    /// model `model` with friction `friction`, hysteresis slip force `hysteresis` (0: none) and NMPC
    /// sample time `ts`: the given bounds, or by default
    /// Fbar within a factor 0.5..2 of the model's at each contraction, the odd part of f within +-
    /// the largest |f| of the model on the stroke, the mass within a factor 0.5..2, the viscous coefficient
    /// in [0, 200 N s/m], the Coulomb force in [0, the largest the NMPC's sample time admits with the
    /// other friction members at their upper bounds] (`nmpc::check_friction`) and the slip force in
    /// [0, 200 N] (or up to twice the model's), the static excess in [0, 10 N] (or up to twice the
    /// model's), the Coulomb force's upper bound taken with the excess at its upper bound. A given bound
    /// must contain the model's value
    /// (InvalidInput naming the key).
    pub fn bounds_for(
        &self,
        model: &AxisModel,
        friction: Option<&FrictionParams>,
        hysteresis: f64,
        ts: f64,
        start: &[f64; N_SLOTS],
    ) -> Result<[[f64; 2]; N_SLOTS]> {
        let mut out = [[0.0; 2]; N_SLOTS];
        let fbar = given(
            "controller.learning.bounds.fbar",
            self.bounds.fbar,
            Self::FBAR_FACTORS,
            1.0,
        )?;
        for s in Slot::FBAR {
            let v = start[s as usize];
            out[s as usize] = [fbar[0] * v, fbar[1] * v];
        }
        let f_max = f_largest(model);
        let f_odd = given(
            "controller.learning.bounds.f_odd",
            self.bounds.f_odd,
            [-f_max, f_max],
            0.0,
        )?;
        out[Slot::FOdd1 as usize] = f_odd;
        out[Slot::FOdd3 as usize] = f_odd;
        let m0 = model.mass;
        out[Slot::Mass as usize] = given(
            "controller.learning.bounds.mass",
            self.bounds.mass,
            [0.5 * m0, 2.0 * m0],
            m0,
        )?;
        let (c0, d0) = friction.map_or((0.0, 0.0), |f| (f.coulomb, f.viscous));
        let viscous = given(
            "controller.learning.bounds.viscous",
            self.bounds.viscous,
            [0.0, Self::VISCOUS_MAX.max(d0)],
            d0,
        )?;
        out[Slot::Viscous as usize] = viscous;
        let offset = given(
            "controller.learning.bounds.offset",
            self.bounds.offset,
            [-Self::OFFSET_MAX, Self::OFFSET_MAX],
            0.0,
        )?;
        out[Slot::Offset as usize] = offset;
        out[Slot::Hysteresis as usize] = given(
            "controller.learning.bounds.hysteresis",
            self.bounds.hysteresis,
            [0.0, Self::HYSTERESIS_MAX.max(2.0 * hysteresis)],
            hysteresis,
        )?;
        let e0 = friction.map_or(0.0, |f| f.static_force - f.coulomb);
        let static_excess = given(
            "controller.learning.bounds.static_excess",
            self.bounds.static_excess,
            [e0.min(0.0), Self::STATIC_EXCESS_MAX.max(2.0 * e0)],
            e0,
        )?;
        out[Slot::Static as usize] = static_excess;
        let excess = static_excess[1];
        let vs = friction.map_or(FrictionParams::RIG.stribeck_velocity, |f| {
            f.stribeck_velocity
        });
        // The largest Coulomb force with damping 0.9 (< 1) at the viscous upper bound and the lowest mass.
        let m_lo = if self.mass {
            out[Slot::Mass as usize][0]
        } else {
            m0
        };
        let room =
            0.9 * m_lo / ts - viscous[1] - excess.abs() * (2.0 / std::f64::consts::E).sqrt() / vs;
        let c_hi = (room * CONTROLLER_FRICTION_SMOOTHING - excess.max(0.0)).max(c0);
        out[Slot::Coulomb as usize] = given(
            "controller.learning.bounds.coulomb",
            self.bounds.coulomb,
            [0.0, c_hi],
            c0,
        )?;
        Ok(out)
    }
}

impl Default for LearningConfig {
    fn default() -> Self {
        Self::OFF
    }
}

/// The bound `b` if given (finite, lo <= hi, containing `value`), else `default`.
fn given(
    key: &'static str,
    b: Option<[f64; 2]>,
    default: [f64; 2],
    value: f64,
) -> Result<[f64; 2]> {
    let Some([lo, hi]) = b else {
        return Ok(default);
    };
    if !(lo.is_finite() && hi.is_finite()) || lo > hi {
        return Err(Error::invalid(
            key,
            "must be [lo, hi] with finite lo <= hi",
            if lo.is_finite() { hi } else { lo },
        ));
    }
    if !(lo <= value && value <= hi) {
        return Err(Error::invalid(
            key,
            "must contain the model's value (given as the last number; for fbar a factor, 1)",
            value,
        ));
    }
    Ok([lo, hi])
}

/// The largest |f(dl)| of the model on the stroke (sampled finely), N.
fn f_largest(model: &AxisModel) -> f64 {
    let n = 64;
    (0..=n)
        .map(|i| {
            model
                .force_map
                .f
                .eval(model.dl_max * f64::from(i) / f64::from(n))
                .abs()
        })
        .fold(0.0, f64::max)
}
