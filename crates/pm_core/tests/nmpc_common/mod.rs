//! Shared helpers of the NMPC integration tests (included with `mod`).
#![allow(dead_code)]

use pm_core::flat::desired_pressures;
use pm_core::params::AxisModel;
use pm_core::trajectory::rest_to_rest;

/// The rest-to-rest polynomial 35s^4 - 84s^5 + 70s^6 - 20s^7 and its first two time derivatives for a
/// move from `x0` to `x1` in `dur` seconds, at time `t` from the move's start.
pub fn move_ref(x0: f64, x1: f64, dur: f64, t: f64) -> (f64, f64, f64) {
    let [p, dp, ddp, _] = rest_to_rest(t / dur);
    let h = x1 - x0;
    (x0 + h * p, h * dp / dur, h * ddp / (dur * dur))
}

/// (47) at rest at `x` with mean `pm`, repeated over `m` stages.
pub fn rest_horizon(x: f64, pm: f64, m: usize) -> Vec<f64> {
    let p = desired_pressures(&AxisModel::NOMINAL, x, 0.0, pm, 0.0);
    (0..m).flat_map(|_| p).collect()
}

/// (47) along the move 0.155 -> 0.02 in 1 s at mean 4 bar, stage i at time t + i ts.
pub fn move_horizon(t: f64, ts: f64, m: usize, f_hat: f64) -> Vec<f64> {
    (0..m)
        .flat_map(|i| {
            let (x, _, a) = move_ref(0.155, 0.02, 1.0, t + i as f64 * ts);
            desired_pressures(&AxisModel::NOMINAL, x, a, 4e5, f_hat)
        })
        .collect()
}

/// Deterministic pseudo-random numbers in [-1, 1) (xorshift), for perturbations.
pub struct Rng(pub u64);
impl Rng {
    /// Next number in [-1, 1).
    pub fn uniform(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 52) as f64 - 1.0
    }
}
