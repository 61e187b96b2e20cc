//! The structs of `pmx_runner` (docs/c_api.md): its options, its status snapshot and its timing, each
//! versioned by its `size`.

use std::ffi::c_char;

/// `pmx_runner_options.wait`: sleep to each deadline.
pub const PMX_WAIT_SLEEP: i32 = 0;
/// `pmx_runner_options.wait`: sleep to `spin` s before each deadline, then spin.
pub const PMX_WAIT_SPIN: i32 = 1;

/// The options of a runner (`pm_axis.Runner`'s keywords). Fill it with `pmx_runner_options_init`, then
/// change what you need. Versioned: `size` is set by the init function (fields are only ever appended).
#[repr(C)]
#[derive(Debug, Clone, Copy)]
pub struct pmx_runner_options {
    /// `sizeof(pmx_runner_options)`, as the init function sets it.
    pub size: usize,
    /// The period, s: the controller's inner sample time (and the driver's, if it has one).
    pub period: f64,
    /// `PMX_WAIT_SPIN` (default) or `PMX_WAIT_SLEEP`.
    pub wait: i32,
    /// The spun part of the wait, s, within [0, period] (default 2e-4).
    pub spin: f64,
    /// 1..99 asks for SCHED_FIFO at that priority (default 80; refused without the right, then the
    /// default policy); 0 keeps the default policy.
    pub priority: i32,
    /// Longest safe stop, s (default 5).
    pub settle_limit: f64,
    /// The MCAP file that records the (one) run, NUL-terminated; NULL: no recording.
    pub record_path: *const c_char,
    /// Replace an existing recording file.
    pub record_force: bool,
    /// The scenario's TOML text for the recording's metadata (NULL: none).
    pub record_scenario: *const c_char,
    /// `key=value` lines for the recording's `pm_axis.user` metadata (NULL: none).
    pub record_meta: *const c_char,
    /// `HOST:PORT` of the run's live view, a Foxglove WebSocket server listening from
    /// `pmx_runner_new` on (docs/runner.md, "Watching a run live"; port 0 picks a free one); NULL: none.
    pub live: *const c_char,
}

/// The loop's latest snapshot (`Runner.status()`). Versioned: set `size` first.
#[repr(C)]
#[derive(Debug, Clone, Copy)]
pub struct pmx_runner_report {
    /// Set by the caller to `sizeof(pmx_runner_report)`; on return the bytes filled.
    pub size: usize,
    /// 0 idle, 1 running, 2 stopping, 3 stopped, 4 failed.
    pub phase: i32,
    /// Cycles served.
    pub cycles: u64,
    /// The controller time of the last cycle, s.
    pub t: f64,
    /// Its measurement (x_S, v_S, p_l, p_r).
    pub measurement: [f64; 4],
    /// Its command (s_l, s_r).
    pub command: [f64; 2],
    /// The supervisor's level (0 for a plain cascade).
    pub level: u8,
    /// Overruns so far.
    pub overruns: u64,
    /// Missed deadlines so far.
    pub missed: u64,
    /// Lateness of the last wake-up, s.
    pub lateness: f64,
}

/// Timing of the current or last run (the figures of `Runner.stats()`), microseconds: p50, p99 and max
/// of each, the counts and the loop's settings. Versioned.
#[repr(C)]
#[derive(Debug, Clone, Copy)]
pub struct pmx_runner_timing {
    /// Set by the caller to `sizeof(pmx_runner_timing)`; on return the bytes filled.
    pub size: usize,
    /// Read time (p50, p99, max), us.
    pub read_us: [f64; 3],
    /// Compute time, us.
    pub compute_us: [f64; 3],
    /// Write time, us.
    pub write_us: [f64; 3],
    /// Lateness (wake-up minus deadline), us; NaN unpaced.
    pub lateness_us: [f64; 3],
    /// Jitter (|wake-up interval - period|), us; NaN unpaced.
    pub jitter_us: [f64; 3],
    /// Cycles served.
    pub cycles: u64,
    /// Overruns.
    pub overruns: u64,
    /// Missed deadlines.
    pub missed_deadlines: u64,
    /// True if the loop kept to the wall clock.
    pub paced: bool,
    /// True if the loop ran under SCHED_FIFO.
    pub fifo: bool,
    /// Samples the recording dropped.
    pub recording_dropped: u64,
    /// The period, us.
    pub period_us: f64,
    /// `PMX_WAIT_SLEEP` or `PMX_WAIT_SPIN`.
    pub wait: i32,
    /// The spun part of each wait, us (0 for a plain sleep).
    pub spin_us: f64,
}
