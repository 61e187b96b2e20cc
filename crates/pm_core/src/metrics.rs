//! The metrics of a run (docs/metrics.md), accumulated sample by sample from the true plant state at the
//! NMPC samples (t = k t_s), ignoring t < 0.5 s: `max_abs_ex_mm`, `rms_ex_mm` (position error
//! x_S - x_Sd), `max_abs_ep_bar` (mean-pressure error (p_l + p_r)/2 - p_Md); over the last 1.0 s:
//! `ss_abs_ex_mm`, `ss_abs_ep_bar` (mean absolute); `end_stop_hit`; with the supervisor:
//! `supervisor_level_max`, `safe_state_entered`.

/// Metrics are ignored before this time, s.
pub const METRICS_START: f64 = 0.5;
/// Length of the steady-state window at the end, s.
pub const STEADY_WINDOW: f64 = 1.0;

/// The metrics (deterministic for a scenario and seed; see the module doc).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Metrics {
    /// Largest |x_S - x_Sd| after 0.5 s, mm.
    pub max_abs_ex_mm: f64,
    /// RMS of x_S - x_Sd after 0.5 s, mm.
    pub rms_ex_mm: f64,
    /// Largest |(p_l + p_r)/2 - p_Md| after 0.5 s, bar.
    pub max_abs_ep_bar: f64,
    /// Mean |x_S - x_Sd| over the last 1 s, mm.
    pub ss_abs_ex_mm: f64,
    /// Mean |(p_l + p_r)/2 - p_Md| over the last 1 s, bar.
    pub ss_abs_ep_bar: f64,
    /// True if the carriage touched an end stop.
    pub end_stop_hit: bool,
    /// The supervisor's highest level (0 with the supervisor off).
    pub supervisor_level_max: u8,
    /// True if the supervisor entered its safe state.
    pub safe_state_entered: bool,
}

/// The tracking errors of the plant state `s` against the reference: position in mm, mean pressure in
/// bar.
#[inline]
pub fn errors(s: &[f64; 6], x_ref: f64, p_mean_ref: f64) -> (f64, f64) {
    (
        (s[0] - x_ref) * 1e3,
        (0.5 * (s[2] + s[3]) - p_mean_ref) * 1e-5,
    )
}

/// The metrics, accumulated sample by sample (no storage).
#[derive(Debug, Clone, Copy)]
pub struct MetricsAccumulator {
    m: Metrics,
    sum2: f64,
    cnt: usize,
    ss_x: f64,
    ss_p: f64,
    ss_n: usize,
    steady_from: f64,
}

impl MetricsAccumulator {
    /// For a run of `duration` s.
    pub fn new(duration: f64) -> Self {
        MetricsAccumulator {
            m: Metrics::default(),
            sum2: 0.0,
            cnt: 0,
            ss_x: 0.0,
            ss_p: 0.0,
            ss_n: 0,
            steady_from: duration - STEADY_WINDOW - 1e-9,
        }
    }

    /// Adds the errors `(e_x in mm, e_p in bar)` of the NMPC sample at time `t`.
    #[inline]
    pub fn add(&mut self, t: f64, (ex, ep): (f64, f64)) {
        let m = &mut self.m;
        if !ex.is_finite() || !ep.is_finite() {
            m.max_abs_ex_mm = f64::INFINITY;
            m.max_abs_ep_bar = f64::INFINITY;
            return;
        }
        if t >= METRICS_START {
            m.max_abs_ex_mm = m.max_abs_ex_mm.max(ex.abs());
            m.max_abs_ep_bar = m.max_abs_ep_bar.max(ep.abs());
            self.sum2 += ex * ex;
            self.cnt += 1;
        }
        if t >= self.steady_from {
            self.ss_x += ex.abs();
            self.ss_p += ep.abs();
            self.ss_n += 1;
        }
    }

    /// The metrics of the samples added.
    pub fn finish(&self, end_stop_hit: bool) -> Metrics {
        let mut m = self.m;
        m.end_stop_hit = end_stop_hit;
        if self.cnt > 0 {
            m.rms_ex_mm = (self.sum2 / self.cnt as f64).sqrt();
        }
        if self.ss_n > 0 {
            m.ss_abs_ex_mm = self.ss_x / self.ss_n as f64;
            m.ss_abs_ep_bar = self.ss_p / self.ss_n as f64;
        }
        m
    }
}
