//! The plant side of the runner's loop ([`Io`]): a simulated rig or a driver of real hardware.

use crate::error::Result;

/// The plant side of the loop: a simulated plant, or a driver of real hardware.
pub trait Io: Send {
    /// The measurement `(x_S, v_S, p_l, p_r)` now.
    fn read(&mut self) -> Result<[f64; 4]>;
    /// Applies the spool commands `(s_l, s_r)` until the next write.
    fn write(&mut self, command: [f64; 2]) -> Result<()>;
    /// True if the loop must keep to the wall clock (hardware, or a simulation run in real time);
    /// false lets a simulation run as fast as it can (no waiting, no lateness figures).
    fn paced(&self) -> bool;
    /// The period the IO requires, s (a simulated plant advances by its sample time per write).
    fn period(&self) -> Option<f64> {
        None
    }
    /// The driver's own clock, ns (None: the runner's monotonic clock). A driver that owns the clock
    /// paces the loop itself: its read returns with the sample of each period, and the runner times
    /// the loop by this clock (deadlines, lateness, overruns, missed deadlines) instead of sleeping.
    fn now_ns(&mut self) -> Option<u64> {
        None
    }
}
