//! `pmx_supervisor`: the supervisor (`pm_core::supervisor::Supervisor`) around the cascade of a
//! scenario, made as `pm_axis.Supervisor` makes it, and its status as a versioned out-struct.

use crate::config::pmx_config;
use crate::controller::{config_ref, controller_of};
use crate::ffi::{
    call_mut, call_ref, construct, free, last_error_of, null, read_array, write_array,
    write_versioned, Handle,
};
use crate::pmx_status;
use pm_core::supervisor::{Reason, SafeAction, Supervisor, N_REASONS};
use std::ffi::c_char;

/// The number of the supervisor's reason codes (`counts` of `pmx_supervisor_report`).
pub const PMX_REASON_COUNT: usize = 18;
const _: () = assert!(PMX_REASON_COUNT == N_REASONS);

/// The supervised cascade of a scenario: fallback ladder, fault detection, watchdog, safe state.
/// Opaque; one thread at a time (the caller's lock if shared).
pub struct pmx_supervisor(pub(crate) Handle<Supervisor>);

/// The supervisor's status (`pm_axis.Supervisor.status()`). Versioned: set `size = sizeof(pmx_supervisor_report)`
/// before the call; the library fills the fields that fit in `size` bytes (fields are only ever
/// appended) and sets `size` to the bytes it filled. Codes are -1 for "none".
#[repr(C)]
#[derive(Debug, Clone, Copy)]
pub struct pmx_supervisor_report {
    /// Set by the caller to `sizeof(pmx_supervisor_report)`; on return the bytes filled.
    pub size: usize,
    /// The level of the last step: 0 normal, 1 fallback, 2 measurement fault, 3 safe state.
    pub level: u8,
    /// The highest level since the last reset.
    pub level_max: u8,
    /// True while the safe state is latched.
    pub safe: bool,
    /// The safe action while latched (0 brake, 1 hold_pressures, 2 close_valves; `pmx_safe_action_name`), else -1.
    pub action: i32,
    /// The reason code the safe state was entered for (`pmx_reason_name`), else -1.
    pub safe_reason: i32,
    /// The reason code of the active fault of each channel (x_S, v_S, p_l, p_r), else -1.
    pub active_faults: [i32; 4],
    /// How often each reason occurred since the last reset, by code.
    pub counts: [u64; PMX_REASON_COUNT],
    /// True if there was an event since the reset (then the `last_event_*` fields hold it).
    pub has_last_event: bool,
    /// Time of the newest event, s.
    pub last_event_t: f64,
    /// Level after the newest event.
    pub last_event_level: u8,
    /// Reason code of the newest event.
    pub last_event_reason: i32,
    /// Channel of the newest event (0 x_S, 1 v_S, 2 p_l, 3 p_r), else -1.
    pub last_event_channel: i32,
    /// Overruns since the last reset.
    pub overruns: u64,
    /// Overruns in a row now.
    pub overruns_in_a_row: u32,
    /// Inner samples the cascade skipped (not replayed).
    pub skipped_samples: u64,
}

fn code(r: Option<Reason>) -> i32 {
    r.map_or(-1, |r| i32::from(r.code()))
}

fn report_of(s: &Supervisor) -> pmx_supervisor_report {
    let st = s.status();
    let ev = st.last_event;
    pmx_supervisor_report {
        size: std::mem::size_of::<pmx_supervisor_report>(),
        level: st.level,
        level_max: st.level_max,
        safe: st.safe,
        action: st.action.map_or(-1, |a| match a {
            SafeAction::Brake => 0,
            SafeAction::HoldPressures => 1,
            SafeAction::CloseValves => 2,
        }),
        safe_reason: code(st.safe_reason),
        active_faults: st.active.map(code),
        counts: st.counts,
        has_last_event: ev.is_some(),
        last_event_t: ev.map_or(f64::NAN, |e| e.t),
        last_event_level: ev.map_or(0, |e| e.level),
        last_event_reason: code(ev.map(|e| e.reason)),
        last_event_channel: ev.and_then(|e| e.channel).map_or(-1, i32::from),
        overruns: st.overruns,
        overruns_in_a_row: st.overruns_in_a_row,
        skipped_samples: st.skipped_samples,
    }
}

/// Makes the supervisor of the scenario `c`: its `[controller]`, trajectory and `[supervisor]`
/// settings (`enabled` is not needed). `*out`, `err`, the statuses and the rules as
/// `pmx_controller_new`.
///
/// # Safety
/// `c` is NULL or a live `pmx_config`; `out` is NULL or writable; `err` is NULL or `err_len` writable
/// bytes.
#[no_mangle]
pub unsafe extern "C" fn pmx_supervisor_new(
    c: *const pmx_config,
    out: *mut *mut pmx_supervisor,
    err: *mut c_char,
    err_len: usize,
) -> pmx_status {
    // SAFETY: forwarded from the caller's guarantees.
    unsafe {
        construct(out, err, err_len, || {
            let c = config_ref(c)?;
            let s = Supervisor::with_controller(c.file.sim.supervisor, controller_of(c)?)?;
            Ok(pmx_supervisor(Handle::new(s)))
        })
    }
}

/// Restarts at t = 0 with the measurement `(x_S, v_S, p_l, p_r)` (it must be valid); the statuses as
/// `pmx_controller_reset`.
///
/// # Safety
/// `h` is NULL or a live handle; `measurement` is NULL or 4 readable doubles.
#[no_mangle]
pub unsafe extern "C" fn pmx_supervisor_reset(
    h: *mut pmx_supervisor,
    measurement: *const f64,
) -> pmx_status {
    // SAFETY: `h` is NULL or a live handle used by this thread only (caller).
    let h = unsafe { h.as_mut() }.map(|h| &mut h.0);
    call_mut(h, |s| {
        // SAFETY: `measurement` is NULL or 4 readable doubles (caller).
        let m = unsafe { read_array::<4>(measurement, "measurement: must not be NULL") }?;
        Ok(s.reset(m)?)
    })
}

/// One step at time `t` with the measurement `(x_S, v_S, p_l, p_r)`, whatever its values (NaN, inf,
/// spikes, frozen readings are detected and replaced): writes finite spool commands within [-1, 1]
/// into `command`. Real time as `pmx_controller_step`.
///
/// Returns `PMX_OK`; `PMX_INVALID_INPUT` only for a bad `t` (not finite, earlier than the previous
/// step's or than 0 after the reset, beyond the sample grid; nothing changed); `PMX_NULL_ARGUMENT`;
/// `PMX_INTERNAL`.
///
/// # Safety
/// `h` is NULL or a live handle; `measurement` is NULL or 4 readable doubles; `command` is NULL or 2
/// writable doubles.
#[no_mangle]
pub unsafe extern "C" fn pmx_supervisor_step(
    h: *mut pmx_supervisor,
    t: f64,
    measurement: *const f64,
    command: *mut f64,
) -> pmx_status {
    // SAFETY: `h` is NULL or a live handle used by this thread only (caller).
    let h = unsafe { h.as_mut() }.map(|h| &mut h.0);
    call_mut(h, |s| {
        // SAFETY: `measurement` is NULL or 4 readable doubles (caller).
        let m = unsafe { read_array::<4>(measurement, "measurement: must not be NULL") }?;
        if command.is_null() {
            return Err(null("command: must not be NULL"));
        }
        let cmd = s.step(t, m)?;
        // SAFETY: `command` is not NULL and has 2 writable doubles (caller).
        unsafe { write_array(&cmd, command, 2, "command", "command: must not be NULL") }
    })
}

/// Leaves the safe state: faults cleared and detected afresh, the trajectory's reference again.
///
/// Returns `PMX_OK`, `PMX_NULL_ARGUMENT`, `PMX_INTERNAL`.
///
/// # Safety
/// `h` is NULL or a live handle.
#[no_mangle]
pub unsafe extern "C" fn pmx_supervisor_reset_fault(h: *mut pmx_supervisor) -> pmx_status {
    // SAFETY: `h` is NULL or a live handle used by this thread only (caller).
    let h = unsafe { h.as_mut() }.map(|h| &mut h.0);
    call_mut(h, |s| {
        s.reset_fault();
        Ok(())
    })
}

/// Fills `*out` with the status (see `pmx_supervisor_report`: set `out->size` first). Allocates
/// nothing.
///
/// Returns `PMX_OK`; `PMX_NULL_ARGUMENT`; `PMX_INVALID_INPUT` (`out->size` smaller than the `size`
/// field itself); `PMX_INTERNAL`.
///
/// # Safety
/// `h` is NULL or a live handle; `out` is NULL or `out->size` writable bytes.
#[no_mangle]
pub unsafe extern "C" fn pmx_supervisor_status(
    h: *const pmx_supervisor,
    out: *mut pmx_supervisor_report,
) -> pmx_status {
    // SAFETY: `h` is NULL or a live handle used by this thread only (caller).
    let h = unsafe { h.as_ref() }.map(|h| &h.0);
    call_ref(h, |s| {
        // SAFETY: `out` is NULL or `out->size` writable bytes (caller).
        unsafe { write_versioned(&report_of(s), out) }
    })
}

/// The name of a reason code (`"non_finite"`, `"fault_timeout"`, ...; as Python's `status()` and
/// `pm_axis.supervisor_reasons()`), a static string; "" for an unknown code.
#[no_mangle]
pub extern "C" fn pmx_reason_name(code: i32) -> *const c_char {
    let name = usize::try_from(code)
        .ok()
        .and_then(|i| Reason::ALL.get(i))
        .map_or("\0", |r| reason_cstr(*r));
    name.as_ptr().cast()
}

fn reason_cstr(r: Reason) -> &'static str {
    match r {
        Reason::Recovered => "recovered\0",
        Reason::NmpcFailure => "nmpc_failure\0",
        Reason::PressureLoopFailure => "pressure_loop_failure\0",
        Reason::NonFinite => "non_finite\0",
        Reason::OutOfRange => "out_of_range\0",
        Reason::Spike => "spike\0",
        Reason::Stuck => "stuck\0",
        Reason::FaultTimeout => "fault_timeout\0",
        Reason::EndStop => "end_stop\0",
        Reason::TrackingError => "tracking_error\0",
        Reason::PressureLimit => "pressure_limit\0",
        Reason::PressureLost => "pressure_lost\0",
        Reason::Overrun => "overrun\0",
        Reason::Watchdog => "watchdog\0",
        Reason::ControllerFailure => "controller_failure\0",
        Reason::NotReset => "not_reset\0",
        Reason::FaultReset => "fault_reset\0",
        Reason::Stopped => "stopped\0",
    }
}

/// The name of a safe action code (0 `"brake"`, 1 `"hold_pressures"`, 2 `"close_valves"`), a static
/// string; "" for an unknown code.
#[no_mangle]
pub extern "C" fn pmx_safe_action_name(code: i32) -> *const c_char {
    let s = match code {
        0 => "brake\0",
        1 => "hold_pressures\0",
        2 => "close_valves\0",
        _ => "\0",
    };
    s.as_ptr().cast()
}

/// The message of the last failed call; as `pmx_controller_last_error`.
///
/// # Safety
/// `h` is NULL or a live handle; `buf` is NULL or `len` writable bytes.
#[no_mangle]
pub unsafe extern "C" fn pmx_supervisor_last_error(
    h: *const pmx_supervisor,
    buf: *mut c_char,
    len: usize,
) -> usize {
    // SAFETY: `h` is NULL or a live handle used by this thread only; `buf` as the caller guarantees.
    unsafe { last_error_of(h.as_ref().map(|h| &h.0), buf, len) }
}

/// Frees the supervisor; NULL does nothing.
///
/// # Safety
/// `h` is NULL or a handle not freed before and not in use.
#[no_mangle]
pub unsafe extern "C" fn pmx_supervisor_free(h: *mut pmx_supervisor) {
    // SAFETY: forwarded from the caller's guarantee.
    unsafe { free(h) }
}

/// The reference the supervised cascade follows at time `t` (as `pmx_controller_reference`: the
/// braking profile once the supervisor brakes).
///
/// # Safety
/// `h` is NULL or a live handle; `out` is NULL or 4 writable doubles.
#[no_mangle]
pub unsafe extern "C" fn pmx_supervisor_reference(
    h: *const pmx_supervisor,
    t: f64,
    out: *mut f64,
) -> pmx_status {
    // SAFETY: `h` is NULL or a live handle (caller).
    let h = unsafe { h.as_ref() }.map(|h| &h.0);
    // SAFETY: `out` is NULL or 4 writable doubles (caller).
    call_ref(h, |s| unsafe {
        crate::controller::write_reference(s.controller(), t, out)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reason_names_are_the_cores() {
        for r in Reason::ALL {
            assert_eq!(reason_cstr(r).trim_end_matches('\0'), r.name());
        }
    }
}
