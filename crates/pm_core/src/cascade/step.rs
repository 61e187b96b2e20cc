//! What a cascade step is asked to do (the supervisor's ladder chooses [`Outer`] and [`Inner`]) and what it
//! did ([`Diagnostics`], or a [`StepFailure`] naming the [`Stage`] that failed).

use crate::error::Error;
use crate::nmpc::StepInfo;

/// What one controller step did (for logging and plots).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Diagnostics {
    /// Inner sample index of the step.
    pub index: u64,
    /// Disturbance estimate used (0 with the observer off), N.
    pub f_hat: f64,
    /// Observer estimate even when compensation is off, N.
    pub f_hat_observer: f64,
    /// True if the NMPC ran in this step.
    pub nmpc_ran: bool,
    /// Diagnostics of the last NMPC sample (None before the first).
    pub nmpc: Option<StepInfo>,
    /// Desired pressures handed to the pressure loops, Pa.
    pub p_desired: [f64; 2],
    /// Their rates, Pa/s.
    pub dp_desired: [f64; 2],
    /// True where a valve could not deliver the demanded flow.
    pub capped: [bool; 2],
    /// The spool commands returned.
    pub spool: [f64; 2],
}

/// What forms the desired pressures of a step ([`AxisController::step_with`], the hooks of the
/// supervisor's ladder).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Outer {
    /// The NMPC every t_s, the desired pressures ramped between its samples (the normal path).
    Nmpc,
    /// The flat inputs (47) of the reference with the observer's compensation, without the NMPC.
    Flat,
    /// Fixed desired pressures with zero rate.
    Hold([f64; 2]),
}

/// What forms the spool commands of a step.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Inner {
    /// The Lukes pressure loops (13)-(16) (the normal path).
    Loops,
    /// The flatness feedforward (16) alone through the inverse valve characteristic.
    Feedforward,
}

/// Which part of a step failed (for the supervisor).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Stage {
    /// None: the step succeeded, or its input was refused before anything ran.
    #[default]
    None,
    /// The NMPC (an error or a non-finite result).
    Outer,
    /// The pressure loops.
    Inner,
}

/// A failed [`AxisController::step_with`]: the error and the part that failed.
#[derive(Debug, Clone, PartialEq)]
pub struct StepFailure {
    /// Which part failed ([`Stage::None`]: the input was refused before anything ran).
    pub stage: Stage,
    /// The error.
    pub error: Error,
}

impl StepFailure {
    pub(super) fn new(stage: Stage, error: Error) -> Self {
        StepFailure { stage, error }
    }
}

impl From<Error> for StepFailure {
    fn from(error: Error) -> Self {
        StepFailure::new(Stage::None, error)
    }
}
