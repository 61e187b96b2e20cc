//! The cascade controller of the paper (§3-§5): NMPC of position and mean pressure (17)-(47) every
//! t_s, the Lukes pressure loops (13)-(16) with the inverse valve characteristic and the disturbance
//! observer (§5.2) every inner sample Dt, the reference evaluated from the trajectory's moves at each
//! sample (or read from arrays sampled on the inner grid). Every part takes its model from the
//! controller's model (`[controller.model]`, default the datasheet model).
//!
//! Friction feedforward: with `[controller.model] friction` given, the flat inputs (47) take
//! `m a_d + F_R(v_d) + F_U_hat` (the friction of the reference velocity), the NMPC predicts with the
//! friction of the predicted velocity, and the observer estimates what remains of F_U beside the
//! friction of the measured velocity; `F_R` is the model's friction smoothed at zero velocity (each part
//! its own width, `crate::model::FEEDFORWARD_FRICTION_SMOOTHING`, `CONTROLLER_FRICTION_SMOOTHING`,
//! `OBSERVER_FRICTION_SMOOTHING`). [`AxisController::set_model_friction`] replaces it at run time.
//! Without it (the default) nothing of this runs.
//!
//! Online learning (`[controller.learning]`, [`crate::learning`]): after each successful step the
//! estimator takes the measurement; when its estimate changes, the learned force map, mass and friction
//! replace the model of the flat inputs (47), the NMPC's prediction model, the observer (bumpless: its
//! estimate moves by the change of the model's force) and the supervisor's prediction
//! ([`AxisController::rates`]). The pressure loops use the volume map (3), which is not learned.
//!
//! Between two NMPC samples the desired pressures are interpolated from the applied input `u_1` toward the
//! next one `u_2` of the improved horizon: `p_d(t) = u_1 + (t - t_k)(u_2 - u_1)/t_s`.
//! Horizon stage `i` (1-based) of the sample at `t_k` belongs to the reference at `t_k + (i-1) t_s`; the
//! appended input (31) is (47) at `t_k + M t_s`, the error points are the reference states at
//! `t_k + i_j t_s`. The optional mean-pressure row targets the mean of the appended input, p_Md at
//! `t_k + M t_s`, one sample after the stage it weights (no extra argument; one sample of a smooth
//! reference). A step allocates nothing, never panics and does bounded work.

mod config;
mod controller;
mod hysteresis;
mod measurement;
mod step;

pub use config::{CascadeConfig, PressureReference};
pub use controller::{start_state, start_state_of, AxisController};
pub use hysteresis::HysteresisModel;
pub use measurement::{check_measurement, MAX_PRESSURE, MAX_SPEED};
pub use step::{Diagnostics, Inner, Outer, Stage, StepFailure};
