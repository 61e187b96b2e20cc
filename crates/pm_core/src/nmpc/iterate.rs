//! The Gauss-Newton iterations (29)-(30) of the general path: linearise (rollout, error rows, Jacobian
//! (34)-(37) or the terminal rows' closed form), the regularised minimum-norm step (28)-(29), the Armijo
//! step width (30) and the clamping to the pressure limits.

use super::checks::terminal_target;
use super::info::{StepInfo, NON_FINITE_PREDICTION, NON_FINITE_STEP, NO_STEP};
use super::solver::{self, ARMIJO_C, ARMIJO_HALVINGS};
use super::state::Nmpc;
use super::terminal;
use crate::error::{Error, Result};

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

impl Nmpc {
    /// The iterations on `self.v`; touches only work buffers. Errors leave the horizon as it was.
    pub(super) fn iterate(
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
