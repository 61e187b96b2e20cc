//! The NMPC's state: its settings and model, the horizon and every work buffer, all allocated at
//! construction, and the read-only views of them.

use super::config::{Discretisation, NmpcConfig};
use super::info::StepInfo;
use super::rollout::{Dynamics, Stage};
use super::solver::{Layout, Linear};
use super::terminal;
use crate::error::{Error, Result};
use crate::limits::Section;
use crate::model::CONTROLLER_FRICTION_SMOOTHING;
use crate::params::{AxisModel, FrictionParams};

/// The NMPC with its horizon and all work buffers.
#[derive(Debug, Clone)]
pub struct Nmpc {
    pub(super) cfg: NmpcConfig,
    pub(super) model: AxisModel,
    /// The friction of the prediction model (None: frictionless, the default).
    pub(super) friction: Option<FrictionParams>,
    pub(super) dynamics: Dynamics,
    pub(super) lay: Layout,
    pub(super) lin: Linear,
    /// Horizon `u_{k,M}` (2M), the initial vector of the next sample.
    pub(super) u: Vec<f64>,
    pub(super) has_horizon: bool,
    /// Working / improved vector `v_{k,M}`.
    pub(super) v: Vec<f64>,
    pub(super) v_try: Vec<f64>,
    /// The shifted horizon being built (terminal path, Armijo off), swapped into `u` on commit.
    pub(super) next: Vec<f64>,
    pub(super) du: Vec<f64>,
    pub(super) xs: Vec<[f64; 2]>,
    pub(super) stages: Vec<Stage>,
    pub(super) jac: Vec<f64>,
    pub(super) e: Vec<f64>,
    pub(super) e_try: Vec<f64>,
    /// The specialised terminal-rows path applies (Euler, two rows), see `terminal`.
    pub(super) terminal: bool,
    /// Per-stage work of the terminal-rows path.
    pub(super) slots: Vec<terminal::Slot>,
    /// The scaled model of the terminal-rows path (its disturbance set per sample).
    pub(super) scaled: terminal::Scaled,
}

impl Nmpc {
    /// A controller on the datasheet model with mass `cfg.model_mass`; validates `cfg`.
    pub fn new(cfg: NmpcConfig) -> Result<Self> {
        cfg.validate()?;
        let model = AxisModel::nominal_with_mass(cfg.model_mass)
            .map_err(|_| Error::invalid("controller.model_mass", "must be > 0", cfg.model_mass))?;
        Self::with_model(cfg, model)
    }

    /// A controller on another axis model (tests, studies); `cfg.model_mass` is ignored, the model's mass
    /// is used.
    pub fn with_model(cfg: NmpcConfig, model: AxisModel) -> Result<Self> {
        cfg.validate()?;
        model.validate(Section::ControllerModel)?;
        let m = cfg.horizon;
        let dynamics = Dynamics::new(&model, cfg.sample_time, cfg.discretisation);
        let lay = Layout::new(
            m,
            &cfg.intermediate_points,
            cfg.constraint_penalty,
            cfg.pressure_limits,
            cfg.mean_pressure_weight,
            (cfg.discretisation == Discretisation::Euler).then_some(cfg.sample_time),
        );
        let rows = lay.rows;
        let terminal = cfg.discretisation == Discretisation::Euler && rows == 2;
        Ok(Nmpc {
            scaled: terminal::Scaled::new(&dynamics),
            terminal,
            slots: vec![[0.0; 4]; if terminal { m } else { 0 }],
            lin: Linear::new(rows),
            u: vec![0.0; 2 * m],
            has_horizon: false,
            v: vec![0.0; 2 * m],
            v_try: vec![0.0; 2 * m],
            next: vec![0.0; 2 * m],
            du: vec![0.0; 2 * m],
            xs: vec![[0.0; 2]; m + 1],
            stages: vec![Stage::default(); m],
            jac: vec![0.0; rows * 2 * m],
            e: vec![0.0; rows],
            e_try: vec![0.0; rows],
            cfg,
            model,
            friction: None,
            dynamics,
            lay,
        })
    }

    /// Sets the guideway friction of the prediction model (44): `a` gains `-F_R(v)/m`, `F_R` smoothed at
    /// zero velocity ([`FrictionParams::smoothed`] with [`CONTROLLER_FRICTION_SMOOTHING`]), and the stage
    /// Jacobians its derivative. None (the default) is the paper's frictionless model. No allocation, so
    /// an online estimator may call it between samples; an invalid friction (see [`check_friction`]) is
    /// `InvalidInput` naming the `controller.model.friction` key and changes nothing.
    pub fn set_friction(&mut self, friction: Option<FrictionParams>) -> Result<()> {
        self.set_model(self.model, friction)
    }

    /// Replaces the prediction model (44) (force map, mass) and its friction, e.g. by a learned one: the
    /// next sample predicts with them. No allocation. A model that fails its checks (Fbar > 0 on the
    /// stroke, a friction the sample time admits, see [`check_friction`]) is `InvalidInput` and changes
    /// nothing.
    pub fn set_model(&mut self, model: AxisModel, friction: Option<FrictionParams>) -> Result<()> {
        self.check_model(&model, friction.as_ref())?;
        let mut dynamics = Dynamics::new(&model, self.cfg.sample_time, self.cfg.discretisation);
        dynamics.set_friction(friction.as_ref());
        self.model = model;
        self.friction = friction;
        self.dynamics = dynamics;
        self.scaled = terminal::Scaled::new(&self.dynamics);
        Ok(())
    }

    /// The checks of [`Nmpc::set_model`] alone: `InvalidInput` naming the key if it would refuse the
    /// model.
    pub fn check_model(&self, model: &AxisModel, friction: Option<&FrictionParams>) -> Result<()> {
        model.validate(Section::ControllerModel)?;
        if let Some(f) = friction {
            check_friction(f, self.cfg.sample_time, model.mass)?;
        }
        Ok(())
    }

    /// The friction of the prediction model, if any.
    pub fn friction(&self) -> Option<&FrictionParams> {
        self.friction.as_ref()
    }

    /// The settings.
    pub fn config(&self) -> &NmpcConfig {
        &self.cfg
    }

    /// The controller's axis model (its friction: [`Nmpc::friction`]).
    pub fn model(&self) -> &AxisModel {
        &self.model
    }

    /// Horizon M.
    pub fn horizon(&self) -> usize {
        self.cfg.horizon
    }

    /// Number of error rows of `J` and `e`.
    pub fn rows(&self) -> usize {
        self.lay.rows
    }

    /// Number of error points (targets per step): the intermediate points plus M.
    pub fn error_points(&self) -> usize {
        self.lay.points.len()
    }

    /// The horizon vector the next sample starts from (2M, stacked `p_l, p_r`).
    pub fn horizon_inputs(&self) -> &[f64] {
        &self.u
    }

    /// The improved vector `v_{k,M}` of the last step (clamped, before the shift); unspecified after a
    /// step that returned an error (the horizon itself is then unchanged).
    pub fn improved(&self) -> &[f64] {
        &self.v
    }

    /// `info` with the applied input (33) and the next one from the improved vector `self.v`.
    pub(super) fn applied(&self, mut info: StepInfo, u_append: [f64; 2]) -> StepInfo {
        info.u_apply = [self.v[0], self.v[1]];
        info.u_next = match self.v.get(2..4) {
            Some(&[a, b]) => [a, b],
            _ => u_append,
        };
        info
    }
}

/// Checks a friction of the controller's model: every member within its range
/// (`controller.model.friction.*`), and the smoothed friction's largest slope small enough for the
/// prediction model's sample time: `t_s max|F_R'| / m < 1` ([`FrictionParams::max_slope`]). Beyond it one
/// Euler step (45) of `m dv/dt = -F_R(v)` overshoots zero velocity (the factor `1 - t_s F_R'/m` is
/// negative), and the prediction near rest alternates in sign. At t_s = 5 ms and 30 kg the default friction
/// (15 N, 20 N, 0.02 m/s, 50 N s/m) gives 0.38, twice it 0.75.
pub fn check_friction(f: &FrictionParams, sample_time: f64, mass: f64) -> Result<()> {
    f.validate(Section::ControllerModel)?;
    let damping = sample_time * f.max_slope(CONTROLLER_FRICTION_SMOOTHING) / mass;
    if damping.is_nan() || damping >= 1.0 {
        return Err(Error::invalid(
            "controller.model.friction",
            "is too steep for the NMPC's sample time: t_s (d_v + max(F_C, F_S)/v_eps + |F_S - F_C| sqrt(2/e)/v_s) / mass must be below 1 (v_eps = 0.01 m/s, the controller's smoothing at zero velocity; from 1 on, one Euler step (45) of the friction alone reverses the predicted velocity)",
            damping,
        ));
    }
    Ok(())
}
