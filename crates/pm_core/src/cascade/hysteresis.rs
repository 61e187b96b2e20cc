//! The controller's hysteresis model (`[controller.model] hysteresis`, or learned): the plant's
//! Maxwell-slip model ([`MaxwellSlip`], one implementation) run on each muscle's measured contraction
//! every inner sample. Its force enters the force characteristic (4) of the controller's model as in the
//! plant, `F = Fbar p - f - F_H`, so that the carriage's model force is
//! `F_l - F_r - (F_H,l - F_H,r)`. The observer subtracts it at the measurement each sample (the estimate
//! is what remains) and so does the supervisor's prediction; the flat inputs (47) and the NMPC hold it
//! over the horizon like the disturbance estimate, evaluated one NMPC sample ahead on the reference
//! (`AxisController`'s `hysteresis_ahead`).
//!
//! The sliders run at unit slip force: `F_H = F_s (p - p_atm)^+ / p_ref e(dl)` is linear in the slip force
//! `F_s`, which the online estimator may learn; [`HysteresisModel::unit_net`] is its regressor.

use crate::consts::P_ATM;
use crate::effects::MaxwellSlip;
use crate::params::HysteresisParams;

/// The hysteresis state of both muscles.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HysteresisModel {
    params: HysteresisParams,
    /// Left and right, at unit slip force.
    slip: [MaxwellSlip; 2],
}

impl HysteresisModel {
    /// The model `params` (validated by the caller), both muscles relaxed at mid-stroke of `dl_max`.
    pub fn new(params: HysteresisParams, dl_max: f64) -> Self {
        let unit = HysteresisParams {
            force: 1.0,
            ..params
        };
        let mid = 0.5 * dl_max;
        HysteresisModel {
            params,
            slip: [MaxwellSlip::new(unit, mid), MaxwellSlip::new(unit, mid)],
        }
    }

    /// The parameters (the slip force that is in use).
    pub fn params(&self) -> &HysteresisParams {
        &self.params
    }

    /// Sets the slip force, N (a learned one).
    pub fn set_force(&mut self, force: f64) {
        self.params.force = force;
    }

    /// Relaxes both muscles at carriage position `x` (contractions `x` and `dl_max - x`).
    pub fn relax(&mut self, x: f64, dl_max: f64) {
        self.slip[0].relax(x);
        self.slip[1].relax(dl_max - x);
    }

    /// `(F_H,l - F_H,r) / F_s` at position `x` and pressures `p_l`, `p_r` (Pa, absolute), the sliders
    /// moved as far as `x` demands without storing it.
    #[inline]
    pub fn unit_net(&self, x: f64, p_l: f64, p_r: f64, dl_max: f64) -> f64 {
        self.slip[0].force(x, p_l - P_ATM) - self.slip[1].force(dl_max - x, p_r - P_ATM)
    }

    /// `F_H,l - F_H,r` at `x`, `p_l`, `p_r`, N.
    #[inline]
    pub fn net(&self, x: f64, p_l: f64, p_r: f64, dl_max: f64) -> f64 {
        self.params.force * self.unit_net(x, p_l, p_r, dl_max)
    }

    /// Moves the sliders to position `x` (after a sample).
    #[inline]
    pub fn update(&mut self, x: f64, dl_max: f64) {
        self.slip[0].update(x);
        self.slip[1].update(dl_max - x);
    }
}
