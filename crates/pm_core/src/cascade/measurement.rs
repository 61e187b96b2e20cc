//! The gross range of a measurement `(x_S, v_S, p_l, p_r)` the cascade accepts.

use crate::error::{finite, Error, Result};

/// How far outside the stroke a measured position may lie, m.
pub(crate) const X_MARGIN: f64 = 0.1;
/// Largest |v_S| accepted as a measurement, m/s (gross range check).
pub const MAX_SPEED: f64 = 20.0;
/// Largest pressure accepted as a measurement, Pa.
pub const MAX_PRESSURE: f64 = 2e6;

/// Finiteness and gross range of a measurement `(x_S, v_S, p_l, p_r)`: noise near the stroke ends is
/// normal, so positions up to 0.1 m beyond them pass.
pub fn check_measurement(meas: &[f64; 4], dl_max: f64) -> Result<()> {
    let [x, v, p_l, p_r] = *meas;
    finite("measurement.x_S", x)?;
    finite("measurement.v_S", v)?;
    finite("measurement.p_l", p_l)?;
    finite("measurement.p_r", p_r)?;
    if !(-X_MARGIN..=dl_max + X_MARGIN).contains(&x) {
        return Err(Error::invalid(
            "measurement.x_S",
            "is outside the stroke by more than 0.1 m",
            x,
        ));
    }
    if v.abs() > MAX_SPEED {
        return Err(Error::invalid("measurement.v_S", "exceeds 20 m/s", v));
    }
    for (name, p) in [("measurement.p_l", p_l), ("measurement.p_r", p_r)] {
        if !(p > 0.0 && p <= MAX_PRESSURE) {
            return Err(Error::invalid(name, "must be within (0, 2e6] Pa", p));
        }
    }
    Ok(())
}
