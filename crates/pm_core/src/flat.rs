//! The flat inverse model (47) of the carriage with disturbance compensation.
//!
//! With the flat outputs (46) `y = [x_S, p_M]`, `p_M = (p_l + p_r)/2`, the desired muscle pressures for a
//! reference position `x_d`, acceleration `a_d` and mean pressure `p_Md` follow from (5) and (4) solved for
//! the inputs; `m a_d` of (47) is replaced by `m a_d + F_U_hat` so that the estimated disturbance force is
//! compensated (section 5.2):
//!
//! ```text
//! p_ld = (f_l - f_r + 2 Fbar_r p_Md + m a_d + F_U_hat) / (Fbar_l + Fbar_r),   p_rd = 2 p_Md - p_ld
//! ```
//!
//! with `Fbar_l, f_l` at `dl_l = x_d` and `Fbar_r, f_r` at `dl_r = dl_max - x_d` (the controller's unclipped
//! polynomial map). The second component is written as `2 p_Md - p_ld`, which equals (47) and keeps the
//! mean pressure exact.

use crate::error::{Error, Result};
use crate::params::AxisModel;

/// Desired pressures `[p_l, p_r]` (Pa, absolute) of (47) at reference position `x_d` (m), acceleration
/// `a_d` (m/s^2), mean pressure `p_mean_d` (Pa) and disturbance estimate `f_hat` (N).
#[inline]
pub fn desired_pressures(
    model: &AxisModel,
    x_d: f64,
    a_d: f64,
    p_mean_d: f64,
    f_hat: f64,
) -> [f64; 2] {
    let map = &model.force_map;
    let dr = model.dl_max - x_d;
    let (fbl, fbr) = (map.fbar.eval(x_d), map.fbar.eval(dr));
    let (fl, fr) = (map.f.eval(x_d), map.f.eval(dr));
    let p_l = (fl - fr + 2.0 * fbr * p_mean_d + model.mass * a_d + f_hat) / (fbl + fbr);
    [p_l, 2.0 * p_mean_d - p_l]
}

/// Vectorised (47): writes `[p_l, p_r]` of sample `k` into `out[2k], out[2k+1]` (the layout of a C-ordered
/// `(N, 2)` array). `x_d` sets `N`; each of `a_d`, `p_mean_d`, `f_hat` has length `N` or 1 (broadcast).
/// Every input must be finite; `out` must have length `2N`.
pub fn desired_pressures_into(
    model: &AxisModel,
    x_d: &[f64],
    a_d: &[f64],
    p_mean_d: &[f64],
    f_hat: &[f64],
    out: &mut [f64],
) -> Result<()> {
    let n = x_d.len();
    for (name, s) in [("a", a_d), ("p_mean", p_mean_d), ("f_hat", f_hat)] {
        if s.len() != n && s.len() != 1 {
            return Err(Error::invalid(
                name,
                "must have the length of x or length 1",
                s.len() as f64,
            ));
        }
    }
    if out.len() != 2 * n {
        return Err(Error::invalid(
            "out",
            "must have length 2 len(x)",
            out.len() as f64,
        ));
    }
    for (name, s) in [
        ("x", x_d),
        ("a", a_d),
        ("p_mean", p_mean_d),
        ("f_hat", f_hat),
    ] {
        if let Some(v) = s.iter().find(|v| !v.is_finite()) {
            return Err(Error::invalid(name, "must be finite", *v));
        }
    }
    let pick = |s: &[f64], k: usize| if s.len() == 1 { s[0] } else { s[k] };
    for (k, (o, &x)) in out.chunks_exact_mut(2).zip(x_d).enumerate() {
        let p = desired_pressures(model, x, pick(a_d, k), pick(p_mean_d, k), pick(f_hat, k));
        o[0] = p[0];
        o[1] = p[1];
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn holds_the_design_sanity_figure() {
        // Holding x_S = 0.02 m at mean 4 bar needs p_l = 2.177 bar.
        let p = desired_pressures(&AxisModel::NOMINAL, 0.02, 0.0, 4e5, 0.0);
        assert!((p[0] - 2.177e5).abs() < 100.0, "{p:?}");
        assert!((p[0] + p[1] - 8e5).abs() <= 1e-9);
    }

    #[test]
    fn inverts_the_model_force_with_disturbance() {
        let m = AxisModel::NOMINAL;
        let (x, a, pm, fu) = (0.21, -3.0, 5e5, 42.0);
        let p = desired_pressures(&m, x, a, pm, fu);
        let lhs = m.net_force(x, p[0], p[1]) - fu;
        assert!((lhs - m.mass * a).abs() < 1e-9, "{lhs}");
    }
}
