//! `pmx_plant`: the truth plant (`pm_core::plant::Plant`) of a scenario, as `pm_axis.Plant` makes it,
//! for tests and hardware-in-the-loop.

use crate::config::pmx_config;
use crate::controller::config_ref;
use crate::ffi::{
    call_mut, call_ref, construct, free, last_error_of, null, read, write_array, Failure, Handle,
    LastError, PMX_INVALID_INPUT,
};
use crate::pmx_status;
use pm_core::plant::{Plant, NX};
use std::ffi::c_char;

/// The truth plant of a scenario, state `(x_S, v_S, p_l, p_r, s_l, s_r)` in SI units (Pa absolute).
/// Opaque; one thread at a time.
pub struct pmx_plant(pub(crate) Handle<Plant>);

/// Makes the plant of the scenario `c` (its `[plant]` table), at rest at mid-stroke with both muscles
/// at 4 bar and closed spools (`pmx_plant_set_state` with `pmx_controller_start_state` starts it as
/// `pm-axis simulate` does). `*out`, `err` and the statuses as `pmx_controller_new`.
///
/// # Safety
/// `c` is NULL or a live `pmx_config`; `out` is NULL or writable; `err` is NULL or `err_len` writable
/// bytes.
#[no_mangle]
pub unsafe extern "C" fn pmx_plant_new(
    c: *const pmx_config,
    out: *mut *mut pmx_plant,
    err: *mut c_char,
    err_len: usize,
) -> pmx_status {
    // SAFETY: forwarded from the caller's guarantees.
    unsafe {
        construct(out, err, err_len, || {
            let c = config_ref(c)?;
            Ok(pmx_plant(Handle::new(Plant::new(c.file.sim.plant)?)))
        })
    }
}

/// The length of the plant's state, `PMX_STATE_LEN` = 6; 0 for NULL.
///
/// # Safety
/// `h` is NULL or a live handle.
#[no_mangle]
pub unsafe extern "C" fn pmx_plant_state_len(h: *const pmx_plant) -> usize {
    // SAFETY: `h` is NULL or a live handle used by this thread only (caller).
    read(unsafe { h.as_ref() }.map(|h| &h.0), 0, |_| NX)
}

/// Sets the state `(x_S, v_S, p_l, p_r, s_l, s_r)` from `state` (`len` doubles, exactly 6).
///
/// Returns `PMX_OK`; `PMX_INVALID_INPUT` (`len` not 6, a value out of range; nothing changed);
/// `PMX_NULL_ARGUMENT`; `PMX_INTERNAL`.
///
/// # Safety
/// `h` is NULL or a live handle; `state` is NULL or `len` readable doubles.
#[no_mangle]
pub unsafe extern "C" fn pmx_plant_set_state(
    h: *mut pmx_plant,
    state: *const f64,
    len: usize,
) -> pmx_status {
    // SAFETY: `h` is NULL or a live handle used by this thread only (caller).
    let h = unsafe { h.as_mut() }.map(|h| &mut h.0);
    call_mut(h, |p| {
        if state.is_null() {
            return Err(null("state: must not be NULL"));
        }
        if len != NX {
            return Err(Failure(
                PMX_INVALID_INPUT,
                LastError::Text(format!("state: must have 6 elements, got {len}")),
            ));
        }
        let mut s = [0.0; NX];
        // SAFETY: `state` is not NULL and has `len` = 6 readable doubles (caller).
        unsafe { std::ptr::copy_nonoverlapping(state, s.as_mut_ptr(), NX) };
        Ok(p.set_state(s)?)
    })
}

/// Writes the state into `state` (`len` doubles, at least 6). Returns `PMX_OK`, `PMX_NULL_ARGUMENT`,
/// `PMX_BUFFER_TOO_SMALL` (nothing written), `PMX_INTERNAL`.
///
/// # Safety
/// `h` is NULL or a live handle; `state` is NULL or `len` writable doubles.
#[no_mangle]
pub unsafe extern "C" fn pmx_plant_state(
    h: *const pmx_plant,
    state: *mut f64,
    len: usize,
) -> pmx_status {
    // SAFETY: `h` is NULL or a live handle used by this thread only (caller).
    let h = unsafe { h.as_ref() }.map(|h| &h.0);
    call_ref(h, |p| {
        // SAFETY: `state` is NULL or `len` writable doubles (caller).
        unsafe { write_array(&p.state(), state, len, "state", "state: must not be NULL") }
    })
}

/// Integrates the plant over `dt` s (RK4 on the scenario's integration step) with the spool commands
/// `s_l`, `s_r` in [-1, 1] held.
///
/// Returns `PMX_OK`; `PMX_INVALID_INPUT` (a command outside [-1, 1] or not finite, `dt` not positive;
/// nothing changed); `PMX_NULL_ARGUMENT`; `PMX_SOLVER_FAILED`; `PMX_INTERNAL`.
///
/// # Safety
/// `h` is NULL or a live handle.
#[no_mangle]
pub unsafe extern "C" fn pmx_plant_step(
    h: *mut pmx_plant,
    s_l: f64,
    s_r: f64,
    dt: f64,
) -> pmx_status {
    // SAFETY: `h` is NULL or a live handle used by this thread only (caller).
    let h = unsafe { h.as_mut() }.map(|h| &mut h.0);
    call_mut(h, |p| Ok(p.step(s_l, s_r, dt)?))
}

/// The plant's simulated time, s; NaN for NULL.
///
/// # Safety
/// `h` is NULL or a live handle.
#[no_mangle]
pub unsafe extern "C" fn pmx_plant_time(h: *const pmx_plant) -> f64 {
    // SAFETY: `h` is NULL or a live handle used by this thread only (caller).
    read(unsafe { h.as_ref() }.map(|h| &h.0), f64::NAN, Plant::time)
}

/// True once the carriage touched an end stop; false for NULL.
///
/// # Safety
/// `h` is NULL or a live handle.
#[no_mangle]
pub unsafe extern "C" fn pmx_plant_end_stop_hit(h: *const pmx_plant) -> bool {
    // SAFETY: `h` is NULL or a live handle used by this thread only (caller).
    read(
        unsafe { h.as_ref() }.map(|h| &h.0),
        false,
        Plant::end_stop_hit,
    )
}

/// The message of the last failed call; as `pmx_controller_last_error`.
///
/// # Safety
/// `h` is NULL or a live handle; `buf` is NULL or `len` writable bytes.
#[no_mangle]
pub unsafe extern "C" fn pmx_plant_last_error(
    h: *const pmx_plant,
    buf: *mut c_char,
    len: usize,
) -> usize {
    // SAFETY: `h` is NULL or a live handle used by this thread only; `buf` as the caller guarantees.
    unsafe { last_error_of(h.as_ref().map(|h| &h.0), buf, len) }
}

/// Frees the plant; NULL does nothing.
///
/// # Safety
/// `h` is NULL or a handle not freed before and not in use.
#[no_mangle]
pub unsafe extern "C" fn pmx_plant_free(h: *mut pmx_plant) {
    // SAFETY: forwarded from the caller's guarantee.
    unsafe { free(h) }
}
