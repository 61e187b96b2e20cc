//! Reduced-order disturbance observer of paper §5.2 with an integrator disturbance model.
//!
//! From the equation of motion (5), `m dv/dt = F - F_U` with `F = F_l - F_r` from the measured pressures
//! and the controller's (datasheet, unclipped) force map, and `dF_U/dt = 0`: the estimate
//! `F_U_hat = z - lambda m v` with `dz/dt = lambda (F - F_U_hat)` has the error dynamics
//! `d(F_U - F_U_hat)/dt = -lambda (F_U - F_U_hat)`. Discretised by Euler at the inner sample Dt,
//! `z_{k+1} = z_k + Dt lambda (F_k - (z_k - lambda m v_k))`; `lambda Dt < 1` is required. The estimate
//! starts at 0.
//!
//! Which estimate sample k uses is a choice ([`ObserverEstimate`]): the one after that sample's update,
//! `z_{k+1} - lambda m v_k`, which already contains the current measurement (the default), or the one
//! before it, `z_k - lambda m v_k`. Both are causal. On a plant 10 kg heavier than the model, with
//! simultaneous moves, the first gives 1.93 mm against 2.62 mm max position error.
//!
//! With friction in the controller's model ([`DisturbanceObserver::set_friction`]) the model of (5) is
//! `m dv/dt = F - F_R(v) - F_U`: `F` is replaced by `F - F_R(v)` at the measured velocity (smoothed at
//! zero velocity, [`crate::model::OBSERVER_FRICTION_SMOOTHING`], narrower than the NMPC's), so that the
//! estimate is what the model's friction leaves of the disturbance, not the whole of it.

use crate::error::{finite, Error, Result};
use crate::limits::check;
use crate::model::OBSERVER_FRICTION_SMOOTHING;
use crate::params::{AxisModel, FrictionParams};

/// Which Euler estimate a sample uses (`controller.observer_estimate`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ObserverEstimate {
    /// `z_{k+1} - lambda m v_k`: after the sample's own update (default).
    #[default]
    AfterUpdate,
    /// `z_k - lambda m v_k`: before it.
    BeforeUpdate,
}

impl ObserverEstimate {
    /// The scenario name.
    pub fn name(self) -> &'static str {
        match self {
            ObserverEstimate::AfterUpdate => "after_update",
            ObserverEstimate::BeforeUpdate => "before_update",
        }
    }

    /// From the scenario name (`"after_update"` | `"before_update"`).
    pub fn from_name(name: &str) -> Result<Self> {
        match name {
            "after_update" => Ok(ObserverEstimate::AfterUpdate),
            "before_update" => Ok(ObserverEstimate::BeforeUpdate),
            _ => Err(Error::invalid(
                "controller.observer_estimate",
                "must be \"after_update\" or \"before_update\"",
                f64::NAN,
            )),
        }
    }
}

/// One observer update, computed but not yet stored.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ObserverUpdate {
    /// The estimate for this sample, N.
    pub f_hat: f64,
    /// The integrator state after this sample.
    z_next: f64,
}

/// The disturbance observer.
#[derive(Debug, Clone)]
pub struct DisturbanceObserver {
    model: AxisModel,
    lambda: f64,
    dt: f64,
    z: f64,
    f_hat: f64,
    started: bool,
    estimate: ObserverEstimate,
    friction: Option<FrictionParams>,
}

impl DisturbanceObserver {
    /// An observer of bandwidth `lambda` (1/s) updated every `dt` (s) on the controller's model.
    pub fn new(model: AxisModel, lambda: f64, dt: f64) -> Result<Self> {
        check("controller.observer_bandwidth", lambda)?;
        check("controller.inner_sample_time", dt)?;
        if lambda * dt >= 1.0 {
            return Err(Error::invalid(
                "controller.observer_bandwidth",
                "observer_bandwidth * inner_sample_time must be below 1",
                lambda * dt,
            ));
        }
        Ok(DisturbanceObserver {
            model,
            lambda,
            dt,
            z: 0.0,
            f_hat: 0.0,
            started: false,
            estimate: ObserverEstimate::BeforeUpdate,
            friction: None,
        })
    }

    /// Sets the friction of the observer's model (None: the paper's frictionless model, the default);
    /// no allocation. The estimate is not reset: it moves to the new remainder at the observer's
    /// bandwidth.
    pub fn set_friction(&mut self, friction: Option<FrictionParams>) {
        self.set_model(self.model, friction, None);
    }

    /// Replaces the observer's model (force map, mass) and friction, e.g. by a learned one; no allocation.
    /// With the measurement `meas` at which the change happens, the estimate moves by the change of the
    /// model's force there, `F_U_hat' = F_U_hat + (F' - F_R'(v)) - (F - F_R(v)) + known`, `known` the
    /// change of the force the caller adds to the model's ([`DisturbanceObserver::peek`]): the remainder
    /// the new model leaves, at once instead of at the observer's bandwidth, so that the force the
    /// controller asks for stays continuous (bumpless). Without a measurement the estimate stays.
    pub fn set_model(
        &mut self,
        model: AxisModel,
        friction: Option<FrictionParams>,
        meas: Option<([f64; 4], f64)>,
    ) {
        if let Some((m, known)) = meas {
            let before = self.model_force(m);
            let mv = self.lambda * self.model.mass * m[1];
            let (old_model, old_friction) = (self.model, self.friction);
            self.model = model;
            self.friction = friction;
            let shift =
                self.model_force(m) - before + known + self.lambda * self.model.mass * m[1] - mv;
            if shift.is_finite() {
                self.z += shift;
            } else {
                self.model = old_model;
                self.friction = old_friction;
            }
        } else {
            self.model = model;
            self.friction = friction;
        }
    }

    /// The model's force `F - F_R(v)` at the measurement `(x_S, v_S, p_l, p_r)`.
    #[inline]
    pub fn model_force(&self, meas: [f64; 4]) -> f64 {
        let [x, v, p_l, p_r] = meas;
        let force = self.model.net_force(x, p_l, p_r);
        match &self.friction {
            Some(f) => force - f.smoothed(v, OBSERVER_FRICTION_SMOOTHING),
            None => force,
        }
    }

    /// The friction of the observer's model, if any.
    pub fn friction(&self) -> Option<&FrictionParams> {
        self.friction.as_ref()
    }

    /// The same observer using the estimate `e` (a new observer uses [`ObserverEstimate::BeforeUpdate`];
    /// the cascade's default is [`ObserverEstimate::AfterUpdate`]).
    pub fn with_estimate(mut self, e: ObserverEstimate) -> Self {
        self.estimate = e;
        self
    }

    /// Restarts with the estimate 0.
    pub fn reset(&mut self) {
        self.z = 0.0;
        self.f_hat = 0.0;
        self.started = false;
    }

    /// The current estimate of F_U, N.
    pub fn estimate(&self) -> f64 {
        self.f_hat
    }

    /// One inner sample with the measured `(x_S, v_S, p_l, p_r)`; returns the estimate for this sample.
    /// Non-finite input is rejected and leaves the observer unchanged.
    pub fn update(&mut self, meas: [f64; 4]) -> Result<f64> {
        let next = self.peek(meas, 0.0)?;
        self.commit(next);
        Ok(next.f_hat)
    }

    /// The update of [`DisturbanceObserver::update`] computed without storing it (for callers that must
    /// leave everything unchanged when a later part of their step fails); store it with `commit`.
    ///
    /// `known` is a force the caller knows beside the model's (the controller's hysteresis,
    /// `-(F_H,l - F_H,r)`), added to `F - F_R(v)`: the estimate is what remains beside it too.
    pub fn peek(&self, meas: [f64; 4], known: f64) -> Result<ObserverUpdate> {
        let [x, v, p_l, p_r] = meas;
        finite("x_S", x)?;
        finite("v_S", v)?;
        finite("p_l", p_l)?;
        finite("p_r", p_r)?;
        let mv = self.lambda * self.model.mass * v;
        // F_U_hat = 0 at the start.
        let z = if self.started { self.z } else { mv };
        let force = self.model_force(meas) + known;
        let z_next = z + self.dt * self.lambda * (force - (z - mv));
        let f_hat = match self.estimate {
            ObserverEstimate::AfterUpdate => z_next - mv,
            ObserverEstimate::BeforeUpdate => z - mv,
        };
        Ok(ObserverUpdate { f_hat, z_next })
    }

    /// Stores an update computed by [`DisturbanceObserver::peek`].
    pub fn commit(&mut self, u: ObserverUpdate) {
        self.z = u.z_next;
        self.f_hat = u.f_hat;
        self.started = true;
    }
}

#[cfg(test)]
#[allow(clippy::panic, clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;

    /// A carriage driven by a known force with a constant disturbance: the estimate converges to it at
    /// the observer's rate.
    #[test]
    fn estimates_a_constant_disturbance_at_its_bandwidth() {
        let model = AxisModel::NOMINAL;
        let (lambda, dt) = (60.0, 1e-3);
        let mut obs = DisturbanceObserver::new(model, lambda, dt).unwrap();
        let f_u = 40.0;
        let (mut x, mut v) = (0.155, 0.0);
        let (p_l, p_r) = (4.2e5, 4e5);
        let mut est = Vec::new();
        for _ in 0..200 {
            est.push(obs.update([x, v, p_l, p_r]).unwrap());
            let a = (model.net_force(x, p_l, p_r) - f_u) / model.mass;
            // Exact integration over dt for constant acceleration.
            x += v * dt + 0.5 * a * dt * dt;
            v += a * dt;
        }
        assert_eq!(est[0], 0.0);
        // After one time constant (1/60 s = ~17 samples) the error is about e^-1 of the initial.
        let e17 = (f_u - est[17]) / f_u;
        assert!((e17 - (-1.0f64).exp()).abs() < 0.05, "{e17}");
        assert!((est[199] - f_u).abs() < 1e-3, "{}", est[199]);
    }

    /// A carriage moving at 0.05 m/s against the model's friction (smoothed) and a constant disturbance,
    /// the pressures those of (47): with the friction in the observer's model the estimate is the
    /// disturbance alone, without it the disturbance and the friction.
    #[test]
    fn with_the_model_friction_estimates_what_remains() {
        let model = AxisModel::NOMINAL;
        let fr = FrictionParams::RIG;
        let (f_u, v) = (25.0, 0.05);
        let f_r = fr.smoothed(v, OBSERVER_FRICTION_SMOOTHING);
        let run = |friction: Option<FrictionParams>| {
            let mut obs = DisturbanceObserver::new(model, 60.0, 1e-3).unwrap();
            obs.set_friction(friction);
            let mut last = 0.0;
            for k in 0..500 {
                let x = 0.1 + v * k as f64 * 1e-3;
                let p = crate::flat::desired_pressures(&model, x, 0.0, 4e5, f_r + f_u);
                last = obs.update([x, v, p[0], p[1]]).unwrap();
            }
            last
        };
        assert!(f_r > 15.0, "{f_r}");
        let (with, without) = (run(Some(fr)), run(None));
        assert!((with - f_u).abs() < 1e-6, "{with}");
        assert!(
            (without - f_u - f_r).abs() < 1e-6,
            "{without} vs {}",
            f_u + f_r
        );
    }

    #[test]
    fn rejects_bad_settings_and_input_without_changing_state() {
        let m = AxisModel::NOMINAL;
        assert!(DisturbanceObserver::new(m, 1000.0, 1e-3).is_err());
        assert!(DisturbanceObserver::new(m, -1.0, 1e-3).is_err());
        let mut obs = DisturbanceObserver::new(m, 60.0, 1e-3).unwrap();
        obs.update([0.1, 0.01, 4e5, 4e5]).unwrap();
        let before = (obs.z, obs.f_hat);
        assert!(obs.update([0.1, f64::NAN, 4e5, 4e5]).is_err());
        assert_eq!((obs.z, obs.f_hat), before);
    }
}
