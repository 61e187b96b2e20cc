//! Cubic polynomials in the contraction length: the volume (2) and force (4) characteristics.

/// A cubic `c0 + c1 x + c2 x^2 + c3 x^3`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cubic(pub [f64; 4]);

impl Cubic {
    /// Value at `x` (Horner).
    #[inline(always)]
    pub fn eval(&self, x: f64) -> f64 {
        let c = &self.0;
        ((c[3] * x + c[2]) * x + c[1]) * x + c[0]
    }

    /// First derivative at `x`.
    #[inline(always)]
    pub fn deriv(&self, x: f64) -> f64 {
        let c = &self.0;
        (3.0 * c[3] * x + 2.0 * c[2]) * x + c[1]
    }

    /// Value and first derivative at `x`.
    #[inline(always)]
    pub fn eval_deriv(&self, x: f64) -> (f64, f64) {
        (self.eval(x), self.deriv(x))
    }

    /// True if every coefficient is finite.
    pub fn is_finite(&self) -> bool {
        self.0.iter().all(|c| c.is_finite())
    }

    /// Smallest value on `[lo, hi]` (endpoints and the real roots of the derivative).
    pub fn min_on(&self, lo: f64, hi: f64) -> f64 {
        let c = &self.0;
        let mut m = self.eval(lo).min(self.eval(hi));
        // Roots of 3 c3 x^2 + 2 c2 x + c1.
        let (a, b, cc) = (3.0 * c[3], 2.0 * c[2], c[1]);
        let mut consider = |x: f64| {
            if x > lo && x < hi {
                m = m.min(self.eval(x));
            }
        };
        if a.abs() < 1e-300 {
            if b.abs() > 1e-300 {
                consider(-cc / b);
            }
        } else {
            let disc = b * b - 4.0 * a * cc;
            if disc >= 0.0 {
                let s = disc.sqrt();
                consider((-b + s) / (2.0 * a));
                consider((-b - s) / (2.0 * a));
            }
        }
        m
    }
}

#[cfg(test)]
#[allow(clippy::panic, clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;

    #[test]
    fn horner_and_derivative() {
        let p = Cubic([1.0, -2.0, 3.0, -4.0]);
        assert_eq!(p.eval(2.0), 1.0 - 4.0 + 12.0 - 32.0);
        assert_eq!(p.deriv(2.0), -2.0 + 12.0 - 48.0);
    }

    #[test]
    fn minimum_on_interval_finds_interior_minimum() {
        // (x - 0.5)^2 = 0.25 - x + x^2 has its minimum 0 at 0.5.
        let p = Cubic([0.25, -1.0, 1.0, 0.0]);
        assert!(p.min_on(0.0, 1.0).abs() < 1e-15);
        assert!((p.min_on(0.6, 1.0) - 0.01).abs() < 1e-15);
    }
}
