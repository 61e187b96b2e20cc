//! The outer loop: nonlinear model predictive control of the carriage position, paper §4-§5.1,
//! eqs. (17)-(45); the desired inputs (47) it appends come from [`crate::flat`].
//!
//! Each sample ([`Nmpc::step`]): rollout (19) of the model (44) discretised by Euler (45) or Heun, the
//! error rows (20) (plus the intermediate points (40), the input-constraint penalty (38)-(39) and an
//! optional mean-pressure row), the Jacobian (37) by the chain rule (34) with the analytic A_i, B_i
//! (35)-(36), `S = J J^T` regularised by (28) with `mu = max(mu_relative * trace(S), mu_min)`, Cholesky,
//! the minimum-norm step (29) with the Armijo width of (30), clamping to the pressure limits, the applied
//! input (33) and the shift with the appended desired input (31). With the inverse-model initialisation
//! (41)-(43) the caller passes the (47) vector over the horizon instead of the shifted one.
//!
//! Choices where the paper is silent: the improved vector is clamped after every iteration (so each
//! linearisation point is feasible; the penalty rows then act through the Armijo trials and on an appended
//! `u_d` outside the limits); the appended `u_d` itself is not clamped; the mean-pressure row's target is
//! the mean of `u_d`, which equals `p_Md(t_k + M t_s)` by (47); with `iterations > 1` the loop stops early
//! only if the error is exactly zero.
//!
//! Every buffer is allocated in [`Nmpc::new`]; `step`, `predict`, `jacobian` and `reset` allocate
//! nothing, never panic and do bounded work. Invalid input is rejected before anything but the work
//! buffers changes (the horizon is untouched).

mod config;
mod rollout;
mod solver;
mod terminal;

pub use config::{Discretisation, Initialisation, NmpcConfig, MAX_HORIZON, MAX_ITERATIONS};
pub use rollout::{Dynamics, Stage};
pub use solver::{ARMIJO_C, ARMIJO_HALVINGS};

use crate::error::{Error, Result};
use crate::params::AxisModel;
use solver::{Layout, Linear};

/// Diagnostics of one sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepInfo {
    /// The applied input u_k (33), `[p_l, p_r]` in Pa.
    pub u_apply: [f64; 2],
    /// The second input of the improved vector (the `u_2` the inner loops interpolate toward); for M = 1
    /// the appended `u_d`.
    pub u_next: [f64; 2],
    /// `|e|` at the initial vector (all rows, penalty and mean-pressure rows included).
    pub error_norm_before: f64,
    /// `|e|` at the final improved (clamped) vector; NaN with Armijo off, which takes the step without
    /// rolling it out (`Nmpc::predict` of `Nmpc::improved` gives it). 0 when an iteration found the
    /// error exactly zero: it then takes no step and keeps its vector as it is, unclamped.
    pub error_norm_after: f64,
    /// Step width eta of the last iteration.
    pub step_width: f64,
    /// Norm of the last iteration's applied step `eta |du|` (before clamping).
    pub step_norm: f64,
    /// Regularisation mu of the last iteration.
    pub mu: f64,
    /// Iterations done (fewer than configured only if the error was exactly zero).
    pub iterations: usize,
}

/// The diagnostics before any iteration.
const NO_STEP: StepInfo = StepInfo {
    u_apply: [0.0; 2],
    u_next: [0.0; 2],
    error_norm_before: f64::NAN,
    error_norm_after: f64::NAN,
    step_width: 0.0,
    step_norm: 0.0,
    mu: 0.0,
    iterations: 0,
};

/// The terminal target of the terminal-rows path (its one error point).
fn terminal_target(targets: &[[f64; 2]]) -> Result<[f64; 2]> {
    targets
        .first()
        .copied()
        .ok_or_else(|| Error::invalid("x_target", "needs one target per error point", 0.0))
}

const NON_FINITE_PREDICTION: Error = Error::Solver {
    reason: "non-finite prediction error",
};
const NON_FINITE_STEP: Error = Error::Solver {
    reason: "non-finite Gauss-Newton step",
};

/// What one linearisation gives the step-width search.
struct Linearised {
    /// `1/2 |e|^2` at the linearisation point.
    phi0: f64,
    /// `1/2 |e|^2` after the full step.
    phi: f64,
    mu: f64,
    /// Directional derivative `e^T J du`.
    d: f64,
    /// `|du|^2`.
    du_sq: f64,
}

/// The NMPC with its horizon and all work buffers.
#[derive(Debug, Clone)]
pub struct Nmpc {
    cfg: NmpcConfig,
    model: AxisModel,
    dynamics: Dynamics,
    lay: Layout,
    lin: Linear,
    /// Horizon `u_{k,M}` (2M), the initial vector of the next sample.
    u: Vec<f64>,
    has_horizon: bool,
    /// Working / improved vector `v_{k,M}`.
    v: Vec<f64>,
    v_try: Vec<f64>,
    /// The shifted horizon being built (terminal path, Armijo off), swapped into `u` on commit.
    next: Vec<f64>,
    du: Vec<f64>,
    xs: Vec<[f64; 2]>,
    stages: Vec<Stage>,
    jac: Vec<f64>,
    e: Vec<f64>,
    e_try: Vec<f64>,
    /// The specialised terminal-rows path applies (Euler, two rows), see `terminal`.
    terminal: bool,
    /// Per-stage work of the terminal-rows path.
    slots: Vec<terminal::Slot>,
    /// The scaled model of the terminal-rows path (its disturbance set per sample).
    scaled: terminal::Scaled,
}

fn check_pair(field: &'static str, p: [f64; 2]) -> Result<()> {
    check_finite(field, &p)
}

/// The fast test first; the offending value is looked for only on failure.
#[inline]
fn check_finite(field: &'static str, u: &[f64]) -> Result<()> {
    if crate::error::all_finite(u) {
        return Ok(());
    }
    let bad = u
        .iter()
        .copied()
        .find(|v| !v.is_finite())
        .unwrap_or(f64::NAN);
    Err(Error::invalid(field, "must be finite", bad))
}

fn check_slice(field: &'static str, u: &[f64], len: usize) -> Result<()> {
    check_len(field, u, len)?;
    check_finite(field, u)
}

fn check_len(field: &'static str, u: &[f64], len: usize) -> Result<()> {
    if u.len() != len {
        return Err(Error::invalid(field, "must have length 2M", u.len() as f64));
    }
    Ok(())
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
        model.validate(crate::schema::Section::ControllerModel)?;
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
            dynamics,
            lay,
        })
    }

    /// The settings.
    pub fn config(&self) -> &NmpcConfig {
        &self.cfg
    }

    /// The controller's axis model.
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

    /// Sets the horizon (2M stacked inputs), e.g. to the inverse model (47) at start-up.
    pub fn reset(&mut self, u: &[f64]) -> Result<()> {
        check_slice("u", u, 2 * self.cfg.horizon)?;
        self.u.copy_from_slice(u);
        self.has_horizon = true;
        Ok(())
    }

    /// Predicted state `phi_M(x0, u)` (19) for 2M stacked inputs `u` and the disturbance `f_hat`.
    pub fn predict(&self, x0: [f64; 2], u: &[f64], f_hat: f64) -> Result<[f64; 2]> {
        check_pair("x0", x0)?;
        check_slice("u", u, 2 * self.cfg.horizon)?;
        crate::error::finite("f_hat", f_hat)?;
        let fu = self.dynamics.disturbance_acc(f_hat);
        let mut s = x0;
        for p in u.chunks_exact(2) {
            s = if self.dynamics.is_heun() {
                self.dynamics.step_heun(s, [p[0], p[1]], fu)
            } else {
                self.dynamics.step_euler(s, [p[0], p[1]], fu)
            };
        }
        Ok(s)
    }

    /// Jacobian (37) of all error rows at `(x0, u, f_hat)` into `out`, row-major `rows x 2M`.
    pub fn jacobian(&mut self, x0: [f64; 2], u: &[f64], f_hat: f64, out: &mut [f64]) -> Result<()> {
        let n2 = 2 * self.cfg.horizon;
        check_pair("x0", x0)?;
        check_slice("u", u, n2)?;
        crate::error::finite("f_hat", f_hat)?;
        if out.len() != self.lay.rows * n2 {
            return Err(Error::invalid(
                "out",
                "must have length rows * 2M",
                out.len() as f64,
            ));
        }
        let fu = self.dynamics.disturbance_acc(f_hat);
        self.dynamics
            .rollout_d(x0, u, fu, &mut self.xs, &mut self.stages);
        out.fill(0.0);
        self.lay.jacobian(&self.stages, u, out);
        Ok(())
    }

    /// Error rows `e` (layout of [`Nmpc::jacobian`]) at `(x0, u, f_hat)` into `out` (length `rows`), with
    /// `targets` and `u_append` as in [`Nmpc::step`]; returns `|e|`.
    pub fn errors(
        &mut self,
        x0: [f64; 2],
        u: &[f64],
        targets: &[[f64; 2]],
        u_append: [f64; 2],
        f_hat: f64,
        out: &mut [f64],
    ) -> Result<f64> {
        check_pair("x0", x0)?;
        check_slice("u", u, 2 * self.cfg.horizon)?;
        self.check_targets::<true>(targets)?;
        check_pair("u_append", u_append)?;
        crate::error::finite("f_hat", f_hat)?;
        if out.len() != self.lay.rows {
            return Err(Error::invalid(
                "out",
                "must have length rows",
                out.len() as f64,
            ));
        }
        let fu = self.dynamics.disturbance_acc(f_hat);
        self.dynamics.rollout(x0, u, fu, &mut self.xs);
        let pm = 0.5 * (u_append[0] + u_append[1]);
        Ok((2.0 * self.lay.errors(&self.xs, u, targets, pm, out)).sqrt())
    }

    /// One target per error point, and (with `VALUES`) finite.
    fn check_targets<const VALUES: bool>(&self, targets: &[[f64; 2]]) -> Result<()> {
        if targets.len() != self.lay.points.len() {
            return Err(Error::invalid(
                "x_target",
                "needs one target per error point (intermediate points, then M)",
                targets.len() as f64,
            ));
        }
        if VALUES {
            check_finite("x_target", targets.as_flattened())?;
        }
        Ok(())
    }

    /// One sample: iterate on the initial vector (the shifted horizon, or `u_init`), clamp, apply the first
    /// input and shift in `u_append` (31).
    ///
    /// `x0` the measured state, `targets` the reference states at the error points (intermediate points in
    /// order, then `t_k + M t_s`), `u_append` the desired input (47) at `t_k + M t_s` (its mean is the
    /// target of the mean-pressure row), `f_hat` the disturbance estimate held over the horizon, `u_init`
    /// the inverse-model vector (required with `Initialisation::InverseModel`, else optional).
    pub fn step(
        &mut self,
        x0: [f64; 2],
        targets: &[[f64; 2]],
        u_append: [f64; 2],
        f_hat: f64,
        u_init: Option<&[f64]>,
    ) -> Result<StepInfo> {
        if self.terminal && !self.cfg.armijo {
            return self.step_plain(x0, targets, u_append, f_hat, u_init);
        }
        let n2 = 2 * self.cfg.horizon;
        // Check everything before touching any state.
        self.check_inputs::<true>(x0, targets, u_append, f_hat, u_init)?;
        let init: &[f64] = match u_init {
            Some(ui) => ui,
            None => &self.u,
        };
        self.v.copy_from_slice(init);
        let info = self.iterate(x0, targets, u_append, f_hat)?;
        // Commit: shift by one stage and append u_d (31).
        self.u[..n2 - 2].copy_from_slice(&self.v[2..]);
        self.u[n2 - 2] = u_append[0];
        self.u[n2 - 1] = u_append[1];
        self.has_horizon = true;
        Ok(info)
    }

    /// Every check of [`Nmpc::step`]'s arguments, in the order their errors take precedence. Without
    /// `VALUES`, the finiteness of the arguments that enter the arithmetic (`x0`, `x_target`, `f_hat`,
    /// `u_init`) is left out: [`Nmpc::step_plain`] checks those after it, with `VALUES`.
    fn check_inputs<const VALUES: bool>(
        &self,
        x0: [f64; 2],
        targets: &[[f64; 2]],
        u_append: [f64; 2],
        f_hat: f64,
        u_init: Option<&[f64]>,
    ) -> Result<()> {
        if VALUES {
            check_pair("x0", x0)?;
        }
        self.check_targets::<VALUES>(targets)?;
        check_pair("u_append", u_append)?;
        if VALUES {
            crate::error::finite("f_hat", f_hat)?;
        }
        match u_init {
            Some(ui) if VALUES => check_slice("u_init", ui, 2 * self.cfg.horizon),
            Some(ui) => check_len("u_init", ui, 2 * self.cfg.horizon),
            None if self.cfg.initialisation == Initialisation::InverseModel => Err(Error::invalid(
                "u_init",
                "is required with controller.initialisation = \"inverse_model\"",
                f64::NAN,
            )),
            None if !self.has_horizon => Err(Error::invalid(
                "u",
                "horizon not set: call reset(u) with the inverse-model inputs (47) first",
                f64::NAN,
            )),
            None => Ok(()),
        }
    }

    /// [`Nmpc::step`] on the terminal-rows path with Armijo off (module `terminal`), lean: each iteration
    /// linearises at its point in place (the first at `u_init` or the horizon, not a copy), and its last
    /// pass writes the clamped improved vector and the shifted horizon (31) at once; the shifted one is
    /// committed by a swap. Finiteness is checked after the arithmetic, not before: every argument that
    /// enters it reaches the terminal error through `+`, `-` and `*` only, so a non-finite one makes the
    /// error non-finite, and then [`Nmpc::check_inputs`] with the values names it as the full check would have. Nothing
    /// but work buffers changes before the commit.
    fn step_plain(
        &mut self,
        x0: [f64; 2],
        targets: &[[f64; 2]],
        u_append: [f64; 2],
        f_hat: f64,
        u_init: Option<&[f64]>,
    ) -> Result<StepInfo> {
        let n2 = 2 * self.cfg.horizon;
        // On a failure the full check runs instead: it reports what it would have reported first.
        if self
            .check_inputs::<false>(x0, targets, u_append, f_hat, u_init)
            .is_err()
        {
            self.check_inputs::<true>(x0, targets, u_append, f_hat, u_init)?;
        }
        match terminal_target(targets).and_then(|t| self.iterate_plain(x0, t, f_hat, u_init)) {
            Ok(info) => {
                // Commit: the shifted horizon is in `next`; append u_d (31).
                self.next[n2 - 2] = u_append[0];
                self.next[n2 - 1] = u_append[1];
                std::mem::swap(&mut self.u, &mut self.next);
                self.has_horizon = true;
                Ok(self.applied(info, u_append))
            }
            Err(e) => {
                self.check_inputs::<true>(x0, targets, u_append, f_hat, u_init)?;
                Err(e)
            }
        }
    }

    /// The iterations of [`Nmpc::step_plain`] toward the terminal target `t`; touches only work buffers
    /// (`v`, `v_try`, `next`, the slots and the scaled model). The applied inputs are left to the caller.
    fn iterate_plain(
        &mut self,
        x0: [f64; 2],
        t: [f64; 2],
        f_hat: f64,
        u_init: Option<&[f64]>,
    ) -> Result<StepInfo> {
        let n2 = 2 * self.cfg.horizon;
        self.scaled
            .set_disturbance(self.dynamics.disturbance_acc(f_hat));
        let mut info = NO_STEP;
        for it in 0..self.cfg.iterations {
            if it > 0 {
                // The last improved vector becomes this iteration's point.
                std::mem::swap(&mut self.v, &mut self.v_try);
            }
            let point: &[f64] = match (it, u_init) {
                (0, Some(ui)) => ui,
                (0, None) => &self.u,
                _ => &self.v_try,
            };
            let Some(newton) = terminal::newton(
                &self.scaled,
                x0,
                t,
                point,
                &mut self.slots,
                self.cfg.mu_relative,
                self.cfg.mu_min,
            )?
            else {
                // The error is exactly zero: the point is the improved vector.
                if it == 0 {
                    info.error_norm_before = 0.0;
                }
                self.v.copy_from_slice(point);
                if let (Some(dst), Some(src)) = (self.next.get_mut(..n2 - 2), point.get(2..)) {
                    dst.copy_from_slice(src);
                }
                info.error_norm_after = 0.0;
                break;
            };
            if it == 0 {
                info.error_norm_before = (2.0 * newton.phi0).sqrt();
            }
            let du_sq = terminal::step_clamp_shift(
                &self.slots,
                newton.lam,
                point,
                self.cfg.pressure_limits,
                &mut self.v,
                &mut self.next,
            );
            if !(du_sq.is_finite() && newton.d.is_finite()) {
                return Err(NON_FINITE_STEP);
            }
            info.step_width = 1.0;
            info.step_norm = du_sq.sqrt();
            info.mu = newton.mu;
            info.iterations = it + 1;
        }
        Ok(info)
    }

    /// `info` with the applied input (33) and the next one from the improved vector `self.v`.
    fn applied(&self, mut info: StepInfo, u_append: [f64; 2]) -> StepInfo {
        info.u_apply = [self.v[0], self.v[1]];
        info.u_next = match self.v.get(2..4) {
            Some(&[a, b]) => [a, b],
            _ => u_append,
        };
        info
    }

    /// The iterations on `self.v`; touches only work buffers. Errors leave the horizon as it was.
    fn iterate(
        &mut self,
        x0: [f64; 2],
        targets: &[[f64; 2]],
        u_append: [f64; 2],
        f_hat: f64,
    ) -> Result<StepInfo> {
        let fu = self.dynamics.disturbance_acc(f_hat);
        let pm_target = 0.5 * (u_append[0] + u_append[1]);
        let [lo, hi] = self.cfg.pressure_limits;
        let mut info = NO_STEP;
        let mut phi_after = f64::NAN;
        let mut clamped = false;
        for it in 0..self.cfg.iterations {
            // Linearise, solve (28)-(29) and (Armijo on) roll out the full step (eta = 1).
            let Some(lin) = self.linearise_and_try(x0, targets, pm_target, fu)? else {
                // The error is exactly zero: nothing to improve.
                phi_after = 0.0;
                clamped = false;
                if it == 0 {
                    info.error_norm_before = 0.0;
                }
                break;
            };
            if it == 0 {
                info.error_norm_before = (2.0 * lin.phi0).sqrt();
            }
            clamped = false;
            let (phi0, d) = (lin.phi0, lin.d);
            // Armijo on 1/2 |e|^2: halve at most ARMIJO_HALVINGS times, then take the last width.
            let mut eta = 1.0;
            let mut phi = lin.phi;
            let accepted = phi <= phi0 + ARMIJO_C * eta * d;
            if self.cfg.armijo && !accepted {
                for h in 1..=ARMIJO_HALVINGS {
                    eta *= 0.5;
                    for ((t, v), d) in self.v_try.iter_mut().zip(&self.v).zip(&self.du) {
                        *t = v + eta * d;
                    }
                    self.dynamics.rollout(x0, &self.v_try, fu, &mut self.xs);
                    phi =
                        self.lay
                            .errors(&self.xs, &self.v_try, targets, pm_target, &mut self.e_try);
                    if h == ARMIJO_HALVINGS || phi <= phi0 + ARMIJO_C * eta * d {
                        break;
                    }
                }
            }
            let du_sq = lin.du_sq;
            let mu = lin.mu;
            if self.cfg.armijo {
                if !phi.is_finite() {
                    return Err(Error::Solver {
                        reason: "non-finite error after the step",
                    });
                }
                std::mem::swap(&mut self.v, &mut self.v_try);
                for x in self.v.iter_mut() {
                    let c = x.clamp(lo, hi);
                    clamped |= c != *x;
                    *x = c;
                }
            } else {
                // No trial: the full step, clamped; its error is not evaluated (NaN).
                let mut out = 0u8;
                for (x, d) in self.v.iter_mut().zip(&self.du) {
                    let t = *x + d;
                    out |= u8::from(t < lo) | u8::from(t > hi);
                    *x = t.clamp(lo, hi);
                }
                clamped = out != 0;
            }
            phi_after = phi;
            info.step_width = eta;
            info.step_norm = eta * du_sq.sqrt();
            info.mu = mu;
            info.iterations = it + 1;
        }
        if clamped && self.cfg.armijo {
            self.dynamics.rollout(x0, &self.v, fu, &mut self.xs);
            phi_after = self
                .lay
                .errors(&self.xs, &self.v, targets, pm_target, &mut self.e_try);
        }
        info.error_norm_after = (2.0 * phi_after).sqrt();
        Ok(self.applied(info, u_append))
    }

    /// One linearisation at `self.v`: the error `phi0 = 1/2 |e|^2`, the regularised minimum-norm step
    /// (28)-(29) into `self.du` and, with Armijo on, the full step `v + du` into `self.v_try` with its
    /// error `phi` (NaN with Armijo off). `None` if the error is exactly zero (no step).
    fn linearise_and_try(
        &mut self,
        x0: [f64; 2],
        targets: &[[f64; 2]],
        pm_target: f64,
        fu: f64,
    ) -> Result<Option<Linearised>> {
        if self.terminal {
            return self.linearise_terminal(x0, targets, fu);
        }
        self.dynamics
            .rollout_d(x0, &self.v, fu, &mut self.xs, &mut self.stages);
        let phi0 = self
            .lay
            .errors(&self.xs, &self.v, targets, pm_target, &mut self.e);
        if !phi0.is_finite() {
            return Err(NON_FINITE_PREDICTION);
        }
        if phi0 == 0.0 {
            return Ok(None);
        }
        self.lay.jacobian(&self.stages, &self.v, &mut self.jac);
        let (mu, d) = self.lin.min_norm_step(
            &self.lay,
            &self.jac,
            &self.e,
            self.cfg.mu_relative,
            self.cfg.mu_min,
            &mut self.du,
        );
        let du_sq = solver::dot(&self.du, &self.du);
        if !(du_sq.is_finite() && d.is_finite()) {
            return Err(NON_FINITE_STEP);
        }
        let phi = if self.cfg.armijo {
            for ((t, v), d) in self.v_try.iter_mut().zip(&self.v).zip(&self.du) {
                *t = v + d;
            }
            self.dynamics.rollout(x0, &self.v_try, fu, &mut self.xs);
            self.lay
                .errors(&self.xs, &self.v_try, targets, pm_target, &mut self.e_try)
        } else {
            f64::NAN
        };
        Ok(Some(Linearised {
            phi0,
            phi,
            mu,
            d,
            du_sq,
        }))
    }

    /// [`Nmpc::linearise_and_try`] on the terminal-rows path (module `terminal`) with Armijo on.
    fn linearise_terminal(
        &mut self,
        x0: [f64; 2],
        targets: &[[f64; 2]],
        fu: f64,
    ) -> Result<Option<Linearised>> {
        let t = terminal_target(targets)?;
        self.scaled.set_disturbance(fu);
        let Some(n) = terminal::newton(
            &self.scaled,
            x0,
            t,
            &self.v,
            &mut self.slots,
            self.cfg.mu_relative,
            self.cfg.mu_min,
        )?
        else {
            return Ok(None);
        };
        let (phi0, mu, d, lam, sc) = (n.phi0, n.mu, n.d, n.lam, &self.scaled);
        // Armijo on (Armijo off takes `step_plain`): the full step's trial rollout.
        let (xt, du_sq) = terminal::step_and_trial(
            sc,
            x0,
            &self.v,
            &self.slots,
            lam,
            &mut self.du,
            &mut self.v_try,
        );
        let et = [xt[0] - t[0], xt[1] - t[1]];
        let phi = 0.5 * (et[0] * et[0] + et[1] * et[1]);
        if !(du_sq.is_finite() && d.is_finite()) {
            return Err(NON_FINITE_STEP);
        }
        Ok(Some(Linearised {
            phi0,
            phi,
            mu,
            d,
            du_sq,
        }))
    }
}
