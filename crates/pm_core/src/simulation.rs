//! The closed loop of the paper's experiment (§6): truth plant, sensors and the cascade controller, run
//! on the inner grid, recorded at the NMPC rate, with the metrics of DESIGN §7.
//!
//! Start-up (DESIGN §4): the plant at rest at the reference's start position, the pressures at the flat
//! equilibrium (47) of the nominal model with F_U = 0, the spools closed.

use crate::cascade::{AxisController, CascadeConfig, Reference};
use crate::error::{positive, Error, Result};
use crate::params::PlantParams;
use crate::plant::Plant;
use crate::sensors::{SensorParams, Sensors};
use std::time::Instant;

/// Metrics are ignored before this time, s.
pub const METRICS_START: f64 = 0.5;
/// Length of the steady-state window at the end, s.
pub const STEADY_WINDOW: f64 = 1.0;
/// Largest number of inner samples one simulation may take (bounded work).
pub const MAX_SAMPLES: usize = 100_000_000;

/// One closed-loop experiment.
#[derive(Debug, Clone, PartialEq)]
pub struct SimConfig {
    /// The truth plant.
    pub plant: PlantParams,
    /// Its sensors.
    pub sensors: SensorParams,
    /// The controller.
    pub controller: CascadeConfig,
    /// Simulated time, s.
    pub duration: f64,
}

/// The metrics of DESIGN §7 (deterministic for a scenario and seed).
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
}

/// Wall-clock figures (never part of the metrics).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Timing {
    /// Whole run, s.
    pub wall_s: f64,
    /// Simulated time over wall time.
    pub real_time_factor: f64,
    /// Median controller step, microseconds.
    pub step_p50_us: f64,
    /// 99th percentile of the controller step, microseconds.
    pub step_p99_us: f64,
    /// Longest controller step, microseconds.
    pub step_max_us: f64,
    /// Median controller step at the NMPC samples, microseconds.
    pub nmpc_step_p50_us: f64,
}

/// The recorded run, sampled at the NMPC rate.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct SimOutput {
    /// Time, s.
    pub t: Vec<f64>,
    /// True position, m.
    pub x: Vec<f64>,
    /// True velocity, m/s.
    pub v: Vec<f64>,
    /// True left pressure, Pa.
    pub p_l: Vec<f64>,
    /// True right pressure, Pa.
    pub p_r: Vec<f64>,
    /// Reference position, m.
    pub x_ref: Vec<f64>,
    /// Reference mean pressure, Pa.
    pub p_mean_ref: Vec<f64>,
    /// Disturbance estimate used by the controller, N.
    pub f_hat: Vec<f64>,
    /// Left spool command.
    pub valve_l: Vec<f64>,
    /// Right spool command.
    pub valve_r: Vec<f64>,
    /// NMPC terminal error norm after the iteration.
    pub nmpc_error: Vec<f64>,
    /// Desired left pressure from the NMPC, Pa.
    pub p_l_des: Vec<f64>,
    /// Desired right pressure from the NMPC, Pa.
    pub p_r_des: Vec<f64>,
    /// Position error x_S - x_Sd, mm.
    pub ex_mm: Vec<f64>,
    /// Mean-pressure error (p_l + p_r)/2 - p_Md, bar.
    pub ep_bar: Vec<f64>,
    /// Metrics of DESIGN §7.
    pub metrics: Metrics,
    /// Wall-clock figures.
    pub timing: Timing,
}

/// Runs the closed loop for `cfg.duration` on `reference` (arrays on the inner grid starting at t = 0).
pub fn simulate(cfg: &SimConfig, reference: Reference) -> Result<SimOutput> {
    let wall = Instant::now();
    let duration = positive("duration", cfg.duration)?;
    let dt = cfg.controller.inner_sample_time;
    let ratio = cfg.controller.ratio()?;
    let n = (duration / dt).round();
    if n > MAX_SAMPLES as f64 {
        return Err(Error::invalid(
            "duration",
            "needs more than 1e8 inner samples",
            duration,
        ));
    }
    let n = n as usize;
    let mut ctrl = AxisController::new(cfg.controller.clone(), reference)?;
    let mut plant = Plant::new(cfg.plant)?;
    plant.set_state(ctrl.start_state())?;
    let mut sensors = Sensors::new(cfg.sensors)?;

    let n_rec = n.div_ceil(ratio);
    let mut out = SimOutput::default();
    for v in [
        &mut out.t,
        &mut out.x,
        &mut out.v,
        &mut out.p_l,
        &mut out.p_r,
        &mut out.x_ref,
        &mut out.p_mean_ref,
        &mut out.f_hat,
        &mut out.valve_l,
        &mut out.valve_r,
        &mut out.nmpc_error,
        &mut out.p_l_des,
        &mut out.p_r_des,
    ] {
        v.reserve_exact(n_rec);
    }
    let mut step_ns: Vec<f64> = Vec::with_capacity(n);
    let mut nmpc_ns: Vec<f64> = Vec::with_capacity(n_rec);

    let meas0 = sensors.measure(&plant.state());
    ctrl.reset(meas0)?;
    for k in 0..n {
        let t = k as f64 * dt;
        let s = plant.state();
        let meas = if k == 0 { meas0 } else { sensors.measure(&s) };
        let cmd = ctrl.step(t, meas)?;
        let el = ctrl.last_step_ns() as f64;
        step_ns.push(el);
        if k % ratio == 0 {
            nmpc_ns.push(el);
            let d = ctrl.diagnostics();
            let r = ctrl.reference().at(k);
            out.t.push(t);
            out.x.push(s[0]);
            out.v.push(s[1]);
            out.p_l.push(s[2]);
            out.p_r.push(s[3]);
            out.x_ref.push(r.x);
            out.p_mean_ref.push(r.p_mean);
            out.f_hat.push(d.f_hat);
            out.valve_l.push(cmd[0]);
            out.valve_r.push(cmd[1]);
            out.nmpc_error
                .push(d.nmpc.map_or(f64::NAN, |i| i.error_norm_after));
            out.p_l_des.push(d.p_desired[0]);
            out.p_r_des.push(d.p_desired[1]);
        }
        plant.step(cmd[0], cmd[1], dt)?;
    }
    (out.ex_mm, out.ep_bar) = (0..out.t.len()).map(|i| tracking_errors(&out, i)).unzip();
    out.metrics = metrics(&out, duration, plant.end_stop_hit());
    let wall_s = wall.elapsed().as_secs_f64();
    out.timing = Timing {
        wall_s,
        real_time_factor: duration / wall_s,
        step_p50_us: percentile(&mut step_ns, 0.5) * 1e-3,
        step_p99_us: percentile(&mut step_ns, 0.99) * 1e-3,
        step_max_us: percentile(&mut step_ns, 1.0) * 1e-3,
        nmpc_step_p50_us: percentile(&mut nmpc_ns, 0.5) * 1e-3,
    };
    Ok(out)
}

/// The tracking errors of DESIGN §7 at record `i`: position in mm, mean pressure in bar.
#[inline]
pub fn tracking_errors(out: &SimOutput, i: usize) -> (f64, f64) {
    (
        (out.x[i] - out.x_ref[i]) * 1e3,
        (0.5 * (out.p_l[i] + out.p_r[i]) - out.p_mean_ref[i]) * 1e-5,
    )
}

/// The metrics of DESIGN §7 from a recorded run.
pub fn metrics(out: &SimOutput, duration: f64, end_stop_hit: bool) -> Metrics {
    let mut m = Metrics {
        end_stop_hit,
        ..Metrics::default()
    };
    let (mut sum2, mut cnt) = (0.0, 0usize);
    let (mut ss_x, mut ss_p, mut ss_n) = (0.0, 0.0, 0usize);
    for i in 0..out.t.len() {
        let t = out.t[i];
        let (ex, ep) = tracking_errors(out, i);
        if !ex.is_finite() || !ep.is_finite() {
            m.max_abs_ex_mm = f64::INFINITY;
            m.max_abs_ep_bar = f64::INFINITY;
            continue;
        }
        if t >= METRICS_START {
            m.max_abs_ex_mm = m.max_abs_ex_mm.max(ex.abs());
            m.max_abs_ep_bar = m.max_abs_ep_bar.max(ep.abs());
            sum2 += ex * ex;
            cnt += 1;
        }
        if t >= duration - STEADY_WINDOW - 1e-9 {
            ss_x += ex.abs();
            ss_p += ep.abs();
            ss_n += 1;
        }
    }
    if cnt > 0 {
        m.rms_ex_mm = (sum2 / cnt as f64).sqrt();
    }
    if ss_n > 0 {
        m.ss_abs_ex_mm = ss_x / ss_n as f64;
        m.ss_abs_ep_bar = ss_p / ss_n as f64;
    }
    m
}

fn percentile(v: &mut [f64], q: f64) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_unstable_by(f64::total_cmp);
    let i = ((v.len() - 1) as f64 * q).round() as usize;
    v[i]
}
