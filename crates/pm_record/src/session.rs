//! A runner session: the real-time loop of `pm_core::runner` in its own thread, with its recording, for
//! every caller (the Python `Runner` and the C `pmx_runner`). The session owns the controller and the
//! IO while no loop runs; a run takes them into the loop thread and [`Session::join`] gives them back.
//! Stopping is one atomic store ([`Session::stop`]: safe from a signal handler or any thread); the loop
//! then brings the axis to the controller's safe state and closes the valves. The locks here are taken
//! only at the start and the end of a run, never in the loop.

use crate::live::{LiveServer, ViewerStats};
use crate::runner_recording::{Counters, RunnerRecording};
use crate::RunInfo;
use pm_core::cancel::Cancel;
use pm_core::histogram::Histogram;
use pm_core::runner::{
    check_period, cycles_of, rt, run_loop, Controller, End, Io, LoopConfig, Sched, Shared, Wait,
};
use std::path::PathBuf;
use std::sync::{Arc, Condvar, Mutex};
use std::thread::JoinHandle;
use std::time::Duration;

/// Set by the loop thread as it ends, however it ends (a drop guard): a waiting caller sleeps on it.
#[derive(Default)]
struct Finished {
    flag: Mutex<bool>,
    cv: Condvar,
}

impl Finished {
    fn set(&self, value: bool) {
        if let Ok(mut f) = self.flag.lock() {
            *f = value;
        }
        self.cv.notify_all();
    }

    /// Waits up to `d` for the flag; true if it is set (or its lock is poisoned: do not wait on it).
    fn wait(&self, d: Duration) -> bool {
        let Ok(g) = self.flag.lock() else {
            return true;
        };
        self.cv
            .wait_timeout_while(g, d, |f| !*f)
            .map_or(true, |(f, _)| *f)
    }
}

/// Sets [`Finished`] when dropped.
struct SetOnDrop(Arc<Finished>);

impl Drop for SetOnDrop {
    fn drop(&mut self) {
        self.0.set(true);
    }
}

/// The controller and the IO of a session.
pub type Parts = (Box<dyn Controller>, Box<dyn Io>);
type Outcome = (Parts, pm_core::Result<End>);

/// The options of a session (`pm_axis.Runner`'s keywords).
#[derive(Debug, Clone)]
pub struct Options {
    /// The period, s (the controller's inner sample time).
    pub period: f64,
    /// `"sleep"` or `"spin"`.
    pub wait: String,
    /// The spun part of a `"spin"` wait, s (within [0, period]).
    pub spin: f64,
    /// 1..99 asks for SCHED_FIFO; 0 keeps the default policy.
    pub priority: i32,
    /// Longest safe stop, s.
    pub settle_limit: f64,
    /// The MCAP file of the (one) run, whether it may replace an existing file, the run's scenario text
    /// and version, and the `pm_axis.user` metadata.
    pub record: Option<Record>,
    /// The live view's `HOST:PORT` (`crate::live`; port 0 picks a free one), None: no live view.
    pub live: Option<String>,
}

/// What a recorded session writes besides the samples.
#[derive(Debug, Clone)]
pub struct Record {
    /// The file.
    pub path: PathBuf,
    /// Replace an existing file.
    pub force: bool,
    /// The scenario's TOML text.
    pub scenario: String,
    /// The version of pm-axis.
    pub version: String,
    /// `pm_axis.user` metadata.
    pub user: Vec<(String, String)>,
}

impl Options {
    /// The defaults of `pm_axis.Runner` for `period`.
    pub fn new(period: f64) -> Self {
        Options {
            period,
            wait: "spin".into(),
            spin: 2e-4,
            priority: 80,
            settle_limit: 5.0,
            record: None,
            live: None,
        }
    }
}

/// How a joined run ended.
#[derive(Debug)]
pub struct Joined {
    /// The loop's end (None: no run had started since the last join).
    pub end: Option<pm_core::Result<End>>,
    /// What went wrong with the recording (never a reason to stop the axis).
    pub warnings: Vec<String>,
}

/// A runner session (see the module doc).
pub struct Session {
    parts: Mutex<Option<Parts>>,
    thread: Mutex<Option<JoinHandle<Outcome>>>,
    finished: Arc<Finished>,
    shared: Arc<Shared>,
    cancel: Cancel,
    cfg: LoopConfig,
    priority: i32,
    wait_name: &'static str,
    paced: bool,
    recording: Option<Mutex<RunnerRecording>>,
}

/// The loop's wait from the options, or the message naming the bad option.
fn wait_of(o: &Options) -> Result<(Wait, &'static str), String> {
    match o.wait.as_str() {
        "sleep" => Ok((Wait::Sleep, "sleep")),
        "spin" => {
            if !(o.spin.is_finite() && (0.0..=o.period).contains(&o.spin)) {
                return Err(format!(
                    "spin: must be within [0, period] s (got {})",
                    o.spin
                ));
            }
            let margin_ns = (o.spin * 1e9).round() as u64;
            Ok((Wait::Spin { margin_ns }, "spin"))
        }
        w => Err(format!("wait: must be \"sleep\" or \"spin\" (got {w:?})")),
    }
}

impl Session {
    /// A session of `ctrl` and `io` with the options `o` (checked: the period against the controller and
    /// the IO, the wait, the priority, the settle limit, the recording's path; nothing is created until
    /// a run starts). Errors are messages naming the option.
    pub fn new(ctrl: Box<dyn Controller>, io: Box<dyn Io>, o: &Options) -> Result<Self, String> {
        let period =
            check_period(o.period, ctrl.as_ref(), io.as_ref()).map_err(|e| e.to_string())?;
        let (wait, wait_name) = wait_of(o)?;
        if !(0..=99).contains(&o.priority) {
            return Err(format!(
                "priority: must be within 0..99 (got {})",
                o.priority
            ));
        }
        if !(o.settle_limit.is_finite() && o.settle_limit >= 0.0) {
            return Err(format!(
                "settle_limit: must be >= 0 s (got {})",
                o.settle_limit
            ));
        }
        let paced = io.paced();
        let live = match &o.live {
            Some(addr) => {
                let name = format!("pm-axis {}", env!("CARGO_PKG_VERSION"));
                Some(Arc::new(LiveServer::start(addr, &name, period)?))
            }
            None => None,
        };
        let recording = if o.record.is_some() || live.is_some() {
            let r = o.record.as_ref();
            let info = RunInfo {
                scenario: r.map(|r| r.scenario.clone()).unwrap_or_default(),
                version: r.map_or_else(
                    || env!("CARGO_PKG_VERSION").to_string(),
                    |r| r.version.clone(),
                ),
                start_ns: 0,
                inner_sample_time: ctrl.inner_sample_time(),
                nmpc_ratio: ctrl.nmpc_ratio(),
                source: "runner".into(),
                user: r.map(|r| r.user.clone()).unwrap_or_default(),
            };
            let (path, force) = (r.map(|r| r.path.as_path()), r.is_some_and(|r| r.force));
            Some(RunnerRecording::new(path, force, info, live)?)
        } else {
            None
        };
        let shared = match &recording {
            Some(r) => Shared::with_recording(r.ring.clone()),
            None => Shared::new(),
        };
        Ok(Session {
            parts: Mutex::new(Some((ctrl, io))),
            thread: Mutex::new(None),
            finished: Arc::default(),
            shared: Arc::new(shared),
            cancel: Cancel::new(),
            cfg: LoopConfig {
                period,
                cycles: None,
                wait,
                settle_limit: o.settle_limit,
            },
            priority: o.priority,
            wait_name,
            paced,
            recording: recording.map(Mutex::new),
        })
    }

    /// True while the loop runs.
    pub fn running(&self) -> bool {
        self.thread
            .lock()
            .ok()
            .is_some_and(|t| t.as_ref().is_some_and(|t| !t.is_finished()))
    }

    /// Starts the loop in its own thread for `seconds` (None: until [`Session::stop`]); returns once
    /// the thread has set its scheduling policy. The previous run must have been joined.
    pub fn start(&self, seconds: Option<f64>) -> Result<(), String> {
        if self.running() {
            return Err("runner: already running (stop it first)".into());
        }
        if self.thread.lock().ok().is_some_and(|t| t.is_some()) {
            return Err("runner: its last run was not joined".into());
        }
        let cycles = match seconds {
            Some(s) => Some(cycles_of(s, self.cfg.period).map_err(|e| e.to_string())?),
            None => None,
        };
        let Some((mut ctrl, mut io)) = self.parts.lock().ok().and_then(|mut p| p.take()) else {
            return Err("runner: its controller was lost by a failed run".into());
        };
        if let Some(rec) = &self.recording {
            let started = rec
                .lock()
                .map_err(|_| "runner: its recording was lost".to_string())
                .and_then(|mut r| r.start());
            if let Err(e) = started {
                if let Ok(mut p) = self.parts.lock() {
                    *p = Some((ctrl, io));
                }
                return Err(e);
            }
        }
        self.shared.clear();
        self.cancel.reset();
        let cfg = LoopConfig { cycles, ..self.cfg };
        let (shared, cancel) = (self.shared.clone(), self.cancel.clone());
        let priority = if self.paced { self.priority } else { 0 };
        self.finished.set(false);
        let finished = SetOnDrop(self.finished.clone());
        let spawned = std::thread::Builder::new()
            .name("pm-axis-runner".into())
            .spawn(move || {
                let _finished = finished;
                shared.set_sched(if priority == 0 {
                    Sched::Normal
                } else {
                    match rt::set_fifo(priority) {
                        Ok(()) => Sched::Fifo,
                        Err(e) => Sched::Refused(e),
                    }
                });
                let r = run_loop(ctrl.as_mut(), io.as_mut(), &cfg, &shared, &cancel);
                ((ctrl, io), r)
            })
            .map_err(|_| "runner: could not start the loop thread".to_string())?;
        if let Ok(mut slot) = self.thread.lock() {
            *slot = Some(spawned);
        }
        for _ in 0..10_000 {
            if self.shared.sched() != Sched::Pending {
                break;
            }
            std::thread::sleep(Duration::from_micros(100));
        }
        Ok(())
    }

    /// Asks the loop to stop (the controller's safe state, then the valves closed): one atomic store,
    /// safe from a signal handler or any thread; does nothing when no loop runs.
    pub fn stop(&self) {
        self.cancel.cancel();
    }

    /// Waits up to `d` for the loop to end; true if it has (or none runs).
    pub fn wait_for(&self, d: Duration) -> bool {
        !self.running() || self.finished.wait(d)
    }

    /// Waits for the loop thread, takes the controller and the IO back and finishes the recording.
    pub fn join(&self) -> Joined {
        let Some(t) = self.thread.lock().ok().and_then(|mut t| t.take()) else {
            return Joined {
                end: None,
                warnings: Vec::new(),
            };
        };
        let (end, parts) = match t.join() {
            Ok((parts, r)) => (r, Some(parts)),
            Err(_) => (
                Err(pm_core::Error::Solver {
                    reason: "internal error in the runner's loop",
                }),
                None,
            ),
        };
        if let (Some(p), Ok(mut slot)) = (parts, self.parts.lock()) {
            *slot = Some(p);
        }
        Joined {
            end: Some(end),
            warnings: self.finish_recording(),
        }
    }

    fn finish_recording(&self) -> Vec<String> {
        let Some(rec) = &self.recording else {
            return Vec::new();
        };
        let s = self.shared.status();
        let counters = Counters {
            cycles: s.cycles,
            overruns: s.overruns,
            missed: s.missed,
            period_us: self.cfg.period * 1e6,
            paced: self.paced,
        };
        rec.lock()
            .map(|mut r| r.finish(&counters))
            .unwrap_or_default()
    }

    /// Calls `f` with the controller while no loop runs (None while one runs, or if it was lost).
    pub fn with_controller<R>(&self, f: impl FnOnce(&dyn Controller) -> R) -> Option<R> {
        let p = self.parts.lock().ok()?;
        p.as_ref().map(|(c, _)| f(c.as_ref()))
    }

    /// The lock-free status and histograms of the loop.
    pub fn shared(&self) -> &Shared {
        &self.shared
    }

    /// The loop's settings.
    pub fn config(&self) -> &LoopConfig {
        &self.cfg
    }

    /// `"sleep"` or `"spin"`.
    pub fn wait_name(&self) -> &'static str {
        self.wait_name
    }

    /// True if the loop keeps to the wall clock (the IO is paced).
    pub fn paced(&self) -> bool {
        self.paced
    }

    /// The scheduling policy the loop got, as text.
    pub fn sched_text(&self) -> String {
        match self.shared.sched() {
            Sched::Pending => "pending".into(),
            Sched::Fifo => format!("SCHED_FIFO {}", self.priority),
            Sched::Normal => "SCHED_OTHER".into(),
            Sched::Refused(e) => format!("SCHED_OTHER (SCHED_FIFO refused: {})", rt::errno_text(e)),
        }
    }

    /// The live view's address and its viewers so far (None without a live view).
    pub fn live(&self) -> Option<(std::net::SocketAddr, Vec<ViewerStats>)> {
        let rec = self.recording.as_ref()?.lock().ok()?;
        let l = rec.live()?;
        Some((l.addr(), l.viewers()))
    }

    /// The samples the recording dropped (0 without one).
    pub fn recording_dropped(&self) -> u64 {
        self.shared.recording().map_or(0, |r| r.dropped())
    }
}

impl Drop for Session {
    fn drop(&mut self) {
        self.stop();
        if let Some(t) = self.thread.lock().ok().and_then(|mut t| t.take()) {
            let _ = t.join();
        }
    }
}

/// p50, p99 and max of a histogram of nanoseconds, in microseconds (max NaN when empty).
pub fn quantiles_us(h: &Histogram) -> [f64; 3] {
    let p50 = h.quantile(0.5);
    let max = if p50.is_nan() {
        f64::NAN
    } else {
        h.max() * 1e-3
    };
    [p50 * 1e-3, h.quantile(0.99) * 1e-3, max]
}
