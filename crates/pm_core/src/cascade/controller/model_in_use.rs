//! The model the controller uses and how it changes: the configured model, the learned one
//! (`[controller.learning]`, handed over in two phases so that a model the NMPC refuses is an error of the
//! step), the friction and hysteresis feedforward of (47), the NMPC and the observer, and the pressure
//! sensors' calibration and learned offsets taken off the measurement.

use super::super::hysteresis::HysteresisModel;
use super::super::step::{Stage, StepFailure};
use super::AxisController;
use crate::error::{finite, Error, Result};
use crate::learning::{LearningConfig, Model, OnlineEstimator};
use crate::params::{AxisModel, FrictionParams, HysteresisParams};

impl AxisController {
    /// The controller's axis model in use: `[controller.model]`, or with learning on the learned one (its
    /// friction: [`AxisController::model_friction`]).
    pub fn model(&self) -> &AxisModel {
        &self.model
    }

    /// The guideway friction of the controller's model in use (`[controller.model] friction`, or the
    /// learned one; None: none, the default), which the flat inputs (47), the NMPC's prediction model and
    /// the observer use.
    pub fn model_friction(&self) -> Option<&FrictionParams> {
        self.friction.as_ref()
    }

    /// The online estimator, with learning on.
    pub fn learning(&self) -> Option<&OnlineEstimator> {
        self.learning.as_ref()
    }

    /// The pressure sensors' learned offsets in use `[b_l, b_r]` (Pa; 0 without learning): the controller
    /// uses the measured pressures less these and the calibration's.
    pub fn pressure_offsets(&self) -> [f64; 2] {
        self.learning
            .as_ref()
            .map_or([0.0; 2], OnlineEstimator::offsets)
    }

    /// The start-up calibration of the pressure sensors: with both muscles vented (at the ambient
    /// pressure `ambient`, Pa) they read `vented = (p_l,S, p_r,S)`; their offsets `vented - ambient` are
    /// taken off every later reading (beside the learned difference, with learning on). A reading that
    /// is not finite, or an offset above 1 bar, is `InvalidInput` naming it, and nothing changes. Call it
    /// before `reset`; no allocation.
    pub fn calibrate_pressure_offsets(&mut self, vented: [f64; 2], ambient: f64) -> Result<()> {
        let ambient = finite("calibration.ambient", ambient)?;
        let names = ["calibration.p_l", "calibration.p_r"];
        let mut b = [0.0; 2];
        for i in 0..2 {
            b[i] = finite(names[i], vented[i])? - ambient;
            if b[i].abs() > LearningConfig::OFFSET_MAX {
                return Err(Error::invalid(
                    names[i],
                    "reads more than 1 bar off the ambient pressure with the muscle vented: not an offset to calibrate",
                    vented[i],
                ));
            }
        }
        self.calibration = b;
        Ok(())
    }

    /// The offsets of the start-up calibration `[b_l, b_r]`, Pa (0 without one).
    pub fn pressure_calibration(&self) -> [f64; 2] {
        self.calibration
    }

    /// `reset_fault` of learning: the prior model goes in use again (at the revert's rate) and the
    /// estimate restarts from it. Nothing without learning.
    pub fn revert_learning(&mut self) {
        if let Some(est) = &mut self.learning {
            est.revert_to_prior();
        }
    }

    /// Holds learning for the next steps while `hold` (the supervisor's levels 2 and 3: a faulty or
    /// replaced measurement must not teach the model).
    pub fn set_learning_hold(&mut self, hold: bool) {
        self.learning_hold = hold;
    }

    /// The hysteresis model in use (`[controller.model] hysteresis`, or the learned slip force), if any.
    pub fn model_hysteresis(&self) -> Option<&HysteresisParams> {
        self.hysteresis.as_ref().map(HysteresisModel::params)
    }

    /// Puts the model `m` in use: the NMPC's prediction model, the observer, the flat inputs (47), the
    /// hysteresis' slip force and the supervisor's prediction. With the measurement `meas` at which it
    /// happens (a learned model) the observer's estimate moves by the change of the model's force there,
    /// so that the force the controller asks for stays continuous. No allocation; a model the NMPC refuses
    /// (`Nmpc::set_model`) is `InvalidInput` naming the key, and nothing changes.
    fn put_model(&mut self, m: Model, meas: Option<[f64; 4]>) -> Result<()> {
        self.nmpc.set_model(m.axis, m.friction)?;
        if let (Some(h), Some(p)) = (&mut self.hysteresis, m.hysteresis) {
            h.set_force(p.force);
        }
        let shift = meas.map(|meas| {
            let f_h = self.hysteresis_at(meas).1;
            let known = self.f_h - f_h;
            self.f_h = f_h;
            (meas, known)
        });
        self.observer.set_model(m.axis, m.friction, shift);
        self.model = m.axis;
        self.friction = m.friction;
        Ok(())
    }

    /// `F_H,l - F_H,r` that the flat inputs (47) and the NMPC hold over the horizon of the sample at inner
    /// index `k`: at the reference position one NMPC sample ahead (the end of the first input's
    /// interval), the sliders moved there from their measured state, at the measured pressures (0
    /// without hysteresis). Held at the measured contraction instead, the pressure loops lag the force's
    /// flip at each reversal by the sample: on `rig_hard` with a slip force of 75 N the paper's settings
    /// reached 2.56 mm max |e_x|, one sample ahead 1.43 mm (two: 1.42 mm, four: 1.40 mm, but `tuned`
    /// 0.40, 0.42 and 0.65 mm for one, two and four).
    #[inline]
    pub(super) fn hysteresis_ahead(&self, k: usize, meas: [f64; 4]) -> f64 {
        match &self.hysteresis {
            Some(h) => {
                let x = self.reference_at(k + self.ratio).x;
                h.net(x, meas[2], meas[3], self.model.dl_max)
            }
            None => 0.0,
        }
    }

    /// `(F_H,l - F_H,r) / F_s` and `F_H,l - F_H,r` of the hysteresis model at the measurement (0
    /// without).
    #[inline]
    pub(super) fn hysteresis_at(&self, meas: [f64; 4]) -> (f64, f64) {
        let [x, _, p_l, p_r] = meas;
        match &self.hysteresis {
            Some(h) => {
                let u = h.unit_net(x, p_l, p_r, self.model.dl_max);
                (u, h.params().force * u)
            }
            None => (0.0, 0.0),
        }
    }

    /// Replaces the friction of the controller's model at run time (None: none), the way learning
    /// replaces the model: the next step's flat inputs (47), NMPC prediction and observer use it. No
    /// allocation, bounded work. An invalid friction (a member outside its range, or too steep for the
    /// NMPC's sample time, see [`crate::nmpc::check_friction`]) is `InvalidInput` naming the key, and
    /// nothing changes.
    pub fn set_model_friction(&mut self, friction: Option<FrictionParams>) -> Result<()> {
        let m = Model {
            axis: self.model,
            friction,
            hysteresis: self.model_hysteresis().copied(),
        };
        self.put_model(m, None)
    }

    /// Learning's proposal for this step (the measurement `calibrated` after the start-up calibration,
    /// `meas` corrected, `F_H,l - F_H,r = f_h`, `h_unit`, the tracking error `e_x`): the model to put in
    /// use (its offsets with it), checked with the NMPC's rules before the step commits anything. A model the NMPC
    /// would refuse is an error of this step (the estimator has taken the sample; the model in use stays).
    pub(super) fn propose_model(
        &mut self,
        calibrated: [f64; 4],
        meas: [f64; 4],
        f_h: f64,
        h_unit: f64,
        e_x: f64,
    ) -> std::result::Result<Option<Model>, StepFailure> {
        let force = self.observer.model_force(meas) - f_h;
        let hold = self.learning_hold;
        let learned = self.learning.as_mut().and_then(|est| {
            est.propose(calibrated, force, h_unit, e_x, hold)
                .then(|| est.proposed_model())
        });
        if let Some(m) = &learned {
            if let Err(e) = self.nmpc.check_model(&m.axis, m.friction.as_ref()) {
                if let Some(est) = &mut self.learning {
                    est.discard();
                }
                return Err(StepFailure::new(Stage::Outer, e));
            }
        }
        Ok(learned)
    }

    /// Puts the model [`AxisController::propose_model`] proposed in use at the measurement `meas`
    /// (after the step committed). It passed the NMPC's checks; should it still be refused, that is
    /// the step's error, never dropped.
    pub(super) fn accept_model(
        &mut self,
        learned: Option<Model>,
        meas: [f64; 4],
    ) -> std::result::Result<(), StepFailure> {
        // The offsets go in use with the model (the estimator's, read by `pressure_offsets`).
        if let Some(est) = &mut self.learning {
            est.accept();
        }
        if let Some(m) = learned {
            self.put_model(m, Some(meas))
                .map_err(|e| StepFailure::new(Stage::Outer, e))?;
        }
        Ok(())
    }

    /// The measurement with the pressure sensors' learned offsets taken off (unchanged without learning).
    #[inline]
    pub(super) fn corrected(&self, [x, v, p_l, p_r]: [f64; 4]) -> [f64; 4] {
        let [b_l, b_r] = self.pressure_offsets();
        let [c_l, c_r] = self.calibration;
        [x, v, p_l - c_l - b_l, p_r - c_r - b_r]
    }
}
