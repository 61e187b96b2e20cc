//! Quantisation of a reading: `q round(y / q)` for a step `q > 0` (the encoder's resolution, the
//! pressure converter's step). Pressures are quantised as the gauge reading a pressure transducer
//! gives, `p_atm + q round((p - p_atm) / q)`. Noise is added before quantisation, as in a converter.

/// `y` rounded to the nearest multiple of `q` (`q = 0`: unchanged).
#[inline(always)]
pub fn quantise(y: f64, q: f64) -> f64 {
    if q > 0.0 {
        q * (y / q).round()
    } else {
        y
    }
}

/// An absolute pressure `p` read by a gauge transducer with step `q` (levels `p_atm + k q`).
#[inline(always)]
pub fn quantise_gauge(p: f64, q: f64, p_atm: f64) -> f64 {
    if q > 0.0 {
        p_atm + quantise(p - p_atm, q)
    } else {
        p
    }
}
