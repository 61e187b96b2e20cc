//! The closed loop of the paper's experiment: truth plant, sensors and the cascade controller, run on the
//! inner grid, with the metrics accumulated as the run goes and the arrays recorded every
//! `record_interval`. Memory grows with what is recorded, not with the inner samples: the reference is
//! evaluated from the moves at each sample, the timing percentiles come from a fixed histogram.
//!
//! Start-up: the plant at rest at the reference's start position, the pressures at the flat equilibrium
//! (47) of the controller's model with F_U = 0, the spools closed.
//!
//! Metrics, from the true plant state at the NMPC samples (t = k t_s), ignoring t < 0.5 s:
//! `max_abs_ex_mm`, `rms_ex_mm` (position error x_S - x_Sd), `max_abs_ep_bar` (mean-pressure error
//! (p_l + p_r)/2 - p_Md); over the last 1.0 s: `ss_abs_ex_mm`, `ss_abs_ep_bar` (mean absolute);
//! `end_stop_hit`; with the supervisor (`[supervisor] enabled`): `supervisor_level_max`,
//! `safe_state_entered`.
//!
//! A [`SampleSink`] given to [`simulate_with`] sees every recorded sample (the measurement as the
//! controller received it, the command, the reference, the controller's diagnostics, the supervisor and
//! the truth state) as the run goes: the recording writer outside this crate is one; the core does no IO.
//!
//! Faults (`[[faults]]`, [`crate::faults`]) act on the measurement, the plant and the controller's
//! timing. Without the supervisor, a measurement the cascade refuses keeps the previous command while
//! faults are injected (a loop without a supervisor has nothing better); without faults such an error
//! ends the run.

use crate::cancel::{Cancel, PROGRESS_EVERY};
use crate::cascade::{AxisController, Diagnostics};
use crate::error::Result;
use crate::histogram::Histogram;
use crate::learning::{GuardStatus, LearningCounts, OnlineEstimator, N_SLOTS};
use crate::metrics::{errors, Metrics};
use crate::params::{AxisModel, FrictionParams, HysteresisParams};
use crate::scenario::SimConfig;
use crate::supervisor::Status;
use crate::trajectory::{RefSample, Reference};
pub use host::ControllerHost;
pub use rig::ScenarioRig;
pub use sink::{NoSink, Sample, SampleSink};
use std::time::Instant;

pub mod fault_matrix;
mod host;
mod rig;
mod sink;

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

/// The recorded run, sampled every `record_interval`.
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
    /// The supervisor's level (0 with the supervisor off).
    pub supervisor_level: Vec<f64>,
    /// The supervisor's status at the end of the run (None with the supervisor off): the reason of the
    /// safe state, the counts of events per reason.
    pub supervisor: Option<Status>,
    /// With learning on: the learned values at each recorded sample, in [`crate::learning::Slot::ALL`] order (empty
    /// without learning).
    pub learning: Vec<[f64; N_SLOTS]>,
    /// With learning on: at each recorded sample the model in use, what learning does and why it was
    /// last reverted, as codes (`InUse::code`, `State::code`, `Reason::code`, 0 for none).
    pub learning_status: Vec<[u8; 3]>,
    /// With learning on: the model in use at the end of the run, its friction, and what the estimator
    /// did.
    pub learned: Option<Learned>,
    /// The metrics.
    pub metrics: Metrics,
    /// Wall-clock figures.
    pub timing: Timing,
}

/// The learned model at the end of a run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Learned {
    /// The axis model in use (force map and mass).
    pub model: AxisModel,
    /// Its friction.
    pub friction: Option<FrictionParams>,
    /// Its hysteresis (with the learned slip force, if learned).
    pub hysteresis: Option<HysteresisParams>,
    /// The estimator's counts.
    pub counts: LearningCounts,
    /// The learned values in use at the end, in [`crate::learning::Slot::ALL`] order.
    pub values: [f64; N_SLOTS],
    /// Which model was in use at the end, and why.
    pub status: GuardStatus,
}

impl Learned {
    /// What `ctrl` has learned, with learning on.
    pub fn of(ctrl: &AxisController) -> Option<Learned> {
        ctrl.learning().map(|est| Learned {
            model: *ctrl.model(),
            friction: ctrl.model_friction().copied(),
            hysteresis: ctrl.model_hysteresis().copied(),
            counts: est.counts(),
            values: *est.values(),
            status: est.status(),
        })
    }
}

/// Runs the closed loop for `cfg.duration` on `reference` (the moves evaluated on the inner grid, or
/// arrays on it starting at t = 0).
pub fn simulate(cfg: &SimConfig, reference: Reference) -> Result<SimOutput> {
    simulate_cancellable(cfg, reference, &Cancel::new())
}

/// [`simulate`], stopping with [`crate::error::Error::Cancelled`] at the first inner sample after `cancel` is set.
pub fn simulate_cancellable(
    cfg: &SimConfig,
    reference: Reference,
    cancel: &Cancel,
) -> Result<SimOutput> {
    simulate_with(cfg, reference, cancel, &mut NoSink, true)
}

/// [`simulate_cancellable`], handing every recorded sample to `sink` as it goes (an error of the sink
/// ends the run with it). With `keep_arrays` false the output's arrays stay empty: memory is then bounded
/// whatever the duration (the samples go to the sink only).
pub fn simulate_with(
    cfg: &SimConfig,
    reference: Reference,
    cancel: &Cancel,
    sink: &mut dyn SampleSink,
    keep_arrays: bool,
) -> Result<SimOutput> {
    let wall = Instant::now();
    let (n, every) = cfg.samples()?;
    let dt = cfg.controller.inner_sample_time;
    let ratio = cfg.controller.ratio()?;
    let mut rig = ScenarioRig::new(cfg, &reference)?;
    let mut host = ControllerHost::new(cfg, reference, &rig)?;
    let kept = if every == 0 || !keep_arrays {
        0
    } else {
        n.div_ceil(every)
    };
    let mut out = SimOutput::with_capacity(kept, cfg.controller.learning.enabled);
    let (mut steps, mut nmpc_steps) = (Histogram::new(), Histogram::new());
    let mut level_max = 0u8;

    host.reset(rig.measure()?)?;
    for k in 0..n {
        cancel.check()?;
        if k % PROGRESS_EVERY == 0 {
            cancel.report(k, n);
        }
        let t = k as f64 * dt;
        let s = rig.plant().state();
        let meas = rig.measure()?;
        if let Some(el) = host.sample(k, meas)? {
            steps.add(el);
            if k % ratio == 0 {
                nmpc_steps.add(el);
            }
        }
        let level = host.level();
        level_max = level_max.max(level);
        if every != 0 && k % every == 0 {
            let ctrl = host.controller();
            let r = ctrl.reference().at(k);
            let row = Row {
                t,
                s,
                r,
                cmd: host.command(),
                e: errors(&s, r.x, r.p_mean),
                level,
            };
            if keep_arrays {
                out.record(&row, ctrl.diagnostics());
                if let Some(est) = ctrl.learning() {
                    out.learning.push(*est.values());
                    let st = est.status();
                    out.learning_status.push([
                        st.in_use.code(),
                        st.state.code(),
                        st.reason.map_or(0, |r| r.code()),
                    ]);
                }
            }
            sink.sample(&Sample {
                k: k as u64,
                t,
                measurement: meas,
                command: host.command(),
                reference: r,
                diagnostics: ctrl.diagnostics(),
                supervisor: host.supervisor(),
                learning: ctrl.learning().map(OnlineEstimator::sample),
                truth: s,
                end_stop_hit: rig.plant().end_stop_hit(),
            })?;
        }
        rig.advance(host.command())?;
    }
    cancel.report(n, n);
    out.metrics = rig.metrics();
    out.metrics.supervisor_level_max = level_max;
    out.metrics.safe_state_entered = level_max == 3;
    out.supervisor = host.status();
    out.learned = Learned::of(host.controller());
    out.timing = Timing::of(
        cfg.duration,
        wall.elapsed().as_secs_f64(),
        &steps,
        &nmpc_steps,
    );
    Ok(out)
}

/// One recorded sample: time, true state, reference, command in effect, errors, supervisor level.
struct Row {
    t: f64,
    s: [f64; 6],
    r: RefSample,
    cmd: [f64; 2],
    e: (f64, f64),
    level: u8,
}

impl Timing {
    /// The figures of a run of `duration` simulated s that took `wall_s`, from its step histograms.
    fn of(duration: f64, wall_s: f64, steps: &Histogram, nmpc_steps: &Histogram) -> Self {
        Timing {
            wall_s,
            real_time_factor: duration / wall_s,
            step_p50_us: steps.quantile(0.5) * 1e-3,
            step_p99_us: steps.quantile(0.99) * 1e-3,
            step_max_us: steps.max() * 1e-3,
            nmpc_step_p50_us: nmpc_steps.quantile(0.5) * 1e-3,
        }
    }
}

impl SimOutput {
    /// Empty arrays with room for `n` records each.
    fn with_capacity(n: usize, learning: bool) -> Self {
        let mut out = SimOutput::default();
        for v in out.arrays_mut() {
            v.reserve_exact(n);
        }
        if learning {
            out.learning.reserve_exact(n);
            out.learning_status.reserve_exact(n);
        }
        out
    }

    /// Appends the recorded sample `row` with the controller's diagnostics `d`.
    fn record(&mut self, row: &Row, d: &Diagnostics) {
        let Row {
            t,
            s,
            r,
            cmd,
            e,
            level,
        } = *row;
        self.t.push(t);
        self.x.push(s[0]);
        self.v.push(s[1]);
        self.p_l.push(s[2]);
        self.p_r.push(s[3]);
        self.x_ref.push(r.x);
        self.p_mean_ref.push(r.p_mean);
        self.f_hat.push(d.f_hat);
        self.valve_l.push(cmd[0]);
        self.valve_r.push(cmd[1]);
        self.nmpc_error
            .push(d.nmpc.map_or(f64::NAN, |i| i.error_norm_after));
        self.p_l_des.push(d.p_desired[0]);
        self.p_r_des.push(d.p_desired[1]);
        self.ex_mm.push(e.0);
        self.ep_bar.push(e.1);
        self.supervisor_level.push(f64::from(level));
    }

    fn arrays_mut(&mut self) -> [&mut Vec<f64>; 16] {
        [
            &mut self.t,
            &mut self.x,
            &mut self.v,
            &mut self.p_l,
            &mut self.p_r,
            &mut self.x_ref,
            &mut self.p_mean_ref,
            &mut self.f_hat,
            &mut self.valve_l,
            &mut self.valve_r,
            &mut self.nmpc_error,
            &mut self.p_l_des,
            &mut self.p_r_des,
            &mut self.ex_mm,
            &mut self.ep_bar,
            &mut self.supervisor_level,
        ]
    }
}
