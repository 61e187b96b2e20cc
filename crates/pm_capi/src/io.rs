//! The runner's IO drivers in the C ABI: `pmx_io` (defined in `pm_net::c_driver`, with its real-time
//! rules, and shared with the Python `NativeIO`) and the built-in drivers: the simulated rig
//! (`pmx_io_sim_rig`, the runner's `SimIo`: each read is the rig's measurement, each write advances it by
//! one sample) and a rig server over UDP (`pmx_io_udp`).

use crate::config::pmx_config;
use crate::controller::config_ref;
use crate::ffi::{catch, null, write_text, Failure, LastError};
use crate::ffi::{PMX_INVALID_INPUT, PMX_NULL_ARGUMENT, PMX_OK};
use crate::pmx_status;
use pm_core::runner::{Io, SimIo};
use pm_core::trajectory::Reference;
pub use pm_net::c_driver::{pmx_io, PMX_IO_VERSION};
use pm_net::c_driver::{CIo, Refusal};
use std::ffi::{c_char, c_void};
use std::sync::atomic::AtomicBool;
use std::sync::Arc;

/// A checked driver for the runner (it closes the driver once `owned` is set).
pub(crate) fn c_io(io: &pmx_io, owned: Arc<AtomicBool>) -> Result<CIo, Failure> {
    CIo::new(io, owned).map_err(|r| match r {
        Refusal::Null(m) => Failure(PMX_NULL_ARGUMENT, LastError::Static(m)),
        Refusal::Invalid(m) => Failure(PMX_INVALID_INPUT, LastError::Static(m)),
    })
}

unsafe extern "C" fn boxed_read<T: Io>(user: *mut c_void, m: *mut f64) -> i32 {
    let r = catch(|| {
        // SAFETY: `user` is the Box<T> of `boxed`, used by the loop thread only.
        let io = unsafe { &mut *user.cast::<T>() };
        let y = io.read()?;
        // SAFETY: `m` has 4 writable doubles (the runner's).
        unsafe { std::ptr::copy_nonoverlapping(y.as_ptr(), m, 4) };
        Ok(())
    });
    r.map_or_else(|Failure(s, _)| s as i32, |()| PMX_OK as i32)
}

unsafe extern "C" fn boxed_write<T: Io>(user: *mut c_void, c: *const f64) -> i32 {
    let r = catch(|| {
        // SAFETY: as in `boxed_read`; `c` has 2 readable doubles (the runner's).
        let (io, cmd) = unsafe { (&mut *user.cast::<T>(), [*c, *c.add(1)]) };
        Ok(io.write(cmd)?)
    });
    r.map_or_else(|Failure(s, _)| s as i32, |()| PMX_OK as i32)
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
        now: None,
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
