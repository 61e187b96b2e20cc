//! What one NMPC sample reports ([`StepInfo`]), and the solver errors of a sample whose arithmetic
//! went non-finite.

use crate::error::Error;

/// Diagnostics of one sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepInfo {
    /// The applied input u_k (33), `[p_l, p_r]` in Pa.
    pub u_apply: [f64; 2],
    /// The second input of the improved vector (the `u_2` the inner loops interpolate toward); for M = 1
    /// the appended `u_d`.
    pub u_next: [f64; 2],
    /// `|e|` at the initial vector (all rows, penalty and mean-pressure rows included).
    pub error_norm_before: f64,
    /// `|e|` at the final improved (clamped) vector; NaN with Armijo off, which takes the step without
    /// rolling it out (`Nmpc::predict` of `Nmpc::improved` gives it). 0 when an iteration found the
    /// error exactly zero: it then takes no step and keeps its vector as it is, unclamped.
    pub error_norm_after: f64,
    /// Step width eta of the last iteration.
    pub step_width: f64,
    /// Norm of the last iteration's applied step `eta |du|` (before clamping).
    pub step_norm: f64,
    /// Regularisation mu of the last iteration.
    pub mu: f64,
    /// Iterations done (fewer than configured only if the error was exactly zero).
    pub iterations: usize,
}

/// The diagnostics before any iteration.
pub(super) const NO_STEP: StepInfo = StepInfo {
    u_apply: [0.0; 2],
    u_next: [0.0; 2],
    error_norm_before: f64::NAN,
    error_norm_after: f64::NAN,
    step_width: 0.0,
    step_norm: 0.0,
    mu: 0.0,
    iterations: 0,
};

pub(super) const NON_FINITE_PREDICTION: Error = Error::Solver {
    reason: "non-finite prediction error",
};
pub(super) const NON_FINITE_STEP: Error = Error::Solver {
    reason: "non-finite Gauss-Newton step",
};
