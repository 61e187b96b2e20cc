//! The checks of the NMPC's arguments, in the order their errors take precedence; a rejected argument
//! changes nothing but work buffers.

use super::config::Initialisation;
use super::state::Nmpc;
use crate::error::{all_finite, finite, Error, Result};

pub(super) fn check_pair(field: &'static str, p: [f64; 2]) -> Result<()> {
    check_finite(field, &p)
}

/// The fast test first; the offending value is looked for only on failure.
#[inline]
pub(super) fn check_finite(field: &'static str, u: &[f64]) -> Result<()> {
    if all_finite(u) {
        return Ok(());
    }
    let bad = u
        .iter()
        .copied()
        .find(|v| !v.is_finite())
        .unwrap_or(f64::NAN);
    Err(Error::invalid(field, "must be finite", bad))
}

pub(super) fn check_slice(field: &'static str, u: &[f64], len: usize) -> Result<()> {
    check_len(field, u, len)?;
    check_finite(field, u)
}

pub(super) fn check_len(field: &'static str, u: &[f64], len: usize) -> Result<()> {
    if u.len() != len {
        return Err(Error::invalid(field, "must have length 2M", u.len() as f64));
    }
    Ok(())
}

/// The terminal target of the terminal-rows path (its one error point).
pub(super) fn terminal_target(targets: &[[f64; 2]]) -> Result<[f64; 2]> {
    targets
        .first()
        .copied()
        .ok_or_else(|| Error::invalid("x_target", "needs one target per error point", 0.0))
}

impl Nmpc {
    /// One target per error point, and (with `VALUES`) finite.
    pub(super) fn check_targets<const VALUES: bool>(&self, targets: &[[f64; 2]]) -> Result<()> {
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

    /// Every check of [`Nmpc::step`]'s arguments, in the order their errors take precedence. Without
    /// `VALUES`, the finiteness of the arguments that enter the arithmetic (`x0`, `x_target`, `f_hat`,
    /// `u_init`) is left out: [`Nmpc::step_plain`] checks those after it, with `VALUES`.
    pub(super) fn check_inputs<const VALUES: bool>(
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
            finite("f_hat", f_hat)?;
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
}
