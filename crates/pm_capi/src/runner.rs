//! `pmx_runner`: the real-time runner from C (`pm_record::session::Session`, the same loop, thread,
//! safe stop and MCAP recording as `pm_axis.Runner`): a controller or a supervisor, an IO driver
//! (`pmx_io`), a fixed period on absolute deadlines, SCHED_FIFO when allowed.
//!
//! Threads: `pmx_runner_stop` may be called from any thread and from a signal handler, beside any other
//! call (one atomic store). `pmx_runner_status`, `pmx_runner_stats` and `pmx_runner_running` read the
//! loop's lock-free snapshot: any thread, any time. The other calls belong to the runner's owner, one at
//! a time.

use crate::config::pmx_config;
use crate::controller::{config_ref, pmx_controller};
use crate::ffi::{catch, null, write_text, write_versioned, Failure, LastError};
use crate::ffi::{
    PMX_BUFFER_TOO_SMALL, PMX_INVALID_INPUT, PMX_NULL_ARGUMENT, PMX_OK, PMX_SOLVER_FAILED,
};
use crate::io::{c_io, pmx_io};
use crate::pmx_status;
pub use crate::runner_types::*;
use crate::supervisor::pmx_supervisor;
use pm_core::runner::{Controller, End, Phase};
use pm_record::session::{quantiles_us, Options, Record, Session};
use std::ffi::{c_char, CStr};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};

/// A runner: its session and the last error of its owner's calls.
pub struct pmx_runner {
    session: Session,
    last: Mutex<LastError>,
}

/// Fills `*out` with the defaults for a period of `period` s (`pm_axis.Runner`'s): spin 2e-4 s,
/// priority 80, settle limit 5 s, no recording. Returns `PMX_OK` or `PMX_NULL_ARGUMENT`.
///
/// # Safety
/// `out` is NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn pmx_runner_options_init(
    out: *mut pmx_runner_options,
    period: f64,
) -> pmx_status {
    if out.is_null() {
        return PMX_NULL_ARGUMENT;
    }
    let d = Options::new(period);
    // SAFETY: `out` is not NULL and writable (caller).
    unsafe {
        *out = pmx_runner_options {
            size: std::mem::size_of::<pmx_runner_options>(),
            period,
            wait: PMX_WAIT_SPIN,
            spin: d.spin,
            priority: d.priority,
            settle_limit: d.settle_limit,
            record_path: std::ptr::null(),
            record_force: false,
            record_scenario: std::ptr::null(),
            record_meta: std::ptr::null(),
            live: std::ptr::null(),
        }
    };
    PMX_OK
}

fn invalid(msg: String) -> Failure {
    Failure(PMX_INVALID_INPUT, LastError::Text(msg))
}

/// A NUL-terminated UTF-8 text, or None for NULL.
///
/// # Safety
/// `p` is NULL or a NUL-terminated string.
unsafe fn text(p: *const c_char, what: &str) -> Result<Option<String>, Failure> {
    if p.is_null() {
        return Ok(None);
    }
    // SAFETY: `p` is a NUL-terminated string (caller).
    let s = unsafe { CStr::from_ptr(p) };
    s.to_str()
        .map(|s| Some(s.to_string()))
        .map_err(|_| invalid(format!("{what}: must be UTF-8")))
}

/// The options of `o` as the session's.
///
/// # Safety
/// `o` is a live `pmx_runner_options` whose strings are NULL or NUL-terminated.
unsafe fn options_of(o: &pmx_runner_options) -> Result<Options, Failure> {
    if o.size != std::mem::size_of::<pmx_runner_options>() {
        return Err(invalid(format!(
            "options.size: must be sizeof(pmx_runner_options) = {} (fill it with pmx_runner_options_init), got {}",
            std::mem::size_of::<pmx_runner_options>(),
            o.size
        )));
    }
    let wait = match o.wait {
        PMX_WAIT_SLEEP => "sleep",
        PMX_WAIT_SPIN => "spin",
        w => {
            return Err(invalid(format!(
                "options.wait: must be PMX_WAIT_SLEEP or PMX_WAIT_SPIN, got {w}"
            )))
        }
    };
    // SAFETY: the strings are NULL or NUL-terminated (caller).
    let (path, scenario, meta, live) = unsafe {
        (
            text(o.record_path, "options.record_path")?,
            text(o.record_scenario, "options.record_scenario")?,
            text(o.record_meta, "options.record_meta")?,
            text(o.live, "options.live")?,
        )
    };
    let mut user = Vec::new();
    for line in meta
        .as_deref()
        .unwrap_or("")
        .lines()
        .filter(|l| !l.trim().is_empty())
    {
        let Some((k, v)) = line.split_once('=') else {
            return Err(invalid(format!(
                "options.record_meta: each line must be key=value, got {line:?}"
            )));
        };
        user.push((k.trim().to_string(), v.trim().to_string()));
    }
    Ok(Options {
        period: o.period,
        wait: wait.into(),
        spin: o.spin,
        priority: o.priority,
        settle_limit: o.settle_limit,
        record: path.map(|p| Record {
            path: p.into(),
            force: o.record_force,
            scenario: scenario.unwrap_or_default(),
            version: env!("CARGO_PKG_VERSION").into(),
            user,
        }),
        live: live.map(|l| l.to_string()),
    })
}

/// Makes a runner of a copy of `controller` or of `supervisor` (exactly one of them; the runner takes a
/// copy of its state, as `pm_axis.Runner`), the driver `io` and the options `options` (see
/// `pmx_runner_options_init`). The runner owns the driver from here on and closes it in
/// `pmx_runner_free`; on failure the driver stays the caller's. A recording's path is checked here and
/// the file created when the run starts. Allocates.
///
/// Returns `PMX_OK`; `PMX_INVALID_INPUT` (an option, the period against the controller and the driver,
/// the driver's version, the recording's path: the message names it); `PMX_NULL_ARGUMENT`;
/// `PMX_INTERNAL`. `*out` and `err` as `pmx_controller_new`.
///
/// # Safety
/// `controller` and `supervisor` are NULL or live; `io` and `options` are NULL or readable (the
/// options' strings NULL or NUL-terminated); `out` is NULL or writable; `err` is NULL or `err_len`
/// writable bytes.
#[no_mangle]
pub unsafe extern "C" fn pmx_runner_new(
    controller: *const pmx_controller,
    supervisor: *const pmx_supervisor,
    io: *const pmx_io,
    options: *const pmx_runner_options,
    out: *mut *mut pmx_runner,
    err: *mut c_char,
    err_len: usize,
) -> pmx_status {
    // SAFETY: forwarded from the caller's guarantees.
    unsafe {
        crate::ffi::construct(out, err, err_len, || {
            let ctrl: Box<dyn Controller> = match (controller.as_ref(), supervisor.as_ref()) {
                (Some(c), None) => Box::new(c.0.inner.clone()),
                (None, Some(s)) => Box::new(s.0.inner.clone()),
                (None, None) => {
                    return Err(null("controller, supervisor: give one (both are NULL)"))
                }
                (Some(_), Some(_)) => {
                    return Err(invalid(
                        "controller, supervisor: give one of them, not both".into(),
                    ))
                }
            };
            let io = io.as_ref().ok_or_else(|| null("io: must not be NULL"))?;
            let o = options
                .as_ref()
                .ok_or_else(|| null("options: must not be NULL"))?;
            let opts = options_of(o)?;
            let owned = Arc::new(AtomicBool::new(false));
            let cio = c_io(io, owned.clone())?;
            // Refused: the driver stays the caller's (the CIo is dropped without closing it).
            let session = Session::new(ctrl, Box::new(cio), &opts).map_err(invalid)?;
            owned.store(true, Ordering::Release);
            Ok(pmx_runner {
                session,
                last: Mutex::new(LastError::None),
            })
        })
    }
}

impl pmx_runner {
    fn settle(&self, r: Result<(), Failure>) -> pmx_status {
        match r {
            Ok(()) => PMX_OK,
            Err(Failure(s, e)) => {
                if let Ok(mut l) = self.last.lock() {
                    *l = e;
                }
                s
            }
        }
    }

    /// Joins the loop and turns its end into a result.
    fn join(&self) -> Result<(), Failure> {
        let joined = self.session.join();
        match joined.end {
            None | Some(Ok(End::Completed | End::Stopped)) => Ok(()),
            Some(Ok(End::SettleTimeout)) => Err(Failure(
                PMX_SOLVER_FAILED,
                LastError::Static(
                    "runner: the controller did not reach its safe state within settle_limit; the valves were closed",
                ),
            )),
            Some(Err(e)) => Err(e.into()),
        }
    }
}

/// Runs the loop for `seconds` (blocking) and returns how it ended: `PMX_OK` when every cycle was served
/// or it was stopped safely; the driver's or the controller's error (`PMX_SOLVER_FAILED`,
/// `PMX_INVALID_INPUT`: the valves were closed; the message in `pmx_runner_last_error`);
/// `PMX_SOLVER_FAILED` also when a stop did not reach the safe state within the settle limit.
///
/// # Safety
/// `h` is NULL or a live runner, used by its owner.
#[no_mangle]
pub unsafe extern "C" fn pmx_runner_run(h: *mut pmx_runner, seconds: f64) -> pmx_status {
    // SAFETY: `h` is NULL or live (caller).
    let Some(r) = (unsafe { h.as_ref() }) else {
        return PMX_NULL_ARGUMENT;
    };
    let res = catch(|| {
        r.session.start(Some(seconds)).map_err(invalid)?;
        r.join()
    });
    r.settle(res)
}

/// Starts the loop in its own thread for `seconds` (INFINITY: until `pmx_runner_stop`) and returns at
/// once; `pmx_runner_wait` then joins it. Returns `PMX_OK`, `PMX_INVALID_INPUT` (running already, a bad
/// duration, the recording's file), `PMX_NULL_ARGUMENT`.
///
/// # Safety
/// `h` is NULL or a live runner, used by its owner.
#[no_mangle]
pub unsafe extern "C" fn pmx_runner_start(h: *mut pmx_runner, seconds: f64) -> pmx_status {
    // SAFETY: `h` is NULL or live (caller).
    let Some(r) = (unsafe { h.as_ref() }) else {
        return PMX_NULL_ARGUMENT;
    };
    let res = catch(|| {
        let s = if seconds == f64::INFINITY {
            None
        } else {
            Some(seconds)
        };
        r.session.start(s).map_err(invalid)
    });
    r.settle(res)
}

/// Asks the loop to stop: the controller's safe state, then both valves closed. One atomic store: safe
/// from any thread and from a signal handler, beside any other call; does nothing when no loop runs.
///
/// # Safety
/// `h` is NULL or a live runner.
#[no_mangle]
pub unsafe extern "C" fn pmx_runner_stop(h: *const pmx_runner) {
    // SAFETY: `h` is NULL or live (caller); `stop` is an atomic store.
    if let Some(r) = unsafe { h.as_ref() } {
        r.session.stop();
    }
}

/// Waits for a run started with `pmx_runner_start` to end and returns how it ended (as
/// `pmx_runner_run`); `PMX_OK` at once when none was started.
///
/// # Safety
/// `h` is NULL or a live runner, used by its owner.
#[no_mangle]
pub unsafe extern "C" fn pmx_runner_wait(h: *mut pmx_runner) -> pmx_status {
    // SAFETY: `h` is NULL or live (caller).
    let Some(r) = (unsafe { h.as_ref() }) else {
        return PMX_NULL_ARGUMENT;
    };
    let res = catch(|| r.join());
    r.settle(res)
}

/// True while the loop runs (false for NULL). Any thread.
///
/// # Safety
/// `h` is NULL or a live runner.
#[no_mangle]
pub unsafe extern "C" fn pmx_runner_running(h: *const pmx_runner) -> bool {
    // SAFETY: `h` is NULL or live (caller).
    unsafe { h.as_ref() }.is_some_and(|r| crate::ffi::catch_or(false, || r.session.running()))
}

/// Fills `*out` with the loop's latest snapshot (lock-free; any thread; set `out->size` first).
/// Returns `PMX_OK`, `PMX_NULL_ARGUMENT`, `PMX_INVALID_INPUT` (a size too small).
///
/// # Safety
/// `h` is NULL or a live runner; `out` is NULL or `out->size` writable bytes.
#[no_mangle]
pub unsafe extern "C" fn pmx_runner_status(
    h: *const pmx_runner,
    out: *mut pmx_runner_report,
) -> pmx_status {
    // SAFETY: `h` is NULL or live (caller).
    let Some(r) = (unsafe { h.as_ref() }) else {
        return PMX_NULL_ARGUMENT;
    };
    let res = catch(|| {
        let s = r.session.shared().status();
        let v = pmx_runner_report {
            size: std::mem::size_of::<pmx_runner_report>(),
            phase: match s.phase {
                Phase::Idle => 0,
                Phase::Running => 1,
                Phase::Stopping => 2,
                Phase::Stopped => 3,
                Phase::Failed => 4,
            },
            cycles: s.cycles,
            t: s.t,
            measurement: s.measurement,
            command: s.command,
            level: s.level,
            overruns: s.overruns,
            missed: s.missed,
            lateness: s.lateness,
        };
        // SAFETY: `out` is NULL or `out->size` writable bytes (caller).
        unsafe { write_versioned(&v, out) }
    });
    res.map_or_else(|Failure(s, _)| s, |()| PMX_OK)
}

/// Fills `*out` with the timing of the current or last run (`Runner.stats()`; any thread; set
/// `out->size` first). Returns as `pmx_runner_status`.
///
/// # Safety
/// `h` is NULL or a live runner; `out` is NULL or `out->size` writable bytes.
#[no_mangle]
pub unsafe extern "C" fn pmx_runner_stats(
    h: *const pmx_runner,
    out: *mut pmx_runner_timing,
) -> pmx_status {
    // SAFETY: `h` is NULL or live (caller).
    let Some(r) = (unsafe { h.as_ref() }) else {
        return PMX_NULL_ARGUMENT;
    };
    let res = catch(|| {
        let shared = r.session.shared();
        let s = shared.status();
        let [read, compute, write, lateness, jitter] =
            shared.histograms().map(|h| quantiles_us(&h.histogram()));
        let v = pmx_runner_timing {
            size: std::mem::size_of::<pmx_runner_timing>(),
            read_us: read,
            compute_us: compute,
            write_us: write,
            lateness_us: lateness,
            jitter_us: jitter,
            cycles: s.cycles,
            overruns: s.overruns,
            missed_deadlines: s.missed,
            paced: r.session.paced(),
            fifo: matches!(shared.sched(), pm_core::runner::Sched::Fifo),
            recording_dropped: r.session.recording_dropped(),
            period_us: r.session.config().period * 1e6,
            wait: match r.session.config().wait {
                pm_core::runner::Wait::Sleep => PMX_WAIT_SLEEP,
                pm_core::runner::Wait::Spin { .. } => PMX_WAIT_SPIN,
            },
            spin_us: match r.session.config().wait {
                pm_core::runner::Wait::Sleep => 0.0,
                pm_core::runner::Wait::Spin { margin_ns } => margin_ns as f64 * 1e-3,
            },
        };
        // SAFETY: `out` is NULL or `out->size` writable bytes (caller).
        unsafe { write_versioned(&v, out) }
    });
    res.map_or_else(|Failure(s, _)| s, |()| PMX_OK)
}

/// A query that writes a text into the caller's `buf`: NULL `h`, `buf` or `needed` first
/// (`PMX_NULL_ARGUMENT`), then `text` of the runner; `*needed` gets its length without the NUL, and the
/// text and its NUL go into `buf` whole, or nothing does (`PMX_BUFFER_TOO_SMALL`).
///
/// # Safety
/// `h` is NULL or live; `buf` is NULL or `len` writable bytes; `needed` is NULL or writable.
unsafe fn text_out(
    h: *const pmx_runner,
    buf: *mut c_char,
    len: usize,
    needed: *mut usize,
    text: impl FnOnce(&pmx_runner) -> Result<String, Failure>,
) -> pmx_status {
    // SAFETY: `h` is NULL or live (caller).
    let Some(r) = (unsafe { h.as_ref() }) else {
        return PMX_NULL_ARGUMENT;
    };
    let res = catch(|| {
        if needed.is_null() || buf.is_null() {
            return Err(null("buf, needed: must not be NULL"));
        }
        let text = text(r)?;
        // SAFETY: `needed` is not NULL and writable (caller).
        unsafe { *needed = text.len() };
        if len <= text.len() {
            return Err(Failure(
                PMX_BUFFER_TOO_SMALL,
                LastError::Static("buf: shorter than the text and its NUL (see *needed)"),
            ));
        }
        // SAFETY: `buf` has `len` writable bytes, more than the text (caller; checked).
        unsafe { write_text(&text, buf, len) };
        Ok(())
    });
    res.map_or_else(|Failure(s, _)| s, |()| PMX_OK)
}

/// Writes into `buf` the learned model of the runner's controller as one self-contained scenario TOML:
/// the scenario `c` (the one the controller was made from) with `[controller.model]` the learned one,
/// no `base` (the text `pm-axis simulate --save-model` writes). `*needed` gets the text's length in
/// bytes without the NUL. Only between runs.
///
/// Returns `PMX_OK`; `PMX_BUFFER_TOO_SMALL` (`len` <= `*needed`; nothing written but `*needed`);
/// `PMX_INVALID_INPUT` (no learning, or a run in progress); `PMX_NULL_ARGUMENT`.
///
/// # Safety
/// `h` and `c` are NULL or live; `buf` is NULL or `len` writable bytes; `needed` is NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn pmx_runner_learned_toml(
    h: *const pmx_runner,
    c: *const pmx_config,
    buf: *mut c_char,
    len: usize,
    needed: *mut usize,
) -> pmx_status {
    // SAFETY: `h` is NULL or live, `c` NULL or live; `buf`, `len` and `needed` as above (caller).
    unsafe {
        text_out(h, buf, len, needed, |r| {
            let c = config_ref(c)?;
            r.session
                .with_controller(|ctrl| crate::learning::learned_toml(&c.file, ctrl.cascade()))
                .ok_or_else(|| invalid("runner: the learned model is read between runs".into()))?
        })
    }
}

/// Writes into `buf` the `HOST:PORT` the runner's live view listens on (`pmx_runner_options.live`, with
/// the port the system chose when it was 0), NUL-terminated; `*needed` gets its length without the NUL.
///
/// Returns `PMX_OK`; `PMX_BUFFER_TOO_SMALL` (`len` <= `*needed`; nothing written but `*needed`);
/// `PMX_INVALID_INPUT` (the runner has no live view); `PMX_NULL_ARGUMENT`.
///
/// # Safety
/// `h` is NULL or live; `buf` is NULL or `len` writable bytes; `needed` is NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn pmx_runner_live_address(
    h: *const pmx_runner,
    buf: *mut c_char,
    len: usize,
    needed: *mut usize,
) -> pmx_status {
    // SAFETY: `h` is NULL or live; `buf`, `len` and `needed` as above (caller).
    unsafe {
        text_out(h, buf, len, needed, |r| {
            let (addr, _) = r.session.live().ok_or_else(|| {
                invalid("runner: it has no live view (options.live was NULL)".into())
            })?;
            Ok(addr.to_string())
        })
    }
}

/// Fills `*out` with what learning does in the runner's controller (`pmx_learning_report`, as
/// `pmx_controller_learning`; set `out->size` first). Only between runs.
///
/// Returns `PMX_OK`; `PMX_INVALID_INPUT` (a run in progress); `PMX_NULL_ARGUMENT`.
///
/// # Safety
/// `h` is NULL or a live runner; `out` is NULL or `out->size` writable bytes.
#[no_mangle]
pub unsafe extern "C" fn pmx_runner_learning(
    h: *const pmx_runner,
    out: *mut crate::learning::pmx_learning_report,
) -> pmx_status {
    // SAFETY: `h` is NULL or live (caller).
    let Some(r) = (unsafe { h.as_ref() }) else {
        return PMX_NULL_ARGUMENT;
    };
    let res = catch(|| {
        let report = r
            .session
            .with_controller(|c| crate::learning::report_of(c.cascade()))
            .ok_or_else(|| invalid("runner: the learning state is read between runs".into()))?;
        // SAFETY: `out` is NULL or `out->size` writable bytes (caller).
        unsafe { write_versioned(&report, out) }
    });
    res.map_or_else(|Failure(s, _)| s, |()| PMX_OK)
}

/// The message of the runner's last failed call (as `pmx_controller_last_error`).
///
/// # Safety
/// `h` is NULL or a live runner; `buf` is NULL or `len` writable bytes.
#[no_mangle]
pub unsafe extern "C" fn pmx_runner_last_error(
    h: *const pmx_runner,
    buf: *mut c_char,
    len: usize,
) -> usize {
    // SAFETY: `h` is NULL or live (caller).
    let msg = unsafe { h.as_ref() }
        .and_then(|r| r.last.lock().ok().map(|l| l.to_string()))
        .unwrap_or_default();
    // SAFETY: `buf` as the caller guarantees.
    unsafe { write_text(&msg, buf, len) }
}

/// Stops the loop if it runs (the safe stop), waits for it, closes the driver and frees the runner
/// (the recording finished); NULL does nothing.
///
/// # Safety
/// `h` is NULL or a runner not freed before, and no other call on it runs.
#[no_mangle]
pub unsafe extern "C" fn pmx_runner_free(h: *mut pmx_runner) {
    // SAFETY: `h` is NULL or a live runner no other call uses (caller).
    if let Some(r) = unsafe { h.as_ref() } {
        r.session.stop();
        let _ = catch(|| {
            let _ = r.session.join();
            Ok(())
        });
    }
    // SAFETY: forwarded from the caller's guarantee.
    unsafe { crate::ffi::free(h) }
}
