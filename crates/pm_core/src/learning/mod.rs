//! Online identification of the carriage equation (5) while the controller runs (`[controller.learning]`):
//! a recursive least-squares estimator ([`rls`]) of the force map (4), the guideway friction of (5), the
//! slip force of the muscles' hysteresis and optionally the mass, on regressors from the measured position, velocity and pressures ([`basis`]).
//!
//! Every inner sample the regressors and the residual are low-pass filtered (first order, time constant
//! `filter_time_constant`, backward Euler), and so is the velocity; the filtered acceleration is the
//! derivative of the filtered velocity, `(v - v_f)/tau`, so that (5) holds between filtered signals
//! without differentiating the measured velocity's noise. Every `update_interval` the RLS takes one
//! filtered sample, if the filtered speed is at least `excitation` (no drift while the axis holds still),
//! no hold is on (supervisor level 2 and above, a non-finite measurement, the filters settling after a
//! start or a hold) and the result is finite and a model the controller can use (Fbar > 0 on the stroke,
//! a friction the NMPC's sample time admits); the model in use is the estimate projected into the
//! parameters' bounds. Nothing grows:
//! the RLS has fixed size ([`rls::N_MAX`]).

mod basis;
mod config;
mod estimator;
pub mod guard;
mod rls;

pub use basis::{Basis, Model, Signals, Slot, N_SLOTS};
pub use config::{BoundsGiven, LearningConfig};
pub use estimator::{LearningCounts, OnlineEstimator};
pub use guard::{GuardStatus, InUse, LearningSample, Reason, State};
pub use rls::{Gates, Rls, Update, N_MAX};
