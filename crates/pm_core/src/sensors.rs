//! Sensors with seeded, reproducible Gaussian noise (`[sensors]`): position, velocity and the
//! two pressures. A small xoshiro256++ generator keeps the core free of dependencies and allocation.

use crate::error::Result;
use crate::params::SensorParams;

/// xoshiro256++ seeded by splitmix64: deterministic for a seed on every platform.
#[derive(Debug, Clone)]
pub struct Rng {
    s: [u64; 4],
    spare: Option<f64>,
}

impl Rng {
    /// A generator for `seed`.
    pub fn new(seed: u64) -> Self {
        let mut z = seed;
        let mut next = || {
            z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut x = z;
            x = (x ^ (x >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            x = (x ^ (x >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            x ^ (x >> 31)
        };
        Rng {
            s: [next(), next(), next(), next()],
            spare: None,
        }
    }

    /// Next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        let s = &mut self.s;
        let r = s[0].wrapping_add(s[3]).rotate_left(23).wrapping_add(s[0]);
        let t = s[1] << 17;
        s[2] ^= s[0];
        s[3] ^= s[1];
        s[1] ^= s[2];
        s[0] ^= s[3];
        s[2] ^= t;
        s[3] = s[3].rotate_left(45);
        r
    }

    /// Uniform in (0, 1).
    pub fn uniform(&mut self) -> f64 {
        ((self.next_u64() >> 11) as f64 + 0.5) * (1.0 / (1u64 << 53) as f64)
    }

    /// Standard normal (Box-Muller, both values used).
    pub fn normal(&mut self) -> f64 {
        if let Some(z) = self.spare.take() {
            return z;
        }
        let r = (-2.0 * self.uniform().ln()).sqrt();
        let th = std::f64::consts::TAU * self.uniform();
        self.spare = Some(r * th.sin());
        r * th.cos()
    }
}

/// The measurement chain `(x_S, v_S, p_l, p_r)` of the rig.
#[derive(Debug, Clone)]
pub struct Sensors {
    params: SensorParams,
    rng: Rng,
}

impl Sensors {
    /// Sensors with the given noise and seed.
    pub fn new(params: SensorParams) -> Result<Self> {
        let params = params.validated()?;
        Ok(Sensors {
            rng: Rng::new(params.seed),
            params,
        })
    }

    /// The same sensors with a noise stream of their own (seeded from theirs), for readings outside the
    /// run such as a calibration.
    pub fn calibration_stream(&self) -> Self {
        Sensors {
            params: self.params,
            rng: Rng::new(self.params.seed ^ 0xCA11_B4A7_E000_0001),
        }
    }

    /// A noisy measurement of the plant state `[x, v, p_l, p_r, ..]`.
    pub fn measure(&mut self, state: &[f64; 6]) -> [f64; 4] {
        let sd = [
            self.params.position_noise,
            self.params.velocity_noise,
            self.params.pressure_noise,
            self.params.pressure_noise,
        ];
        let mut y = [state[0], state[1], state[2], state[3]];
        for (yi, s) in y.iter_mut().zip(sd) {
            if s > 0.0 {
                *yi += s * self.rng.normal();
            }
        }
        y
    }
}

#[cfg(test)]
#[allow(clippy::panic, clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;

    #[test]
    fn same_seed_same_noise_and_unit_variance() {
        let mut a = Rng::new(7);
        let mut b = Rng::new(7);
        let n = 200_000;
        let (mut s1, mut s2) = (0.0, 0.0);
        for _ in 0..n {
            let z = a.normal();
            assert_eq!(z, b.normal());
            s1 += z;
            s2 += z * z;
        }
        let mean = s1 / n as f64;
        let var = s2 / n as f64 - mean * mean;
        assert!(mean.abs() < 0.01, "mean {mean}");
        assert!((var - 1.0).abs() < 0.01, "var {var}");
        assert_ne!(Rng::new(8).next_u64(), Rng::new(7).next_u64());
    }
}
