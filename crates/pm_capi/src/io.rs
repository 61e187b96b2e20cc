//! `pmx_io`: the IO driver interface of the runner, a versioned struct of C callbacks (the plant side of
//! `pm_core::runner::Io`), and the built-in driver of the simulated rig (`pmx_io_sim_rig`, the runner's
//! `SimIo`: each read is the rig's measurement, each write advances it by one sample).
//!
//! Real-time rules for a driver: `read` and `write` are called from the runner's loop thread, once per
//! cycle each, in that order; they must not block longer than the period allows, allocate or take locks
//! shared with a thread of lower priority. `read` writes the four doubles of the measurement (a NaN for
//! a reading that did not come: the supervisor treats it as a sensor dropout) and returns `PMX_OK`; any
//! other status ends the run in the safe stop. `close` is called once, by `pmx_runner_free`.

use crate::config::pmx_config;
use crate::controller::config_ref;
use crate::ffi::{catch, null, write_text, Failure, LastError};
use crate::ffi::{PMX_INVALID_INPUT, PMX_OK};
use crate::pmx_status;
use pm_core::runner::{Io, SimIo};
use pm_core::trajectory::Reference;
use std::ffi::{c_char, c_void};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

/// The version of `pmx_io` this header describes (`pmx_io.version`).
pub const PMX_IO_VERSION: u32 = 1;

type ReadFn = unsafe extern "C" fn(user: *mut c_void, measurement: *mut f64) -> pmx_status;
type WriteFn = unsafe extern "C" fn(user: *mut c_void, command: *const f64) -> pmx_status;

/// An IO driver: the plant side of the runner's loop (see the module rules). Fill every field; the
/// runner copies the struct and owns the driver from `pmx_runner_new` on (it calls `close` when it is
/// freed; if `pmx_runner_new` fails, the driver stays the caller's).
#[repr(C)]
#[derive(Debug, Clone, Copy)]
pub struct pmx_io {
    /// `PMX_IO_VERSION`.
    pub version: u32,
    /// True if the loop must keep to the wall clock (hardware; a simulation in real time).
    pub paced: bool,
    /// The period the driver requires, s (0: none; else the runner's period must equal it).
    pub period: f64,
    /// Passed to every callback.
    pub user: *mut c_void,
    /// Reads the measurement `(x_S, v_S, p_l, p_r)` into `measurement` (4 doubles). Required.
    pub read: Option<unsafe extern "C" fn(user: *mut c_void, measurement: *mut f64) -> pmx_status>,
    /// Applies the spool commands `(s_l, s_r)` (2 doubles, each in [-1, 1]) until the next write.
    /// Required.
    pub write: Option<unsafe extern "C" fn(user: *mut c_void, command: *const f64) -> pmx_status>,
    /// Releases the driver (called once, by `pmx_runner_free`). Optional (NULL: nothing to release).
    pub close: Option<unsafe extern "C" fn(user: *mut c_void)>,
}

/// A checked `pmx_io` as the runner's `Io`.
pub(crate) struct CIo {
    io: pmx_io,
    read: ReadFn,
    write: WriteFn,
    /// Set once the runner owns the driver: only then does dropping this close it.
    owned: Arc<AtomicBool>,
}

// SAFETY: the driver's contract (docs/c_api.md): its callbacks are called from the runner's loop thread,
// one call at a time, and `user` belongs to the runner from `pmx_runner_new` on.
unsafe impl Send for CIo {}

impl CIo {
    /// The driver `io`, checked: its version, its callbacks, its period. It closes the driver when
    /// dropped only after `owned` is set (a runner that is refused leaves the driver to the caller).
    pub(crate) fn new(io: &pmx_io, owned: Arc<AtomicBool>) -> Result<Self, Failure> {
        if io.version != PMX_IO_VERSION {
            return Err(Failure(
                PMX_INVALID_INPUT,
                LastError::Static(
                    "io.version: must be PMX_IO_VERSION (a driver of another header)",
                ),
            ));
        }
        let read = io.read.ok_or_else(|| null("io.read: must not be NULL"))?;
        let write = io.write.ok_or_else(|| null("io.write: must not be NULL"))?;
        if !(io.period.is_finite() && io.period >= 0.0) {
            return Err(Failure(
                PMX_INVALID_INPUT,
                LastError::Static("io.period: must be finite and >= 0 s"),
            ));
        }
        Ok(CIo {
            io: *io,
            read,
            write,
            owned,
        })
    }
}

impl Io for CIo {
    fn read(&mut self) -> pm_core::Result<[f64; 4]> {
        let mut m = [f64::NAN; 4];
        // SAFETY: the driver's contract: `read` writes 4 doubles into `m`.
        let s = unsafe { (self.read)(self.io.user, m.as_mut_ptr()) };
        if s == PMX_OK {
            Ok(m)
        } else {
            Err(pm_core::Error::Solver {
                reason: "pmx_io: the driver's read failed",
            })
        }
    }

    fn write(&mut self, command: [f64; 2]) -> pm_core::Result<()> {
        // SAFETY: the driver's contract: `write` reads 2 doubles.
        let s = unsafe { (self.write)(self.io.user, command.as_ptr()) };
        if s == PMX_OK {
            Ok(())
        } else {
            Err(pm_core::Error::Solver {
                reason: "pmx_io: the driver's write failed",
            })
        }
    }

    fn paced(&self) -> bool {
        self.io.paced
    }

    fn period(&self) -> Option<f64> {
        (self.io.period > 0.0).then_some(self.io.period)
    }
}

impl Drop for CIo {
    fn drop(&mut self) {
        if let (Some(close), true) = (self.io.close, self.owned.load(Ordering::Acquire)) {
            // SAFETY: the driver's contract: `close` is called once, here.
            unsafe { close(self.io.user) };
        }
    }
}

unsafe extern "C" fn boxed_read<T: Io>(user: *mut c_void, m: *mut f64) -> pmx_status {
    let r = catch(|| {
        // SAFETY: `user` is the Box<T> of `boxed`, used by the loop thread only.
        let io = unsafe { &mut *user.cast::<T>() };
        let y = io.read()?;
        // SAFETY: `m` has 4 writable doubles (the runner's).
        unsafe { std::ptr::copy_nonoverlapping(y.as_ptr(), m, 4) };
        Ok(())
    });
    r.map_or_else(|Failure(s, _)| s, |()| PMX_OK)
}

unsafe extern "C" fn boxed_write<T: Io>(user: *mut c_void, c: *const f64) -> pmx_status {
    let r = catch(|| {
        // SAFETY: as in `boxed_read`; `c` has 2 readable doubles (the runner's).
        let (io, cmd) = unsafe { (&mut *user.cast::<T>(), [*c, *c.add(1)]) };
        Ok(io.write(cmd)?)
    });
    r.map_or_else(|Failure(s, _)| s, |()| PMX_OK)
}

unsafe extern "C" fn boxed_close<T>(user: *mut c_void) {
    // SAFETY: `user` is the Box<T> of `boxed`, closed once.
    drop(unsafe { Box::from_raw(user.cast::<T>()) });
}

/// A built-in driver as a `pmx_io`: the core IO boxed behind the user pointer.
fn boxed<T: Io + 'static>(io: T) -> pmx_io {
    pmx_io {
        version: PMX_IO_VERSION,
        paced: io.paced(),
        period: io.period().unwrap_or(0.0),
        user: Box::into_raw(Box::new(io)).cast(),
        read: Some(boxed_read::<T>),
        write: Some(boxed_write::<T>),
        close: Some(boxed_close::<T>),
    }
}

/// Fills `*out` with the built-in driver of the simulated rig of the scenario `c` (truth plant, measuring
/// chain and sensors, started as `pm-axis simulate` starts them; the runner's `SimIO`), `realtime`
/// pacing the loop to the wall clock. Unpaced, a run reproduces `simulate` sample for sample. Give it to
/// `pmx_runner_new` (which then closes it), or call `out->close(out->user)` yourself. Allocates.
///
/// Returns `PMX_OK`, `PMX_INVALID_INPUT`, `PMX_NULL_ARGUMENT`, `PMX_INTERNAL`; on failure `*out` is
/// untouched and `err` holds the message.
///
/// # Safety
/// `c` is NULL or a live `pmx_config`; `out` is NULL or writable; `err` is NULL or `err_len` writable
/// bytes.
#[no_mangle]
pub unsafe extern "C" fn pmx_io_sim_rig(
    c: *const pmx_config,
    realtime: bool,
    out: *mut pmx_io,
    err: *mut c_char,
    err_len: usize,
) -> pmx_status {
    let made = catch(|| {
        // SAFETY: `c` is NULL or live (caller).
        let c = unsafe { config_ref(c) }?;
        if out.is_null() {
            return Err(null("out: must not be NULL"));
        }
        let cfg = &c.file.sim;
        let r = Reference::from_moves(c.file.moves.clone(), cfg.controller.inner_sample_time)?;
        Ok(boxed(SimIo::new(cfg, &r, realtime)?))
    });
    // SAFETY: forwarded from the caller's guarantees.
    unsafe { fill(made, out, err, err_len) }
}

/// Fills `*out` with the built-in driver of a rig server (`pm-axis rig-server`, docs/udp.md) at
/// `host:port`, connecting at once: hellos until a welcome comes, up to `timeout` s. In lockstep the
/// loop is not paced; in real time a reading that does not come within the sample is NaN (the
/// supervisor's sensor dropout) and 0.5 s without one ends the run. Give it to `pmx_runner_new` (which
/// then closes it), or call `out->close(out->user)` yourself. Allocates.
///
/// Returns `PMX_OK`, `PMX_INVALID_INPUT` (no server answered, a bad address or timeout: the message
/// says which), `PMX_NULL_ARGUMENT`, `PMX_INTERNAL`.
///
/// # Safety
/// `host` is NULL or a NUL-terminated string; `out` is NULL or writable; `err` is NULL or `err_len`
/// writable bytes.
#[no_mangle]
pub unsafe extern "C" fn pmx_io_udp(
    host: *const c_char,
    port: u16,
    timeout: f64,
    out: *mut pmx_io,
    err: *mut c_char,
    err_len: usize,
) -> pmx_status {
    let made = catch(|| {
        if host.is_null() || out.is_null() {
            return Err(null("host, out: must not be NULL"));
        }
        if !(timeout.is_finite() && timeout > 0.0) {
            return Err(Failure(
                PMX_INVALID_INPUT,
                LastError::Static("timeout: must be > 0 s"),
            ));
        }
        // SAFETY: `host` is a NUL-terminated string (caller).
        let host = unsafe { std::ffi::CStr::from_ptr(host) }
            .to_str()
            .map_err(|_| Failure(PMX_INVALID_INPUT, LastError::Static("host: must be UTF-8")))?;
        let addr = format!("{host}:{port}");
        let udp = pm_net::UdpIo::connect(&addr, std::time::Duration::from_secs_f64(timeout))
            .map_err(|e| {
                Failure(
                    PMX_INVALID_INPUT,
                    LastError::Text(format!("udp://{addr}: {e}")),
                )
            })?;
        Ok(boxed(udp))
    });
    // SAFETY: forwarded from the caller's guarantees.
    unsafe { fill(made, out, err, err_len) }
}

/// Writes a made driver into `*out` and the message into `err`.
///
/// # Safety
/// `out` is NULL or writable (it is not NULL when `made` is Ok); `err` is NULL or `err_len` writable
/// bytes.
unsafe fn fill(
    made: Result<pmx_io, Failure>,
    out: *mut pmx_io,
    err: *mut c_char,
    err_len: usize,
) -> pmx_status {
    match made {
        Ok(io) => {
            // SAFETY: `out` is not NULL and writable (checked by the maker; caller).
            unsafe {
                *out = io;
                write_text(&"", err, err_len);
            }
            PMX_OK
        }
        Err(Failure(s, e)) => {
            // SAFETY: `err` is NULL or `err_len` writable bytes (caller).
            unsafe { write_text(&e, err, err_len) };
            s
        }
    }
}
