//! Inner pressure loops (paper §3.1, §3.2, §5.2): per muscle, the gain-scheduled
//! nonlinear H2-optimal feedback (13)-(15) from Lukes' power series, the flatness feedforward (16) and
//! the compensation of the valve characteristic by its inverse.
//!
//! Each step: the coefficients k1..k4 of (13) at the measured `x_S`, `v_S` ([`Schedule`]); the expansion
//! (14) about the absolute pressure 0; the weights (15) from the bandwidth sigma of the linearised loop
//! (`r_p = 1`, `q_p = (sigma^2 - f_1^2) / g_0^2`) or given; the Lukes law `u_FB` of degree K
//! ([`crate::lukes`]); then `u = u_FF + u_FB(p)` with
//! `u_FF = (V/n + dV/dp p_d) dp_d/dt + dV/ddl ddl/dx v_S p_d - u_FB(p_d)` (16), `mdot = u / (R T0)` and the
//! spool command from the inverse valve characteristic at the measured pressure, saturated to [-1, 1].
//! Nothing here allocates; errors are values and leave the controller as it was.

mod controller;
mod coupled;
mod law;
mod options;
mod pair;
mod schedule;

pub use controller::{PressureController, PressureOutput};
pub use coupled::{error_problem, CoupledLaw, GRID_NODES, MAX_COUPLED_DEGREE};
pub use law::ScheduledLaw;
pub use options::{
    PressureLaw, PressureOptions, PressureTuning, DEFAULT_LUKES_DEGREE, DEFAULT_PRESSURE_BANDWIDTH,
};
pub use pair::PressureLoops;
pub use schedule::{Schedule, PRESSURE_SCALE};
