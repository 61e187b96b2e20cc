//! Force hysteresis of a pneumatic muscle over its contraction: a Maxwell-slip model (a parallel bank
//! of elasto-slide elements), the structure Vo-Minh et al. used for the force/length hysteresis of a
//! pneumatic artificial muscle (IEEE/ASME Trans. Mechatronics 16(1), 2011). It adds to the force
//! characteristic (4) of the paper:
//!
//! `F = Fbar(dl) p - f(dl) - F_H`, `F_H = (p - p_atm)^+ / p_ref * sum_j k_j z_j`,
//!
//! where element `j` (of `N`) has stiffness `k_j = (F_s / N) / delta_j`, break-away deflection
//! `delta_j = delta j / N` and deflection `z_j = dl - s_j`, `|z_j| <= delta_j`: its slider `s_j` moves
//! only when the deflection would exceed `delta_j` (a play operator). `F_H` is positive while the
//! muscle contracts (the braid's friction lowers the tension) and negative while it is stretched.
//! Scaling by the gauge pressure models friction forces that grow with the normal forces in the braid;
//! at `p_ref` the saturated loop spans `2 F_s`. The model is rate-independent: the force depends on the
//! path of `dl`, not on its speed.

use crate::params::{HysteresisParams, MAX_ELEMENTS};

/// The Maxwell-slip state of one muscle: the slider positions of its elements (contraction, m).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MaxwellSlip {
    params: HysteresisParams,
    sliders: [f64; MAX_ELEMENTS],
}

impl MaxwellSlip {
    /// Relaxed at contraction `dl` (every element undeflected).
    pub fn new(params: HysteresisParams, dl: f64) -> Self {
        let mut m = MaxwellSlip {
            params,
            sliders: [0.0; MAX_ELEMENTS],
        };
        m.relax(dl);
        m
    }

    /// Puts every element undeflected at contraction `dl`.
    pub fn relax(&mut self, dl: f64) {
        self.sliders = [dl; MAX_ELEMENTS];
    }

    /// Break-away deflection of element `j` (0-based), m.
    #[inline(always)]
    fn delta(&self, j: usize) -> f64 {
        self.params.deflection * (j + 1) as f64 / self.params.elements as f64
    }

    /// The elements' force `sum_j k_j z_j` at contraction `dl` (the sliders moved as far as `dl`
    /// demands, without storing it), N at the reference pressure.
    #[inline]
    pub fn element_force(&self, dl: f64) -> f64 {
        let n = self.params.elements;
        let fj = self.params.force / n as f64;
        let mut f = 0.0;
        for j in 0..n {
            let d = self.delta(j);
            let z = (dl - self.sliders[j]).clamp(-d, d);
            f += fj * z / d;
        }
        f
    }

    /// The hysteresis force `F_H` at contraction `dl` and gauge pressure `p_gauge`, N.
    #[inline]
    pub fn force(&self, dl: f64, p_gauge: f64) -> f64 {
        p_gauge.max(0.0) / self.params.reference_pressure * self.element_force(dl)
    }

    /// Moves the sliders to contraction `dl` (the state after the contraction has reached `dl`).
    #[inline]
    pub fn update(&mut self, dl: f64) {
        for j in 0..self.params.elements {
            let d = self.delta(j);
            let z = (dl - self.sliders[j]).clamp(-d, d);
            self.sliders[j] = dl - z;
        }
    }

    /// The slider positions of the elements in use, m.
    pub fn sliders(&self) -> &[f64] {
        &self.sliders[..self.params.elements]
    }
}

#[cfg(test)]
#[allow(clippy::panic, clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;

    /// The loop `(dl, F)` of `cycles` sine cycles of amplitude `amp` about `mid`, `n` samples a cycle.
    fn run(n: usize, amp: f64) -> (Vec<f64>, Vec<f64>) {
        let mut m = MaxwellSlip::new(HysteresisParams::DEFAULT, 0.1);
        let (mut x, mut f) = (Vec::new(), Vec::new());
        for i in 0..=2 * n {
            let dl = 0.1 + amp * (std::f64::consts::TAU * i as f64 / n as f64).sin();
            m.update(dl);
            x.push(dl);
            f.push(m.element_force(dl));
        }
        (x, f)
    }

    #[test]
    fn saturated_loop_spans_twice_the_slip_force() {
        let (_, f) = run(4000, 0.02);
        let max = f.iter().cloned().fold(f64::MIN, f64::max);
        let min = f.iter().cloned().fold(f64::MAX, f64::min);
        assert!((max - 25.0).abs() < 1e-9, "{max}");
        assert!((min + 25.0).abs() < 1e-9, "{min}");
    }
}
