//! The lean step of the terminal-rows path with Armijo off ([`Nmpc::step`] hands it over): no copies,
//! the last pass clamps and shifts at once, finiteness checked after the arithmetic.

use super::checks::terminal_target;
use super::info::{StepInfo, NON_FINITE_STEP, NO_STEP};
use super::state::Nmpc;
use super::terminal;
use crate::error::Result;

impl Nmpc {
    /// [`Nmpc::step`] on the terminal-rows path with Armijo off (module `terminal`), lean: each iteration
    /// linearises at its point in place (the first at `u_init` or the horizon, not a copy), and its last
    /// pass writes the clamped improved vector and the shifted horizon (31) at once; the shifted one is
    /// committed by a swap. Finiteness is checked after the arithmetic, not before: every argument that
    /// enters it reaches the terminal error through `+`, `-` and `*` only, so a non-finite one makes the
    /// error non-finite, and then [`Nmpc::check_inputs`] with the values names it as the full check would have. Nothing
    /// but work buffers changes before the commit.
    pub(super) fn step_plain(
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
}
