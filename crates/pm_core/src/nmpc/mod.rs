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
//! The prediction model may carry the guideway friction of the controller's model ([`Nmpc::set_friction`],
//! `[controller.model] friction`): the predicted acceleration then includes `-F_R(v)/m` of the predicted
//! velocity, smoothed at zero velocity, and the Jacobian its derivative. Without it (the default) every
//! result is the paper's frictionless model's, bit for bit.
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

mod checks;
mod config;
mod info;
mod iterate;
mod plain;
mod rollout;
mod solver;
mod state;
mod terminal;
#[cfg(test)]
mod tests;

pub use config::{Discretisation, Initialisation, NmpcConfig, MAX_HORIZON, MAX_ITERATIONS};
pub use info::StepInfo;
pub use rollout::{Dynamics, Stage};
pub use solver::{ARMIJO_C, ARMIJO_HALVINGS};
pub use state::{check_friction, Nmpc};

use crate::error::{finite, Error, Result};
use checks::{check_pair, check_slice};

impl Nmpc {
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
        finite("f_hat", f_hat)?;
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
        finite("f_hat", f_hat)?;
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
        finite("f_hat", f_hat)?;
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
}
