//! `pmx_controller`: the cascade (`pm_core::cascade::AxisController`) of a scenario, made as
//! `pm_axis.AxisController` makes it (the scenario's controller, its trajectory's reference on the inner
//! grid), stepped every inner sample.

use crate::config::pmx_config;
use crate::ffi::{
    call_mut, call_ref, construct, free, last_error_of, null, read_array, write_array, Failure,
    Handle,
};
use crate::pmx_status;
use pm_core::cascade::AxisController;
use pm_core::trajectory::Reference;
use std::ffi::c_char;

/// The cascaded controller of a scenario: NMPC every t_s, pressure loops and observer every Dt.
/// Opaque; one thread at a time (the caller's lock if shared).
pub struct pmx_controller(pub(crate) Handle<AxisController>);

/// The controller of a config, as Python builds it: the scenario's controller settings and its
/// trajectory as the reference on the inner grid.
pub(crate) fn controller_of(c: &pmx_config) -> Result<AxisController, Failure> {
    let cfg = c.file.sim.controller.clone();
    let r = Reference::from_moves(c.file.moves.clone(), cfg.inner_sample_time)?;
    Ok(AxisController::new(cfg, r)?)
}

/// The config behind `c`, or `PMX_NULL_ARGUMENT`.
///
/// # Safety
/// `c` is NULL or a live `pmx_config`.
pub(crate) unsafe fn config_ref<'a>(c: *const pmx_config) -> Result<&'a pmx_config, Failure> {
    // SAFETY: `c` is NULL or live (caller); only read.
    unsafe { c.as_ref() }.ok_or_else(|| null("config: must not be NULL"))
}

/// Makes the controller of the scenario `c` (`c` may be freed afterwards).
///
/// On success `*out` is a new handle (free it with `pmx_controller_free`); call
/// `pmx_controller_reset` before the first step. On failure `*out` is NULL and `err` holds the message
/// (NUL-terminated, truncated to `err_len` bytes; `err` may be NULL). Allocates.
///
/// Returns `PMX_OK`, `PMX_INVALID_INPUT` (a setting the cascade refuses, e.g. a trajectory outside
/// the pressure limits), `PMX_NULL_ARGUMENT` (`c` or `out` NULL), `PMX_INTERNAL`.
///
/// # Safety
/// `c` is NULL or a live `pmx_config`; `out` is NULL or writable; `err` is NULL or `err_len` writable
/// bytes.
#[no_mangle]
pub unsafe extern "C" fn pmx_controller_new(
    c: *const pmx_config,
    out: *mut *mut pmx_controller,
    err: *mut c_char,
    err_len: usize,
) -> pmx_status {
    // SAFETY: forwarded from the caller's guarantees.
    unsafe {
        construct(out, err, err_len, || {
            Ok(pmx_controller(Handle::new(controller_of(config_ref(c)?)?)))
        })
    }
}

/// Writes the plant's start-up state `(x_S, v_S, p_l, p_r, s_l, s_r)` into `state` (`len` doubles, at
/// least `PMX_STATE_LEN` = 6): at rest at the reference's start, the pressures at the flat equilibrium
/// (47) of the controller's model, spools closed (what `pm-axis simulate` starts the plant at).
///
/// Returns `PMX_OK`, `PMX_NULL_ARGUMENT`, `PMX_BUFFER_TOO_SMALL` (`len` < `PMX_STATE_LEN`; nothing
/// written), `PMX_INTERNAL`. Read-only: it writes nothing into the handle, not even its last error.
///
/// # Safety
/// `h` is NULL or a live handle; `state` is NULL or `len` writable doubles.
#[no_mangle]
pub unsafe extern "C" fn pmx_controller_start_state(
    h: *const pmx_controller,
    state: *mut f64,
    len: usize,
) -> pmx_status {
    // SAFETY: `h` is NULL or a live handle used by this thread only (caller).
    let h = unsafe { h.as_ref() }.map(|h| &h.0);
    call_ref(h, |c| {
        // SAFETY: `state` is NULL or `len` writable doubles (caller).
        unsafe {
            write_array(
                &c.start_state(),
                state,
                len,
                "state",
                "state: must not be NULL",
            )
        }
    })
}

/// Restarts at t = 0 with the measurement `(x_S, v_S, p_l, p_r)` (m, m/s, Pa, Pa; it must be valid):
/// observer estimate 0, NMPC horizon from (47), the next step expected at t = 0. Allocates nothing.
///
/// Returns `PMX_OK`, `PMX_INVALID_INPUT` (a non-finite or out-of-range measurement; nothing changed),
/// `PMX_NULL_ARGUMENT`, `PMX_SOLVER_FAILED`, `PMX_INTERNAL`.
///
/// # Safety
/// `h` is NULL or a live handle; `measurement` is NULL or 4 readable doubles.
#[no_mangle]
pub unsafe extern "C" fn pmx_controller_reset(
    h: *mut pmx_controller,
    measurement: *const f64,
) -> pmx_status {
    // SAFETY: `h` is NULL or a live handle used by this thread only (caller).
    let h = unsafe { h.as_mut() }.map(|h| &mut h.0);
    call_mut(h, |c| {
        // SAFETY: `measurement` is NULL or 4 readable doubles (caller).
        let m = unsafe { read_array::<4>(measurement, "measurement: must not be NULL") }?;
        Ok(c.reset(m)?)
    })
}

/// One inner sample at time `t` (s; `t = k Dt` for the next `k`: 0 after a reset, then in order, none
/// repeated or skipped) with the measurement `(x_S, v_S, p_l, p_r)`: writes the spool commands
/// `(s_l, s_r)` in [-1, 1] into `command`. The NMPC runs inside every t_s.
///
/// Real time: allocates nothing, takes no lock, makes no system call, bounded work.
///
/// Returns `PMX_OK`; `PMX_INVALID_INPUT` (a non-finite or grossly out-of-range measurement, a `t`
/// that is not the next sample, a step before the reset), `PMX_SOLVER_FAILED`; `PMX_NULL_ARGUMENT`;
/// `PMX_INTERNAL`. On any error the controller and `command` are left as they were.
///
/// # Safety
/// `h` is NULL or a live handle; `measurement` is NULL or 4 readable doubles; `command` is NULL or 2
/// writable doubles.
#[no_mangle]
pub unsafe extern "C" fn pmx_controller_step(
    h: *mut pmx_controller,
    t: f64,
    measurement: *const f64,
    command: *mut f64,
) -> pmx_status {
    // SAFETY: `h` is NULL or a live handle used by this thread only (caller).
    let h = unsafe { h.as_mut() }.map(|h| &mut h.0);
    call_mut(h, |c| {
        // SAFETY: `measurement` is NULL or 4 readable doubles (caller).
        let m = unsafe { read_array::<4>(measurement, "measurement: must not be NULL") }?;
        if command.is_null() {
            return Err(null("command: must not be NULL"));
        }
        let s = c.step(t, m)?;
        // SAFETY: `command` is not NULL and has 2 writable doubles (caller).
        unsafe { write_array(&s, command, 2, "command", "command: must not be NULL") }
    })
}

/// The message of the handle's last failed call (e.g. `t: must be the next inner sample ... (got
/// 0.002)`; "" after a success), NUL-terminated into `buf` (`len` bytes, truncated to fit at a
/// character boundary). Returns the message's whole length without the NUL, as `snprintf`: a result
/// `>= len` means it was truncated. `buf` may be NULL (with any `len`) to ask for the length; a NULL
/// `h` gives 0 (and "" in `buf`). Allocates nothing.
///
/// # Safety
/// `h` is NULL or a live handle; `buf` is NULL or `len` writable bytes.
#[no_mangle]
pub unsafe extern "C" fn pmx_controller_last_error(
    h: *const pmx_controller,
    buf: *mut c_char,
    len: usize,
) -> usize {
    // SAFETY: `h` is NULL or a live handle used by this thread only; `buf` as the caller guarantees.
    unsafe { last_error_of(h.as_ref().map(|h| &h.0), buf, len) }
}

/// Frees the controller; NULL does nothing.
///
/// # Safety
/// `h` is NULL or a handle not freed before and not in use.
#[no_mangle]
pub unsafe extern "C" fn pmx_controller_free(h: *mut pmx_controller) {
    // SAFETY: forwarded from the caller's guarantee.
    unsafe { free(h) }
}

/// The Rust `AxisController` that `pmx_controller_new` wraps for the config `c` (for Rust benches and
/// tests comparing the two paths; not part of the C ABI).
pub fn axis_controller(c: &pmx_config) -> Result<AxisController, String> {
    controller_of(c).map_err(|Failure(_, e)| e.to_string())
}

/// Writes the reference the controller follows at time `t` (s, on the inner grid: the nearest inner
/// sample) into `out`: `(x_d, v_d, a_d, p_Md)` in m, m/s, m/s^2 and Pa (the trajectory's, or the braking
/// profile's once the supervisor brakes). With `t` the time of a step (or of `pmx_runner_status`), a
/// program logs its own tracking error x_S - x_d.
///
/// Returns `PMX_OK`, `PMX_INVALID_INPUT` (`t` negative or not finite), `PMX_NULL_ARGUMENT`. Read-only.
///
/// # Safety
/// `h` is NULL or a live handle; `out` is NULL or 4 writable doubles.
#[no_mangle]
pub unsafe extern "C" fn pmx_controller_reference(
    h: *const pmx_controller,
    t: f64,
    out: *mut f64,
) -> pmx_status {
    // SAFETY: `h` is NULL or a live handle (caller).
    let h = unsafe { h.as_ref() }.map(|h| &h.0);
    // SAFETY: `out` is NULL or 4 writable doubles (caller).
    call_ref(h, |c| unsafe { write_reference(c, t, out) })
}

/// The reference of `c` at `t` into `out`.
///
/// # Safety
/// `out` is NULL or 4 writable doubles.
pub(crate) unsafe fn write_reference(
    c: &AxisController,
    t: f64,
    out: *mut f64,
) -> Result<(), Failure> {
    let t = pm_core::error::finite("t", t)?;
    if t < 0.0 {
        return Err(pm_core::Error::invalid("t", "must be >= 0 s", t).into());
    }
    let k = (t / c.config().inner_sample_time).round() as usize;
    let r = c.reference_at(k);
    // SAFETY: `out` is NULL or 4 writable doubles (caller).
    unsafe {
        write_array(
            &[r.x, r.v, r.a, r.p_mean],
            out,
            4,
            "out",
            "out: must not be NULL",
        )
    }
}
