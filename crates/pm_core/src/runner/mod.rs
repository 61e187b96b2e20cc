//! The real-time runner: a fixed-period loop that reads a measurement from an IO, steps a controller
//! (the cascade of the paper's §3-§5, or the supervisor around it) and writes the spool commands, on
//! absolute deadlines `t_k = t_0 + k T` (no drift), with timing statistics.
//!
//! Schedule. The loop wakes at each deadline (sleeping on the monotonic clock, optionally spinning for
//! the last part of the wait), reads, computes and writes. A cycle whose work ends after the next
//! deadline is an *overrun*; the loop then runs at once for the latest deadline that has passed and
//! skips (does not replay) the ones before it: they count as *missed deadlines*. The controller gets
//! `t = k T` of the deadline it serves; a plain cascade, which expects every inner sample in order,
//! takes its own next sample time instead (a missed deadline delays its reference by one period).
//!
//! Safe stop. [`Cancel`] (stop, Ctrl-C) asks the controller for its safe state
//! ([`Controller::enter_safe`]); the loop goes on until the controller reports it reached (at most
//! `settle_limit`), then closes both valves (spool 0: no air flows in or out of either muscle). An
//! error of the IO or of the controller closes the valves at once and ends the run with that error.
//! For a plain cascade the safe state *is* the closed valves: the carriage then rests on two air
//! springs (little damping; a compressed muscle's pressure rises), which is safe at rest and the only
//! action that needs neither a sensor nor the controller.
//!
//! Clock. The loop keeps to the monotonic clock, unless the IO owns the clock ([`Io::now_ns`]): a
//! driver whose read returns with each sample of its hardware paces the loop itself, and the loop's
//! deadlines, lateness, overruns and missed deadlines are then counted on the driver's clock.
//!
//! Real-time rules: the loop allocates nothing, takes no lock (the status is a seqlock of atomics, the
//! histograms atomic counters) and does bounded work per cycle besides the IO and the controller.

mod controller;
mod io;
mod ring;
pub mod rt;
mod shared;
mod sim_io;

pub use crate::learning::LearningSample;
pub use controller::Controller;
pub use io::Io;
pub use ring::{LoopSample, NmpcSample, SampleRing, SupervisorSample};
pub use shared::{AtomicHistogram, Phase, Sched, Shared, Status};
pub use sim_io::SimIo;

use crate::cancel::Cancel;
use crate::error::{Error, Result};

/// Both valves closed.
pub const CLOSED: [f64; 2] = [0.0, 0.0];

/// How the loop waits for a deadline.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Wait {
    /// Sleep on the monotonic clock to the absolute deadline.
    Sleep,
    /// Sleep to `margin` ns before the deadline, then spin on the clock (trades CPU for latency).
    Spin {
        /// The spun part of the wait, ns.
        margin_ns: u64,
    },
}

/// Settings of one run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LoopConfig {
    /// The period T, s (the controller's inner sample time).
    pub period: f64,
    /// Deadlines to serve (None: until cancelled).
    pub cycles: Option<u64>,
    /// How to wait.
    pub wait: Wait,
    /// Longest time the controller may take to reach its safe state after a stop, s.
    pub settle_limit: f64,
}

/// How a run ended (errors are `Err`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum End {
    /// Every deadline of `cycles` was served.
    Completed,
    /// Cancelled (stop, Ctrl-C): the controller brought the axis to its safe state.
    Stopped,
    /// Cancelled, and the controller did not report its safe state within `settle_limit`.
    SettleTimeout,
}

/// Checks that `period` is the controller's inner sample time (and the IO's, if it has one).
pub fn check_period(period: f64, ctrl: &dyn Controller, io: &dyn Io) -> Result<f64> {
    let p = crate::error::positive("period", period)?;
    let dt = ctrl.inner_sample_time();
    if (p - dt).abs() > 1e-9 * dt {
        return Err(Error::invalid(
            "period",
            "must equal the controller's inner_sample_time",
            p,
        ));
    }
    if let Some(io_dt) = io.period() {
        if (p - io_dt).abs() > 1e-9 * io_dt {
            return Err(Error::invalid(
                "period",
                "must equal the simulated plant's sample time (the SimIO scenario's controller.inner_sample_time)",
                p,
            ));
        }
    }
    Ok(p)
}

/// Number of deadlines in `seconds` of run time.
pub fn cycles_of(seconds: f64, period: f64) -> Result<u64> {
    let n = crate::limits::sample_count("seconds", seconds, period, "needs more than 1e8 periods")?;
    Ok(n.max(1))
}

#[inline]
fn since(a: u64, b: u64) -> u64 {
    b.saturating_sub(a)
}

/// Runs the loop on the calling thread until `cfg.cycles` deadlines are served or `cancel` is set;
/// the controller is reset with the first reading. Always leaves the valves closed.
pub fn run_loop(
    ctrl: &mut dyn Controller,
    io: &mut dyn Io,
    cfg: &LoopConfig,
    shared: &Shared,
    cancel: &Cancel,
) -> Result<End> {
    let r = cycle_loop(ctrl, io, cfg, shared, cancel);
    // The final write: closed valves, whatever happened (an IO that failed may fail again: the error
    // reported is the first one).
    let closed = io.write(CLOSED);
    let mut s = shared.status();
    s.command = CLOSED;
    s.phase = if r.is_ok() && closed.is_ok() {
        Phase::Stopped
    } else {
        Phase::Failed
    };
    shared.publish(&s);
    let end = r?;
    closed?;
    Ok(end)
}

fn cycle_loop(
    ctrl: &mut dyn Controller,
    io: &mut dyn Io,
    cfg: &LoopConfig,
    shared: &Shared,
    cancel: &Cancel,
) -> Result<End> {
    let period = check_period(cfg.period, ctrl, io)?;
    let p_ns = (period * 1e9).round() as u64;
    let paced = io.paced();
    let settle_cycles = (cfg.settle_limit.max(0.0) / period).ceil() as u64;
    let mut st = shared.status();
    st.phase = Phase::Running;
    shared.publish(&st);

    // A driver that owns the clock paces the loop: its read waits for the sample, the loop never sleeps.
    let own_clock = io.now_ns().is_some();
    let clock = |io: &mut dyn Io| match own_clock {
        true => io.now_ns().unwrap_or(0),
        false => rt::now_ns(),
    };
    let t0 = clock(io);
    let mut k: u64 = 0;
    let mut prev_wake: Option<u64> = None;
    let mut stop = Stop {
        since: None,
        settle_cycles,
    };
    loop {
        if let Some(end) = stop.check(ctrl, cancel, cfg.cycles, k, &mut st, shared) {
            return Ok(end);
        }
        let deadline = t0 + k * p_ns;
        if paced && !own_clock {
            wait_until(deadline, cfg.wait);
        }
        let mut wake = clock(io);
        let meas = io.read()?;
        let t_read = clock(io);
        if own_clock {
            // The read was the wait: the cycle starts when its sample came.
            wake = t_read;
        }
        if st.cycles == 0 {
            ctrl.reset(meas)?;
        }
        let cmd = ctrl.step(k as f64 * period, meas)?;
        let t_comp = clock(io);
        io.write(cmd)?;
        let end = clock(io);

        shared.read.add(since(wake, t_read));
        shared.compute.add(since(t_read, t_comp));
        shared.write.add(since(t_comp, end));
        st.lateness = f64::NAN;
        if paced {
            let late = since(deadline, wake);
            shared.lateness.add(late);
            st.lateness = late as f64 * 1e-9;
            if let Some(pw) = prev_wake {
                shared.jitter.add(since(pw, wake).abs_diff(p_ns));
            }
            prev_wake = Some(wake);
        }
        st.cycles += 1;
        st.t = k as f64 * period;
        st.measurement = meas;
        st.command = cmd;
        st.level = ctrl.level();
        if let Some(ring) = shared.recording() {
            // Into the preallocated ring only (paced, a full ring drops the sample and counts it).
            let mut rec = LoopSample {
                k,
                t: st.t,
                measurement: meas,
                command: cmd,
                level: st.level,
                times_ns: [
                    since(wake, t_read),
                    since(t_read, t_comp),
                    since(t_comp, end),
                ],
                lateness: st.lateness,
                ..LoopSample::default()
            };
            ctrl.record(&mut rec);
            if paced {
                ring.push(&rec);
            } else {
                // Not real time: wait for the writer rather than drop.
                ring.push_waiting(&rec);
            }
        }
        let next = k + 1;
        if paced && end > t0 + next * p_ns {
            st.overruns += 1;
            // The latest deadline that has passed runs at once; the ones before it are skipped
            // (deadlines past the end of the run are not counted).
            let due = ((end - t0) / p_ns).min(cfg.cycles.unwrap_or(u64::MAX).max(next));
            st.missed += due - next;
            k = due;
            prev_wake = None;
        } else {
            k = next;
        }
        shared.publish(&st);
    }
}

/// Waits for the absolute deadline `deadline` (ns of the monotonic clock) as `wait` says.
#[inline]
fn wait_until(deadline: u64, wait: Wait) {
    match wait {
        Wait::Sleep => rt::sleep_until(deadline),
        Wait::Spin { margin_ns } => {
            if deadline > margin_ns {
                rt::sleep_until(deadline - margin_ns);
            }
            rt::spin_until(deadline);
        }
    }
}

/// The end of a run: a stop asked for (cancel) brings the controller to its safe state within
/// `settle_cycles` periods; without one the run ends after its cycles.
struct Stop {
    /// The cycle the stop was asked at.
    since: Option<u64>,
    /// Cycles the controller may take to reach its safe state.
    settle_cycles: u64,
}

impl Stop {
    /// How the run ends before cycle `k`, or None if it goes on. A new stop latches the controller's
    /// safe state and publishes the stopping phase.
    fn check(
        &mut self,
        ctrl: &mut dyn Controller,
        cancel: &Cancel,
        cycles: Option<u64>,
        k: u64,
        st: &mut Status,
        shared: &Shared,
    ) -> Option<End> {
        if self.since.is_none() && cancel.is_cancelled() {
            st.phase = Phase::Stopping;
            let done = st.cycles == 0 || ctrl.enter_safe();
            // The level the stop latched is published even when no further cycle runs (the safe
            // state may be reached at once: valves to close, or the carriage already at rest).
            st.level = ctrl.level();
            shared.publish(st);
            if done {
                return Some(End::Stopped);
            }
            self.since = Some(k);
        }
        match self.since {
            Some(_) if ctrl.in_safe_state() => Some(End::Stopped),
            Some(k0) if k - k0 >= self.settle_cycles => Some(End::SettleTimeout),
            Some(_) => None,
            None => cycles.is_some_and(|n| k >= n).then_some(End::Completed),
        }
    }
}
