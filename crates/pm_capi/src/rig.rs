//! `pmx_rig`: the simulated rig of a scenario as `pm-axis simulate` runs it (`pm_core::simulation::ScenarioRig`,
//! the step sequence `simulate` runs too: the truth plant started at the controller's start state, the measuring chain with sensor noise,
//! delays and quantisation, the computation delay; and the `[[faults]]` on the measurement, the plant
//! and the command), with the run's metrics accumulated from the true state. A C loop of
//! `pmx_rig_measure`, `pmx_supervisor_step` (or `pmx_controller_step`) and `pmx_rig_advance` is the loop
//! of `pm_core::simulation`, so it gets the metrics of `pm_axis.simulate`; the faults of the controller
//! itself (`nmpc_failure`, `overrun`) are not injected (a C program's own timing is what it is).

use crate::config::pmx_config;
use crate::controller::config_ref;
use crate::ffi::{
    call_mut, call_ref, construct, free, last_error_of, read, read_array, write_array, Handle,
};
use crate::pmx_status;
use pm_core::simulation::ScenarioRig;
use pm_core::trajectory::Reference;
use std::ffi::c_char;

/// The simulated rig of a scenario. Opaque; one thread at a time.
pub struct pmx_rig(pub(crate) Handle<ScenarioRig>);

/// The metrics of a run so far (docs/metrics.md), from the true plant state at the NMPC samples.
/// Versioned as `pmx_supervisor_report`: set `size` first.
#[repr(C)]
#[derive(Debug, Clone, Copy)]
pub struct pmx_metrics {
    /// Set by the caller to `sizeof(pmx_metrics)`; on return the bytes filled.
    pub size: usize,
    /// Largest |x_S - x_Sd| after 0.5 s, mm.
    pub max_abs_ex_mm: f64,
    /// RMS of x_S - x_Sd after 0.5 s, mm.
    pub rms_ex_mm: f64,
    /// Largest |(p_l + p_r)/2 - p_Md| after 0.5 s, bar.
    pub max_abs_ep_bar: f64,
    /// Mean |x_S - x_Sd| over the last 1 s of the scenario's duration, mm.
    pub ss_abs_ex_mm: f64,
    /// Mean |(p_l + p_r)/2 - p_Md| over the last 1 s, bar.
    pub ss_abs_ep_bar: f64,
    /// True if the carriage touched an end stop.
    pub end_stop_hit: bool,
    /// Inner samples advanced so far.
    pub samples: u64,
}

/// Makes the simulated rig of the scenario `c`. `*out`, `err` and the statuses as
/// `pmx_controller_new`.
///
/// # Safety
/// `c` is NULL or a live `pmx_config`; `out` is NULL or writable; `err` is NULL or `err_len` writable
/// bytes.
#[no_mangle]
pub unsafe extern "C" fn pmx_rig_new(
    c: *const pmx_config,
    out: *mut *mut pmx_rig,
    err: *mut c_char,
    err_len: usize,
) -> pmx_status {
    // SAFETY: forwarded from the caller's guarantees.
    unsafe {
        construct(out, err, err_len, || {
            let c = config_ref(c)?;
            let dt = c.file.sim.controller.inner_sample_time;
            let reference = Reference::from_moves(c.file.moves.clone(), dt)?;
            Ok(pmx_rig(Handle::new(ScenarioRig::new(
                &c.file.sim,
                &reference,
            )?)))
        })
    }
}

/// Writes the measurement `(x_S, v_S, p_l, p_r)` of the current sample (t = `pmx_rig_time`) into
/// `measurement`: the measuring chain and sensors, then the active `[[faults]]`. A sample has one
/// measurement: calling again before `pmx_rig_advance` gives the same values.
///
/// Returns `PMX_OK`, `PMX_NULL_ARGUMENT`, `PMX_SOLVER_FAILED`, `PMX_INTERNAL`.
///
/// # Safety
/// `h` is NULL or a live handle; `measurement` is NULL or 4 writable doubles.
#[no_mangle]
pub unsafe extern "C" fn pmx_rig_measure(h: *mut pmx_rig, measurement: *mut f64) -> pmx_status {
    // SAFETY: `h` is NULL or a live handle used by this thread only (caller).
    let h = unsafe { h.as_mut() }.map(|h| &mut h.0);
    call_mut(h, |r| {
        if measurement.is_null() {
            return Err(crate::ffi::null("measurement: must not be NULL"));
        }
        let m = r.measure()?;
        // SAFETY: `measurement` is not NULL and has 4 writable doubles (caller).
        unsafe {
            write_array(
                &m,
                measurement,
                4,
                "measurement",
                "measurement: must not be NULL",
            )
        }
    })
}

/// Applies the spool commands `command = (s_l, s_r)` (through the active command and plant faults) for
/// one inner sample and moves to the next sample; at NMPC samples the metrics take the true state
/// before the move. Reads the sample's measurement first if the caller did not. All or nothing: on an
/// error the rig is as it was (the plant, the measuring chain, the command queue, the metrics and the
/// sample index; only the sample's measurement, if the call read it, stays read).
///
/// Returns `PMX_OK`; `PMX_INVALID_INPUT` (a command outside [-1, 1] or not finite); `PMX_NULL_ARGUMENT`;
/// `PMX_SOLVER_FAILED` (the plant's integration failed); `PMX_INTERNAL`.
///
/// # Safety
/// `h` is NULL or a live handle; `command` is NULL or 2 readable doubles.
#[no_mangle]
pub unsafe extern "C" fn pmx_rig_advance(h: *mut pmx_rig, command: *const f64) -> pmx_status {
    // SAFETY: `h` is NULL or a live handle used by this thread only (caller).
    let h = unsafe { h.as_mut() }.map(|h| &mut h.0);
    call_mut(h, |r| {
        // SAFETY: `command` is NULL or 2 readable doubles (caller).
        let cmd = unsafe { read_array::<2>(command, "command: must not be NULL") }?;
        Ok(r.advance(cmd)?)
    })
}

/// The time of the current sample, s (`k * inner_sample_time`); NaN for NULL.
///
/// # Safety
/// `h` is NULL or a live handle.
#[no_mangle]
pub unsafe extern "C" fn pmx_rig_time(h: *const pmx_rig) -> f64 {
    // SAFETY: `h` is NULL or a live handle used by this thread only (caller).
    read(
        unsafe { h.as_ref() }.map(|h| &h.0),
        f64::NAN,
        ScenarioRig::time,
    )
}

/// Writes the true plant state `(x_S, v_S, p_l, p_r, s_l, s_r)` into `state` (`len` >= 6); the
/// statuses as `pmx_plant_state`.
///
/// # Safety
/// `h` is NULL or a live handle; `state` is NULL or `len` writable doubles.
#[no_mangle]
pub unsafe extern "C" fn pmx_rig_state(
    h: *const pmx_rig,
    state: *mut f64,
    len: usize,
) -> pmx_status {
    // SAFETY: `h` is NULL or a live handle used by this thread only (caller).
    let h = unsafe { h.as_ref() }.map(|h| &h.0);
    call_ref(h, |r| {
        // SAFETY: `state` is NULL or `len` writable doubles (caller).
        unsafe {
            write_array(
                &r.plant().state(),
                state,
                len,
                "state",
                "state: must not be NULL",
            )
        }
    })
}

/// Fills `*out` with the metrics so far (set `out->size` first; as `pmx_supervisor_status`). After the
/// scenario's `pmx_config_sample_count` samples they are `pm_axis.simulate`'s.
///
/// # Safety
/// `h` is NULL or a live handle; `out` is NULL or `out->size` writable bytes.
#[no_mangle]
pub unsafe extern "C" fn pmx_rig_metrics(h: *const pmx_rig, out: *mut pmx_metrics) -> pmx_status {
    // SAFETY: `h` is NULL or a live handle used by this thread only (caller).
    let h = unsafe { h.as_ref() }.map(|h| &h.0);
    call_ref(h, |r| {
        let m = r.metrics();
        let v = pmx_metrics {
            size: std::mem::size_of::<pmx_metrics>(),
            max_abs_ex_mm: m.max_abs_ex_mm,
            rms_ex_mm: m.rms_ex_mm,
            max_abs_ep_bar: m.max_abs_ep_bar,
            ss_abs_ex_mm: m.ss_abs_ex_mm,
            ss_abs_ep_bar: m.ss_abs_ep_bar,
            end_stop_hit: m.end_stop_hit,
            samples: r.sample() as u64,
        };
        // SAFETY: `out` is NULL or `out->size` writable bytes (caller).
        unsafe { crate::ffi::write_versioned(&v, out) }
    })
}

/// The message of the last failed call; as `pmx_controller_last_error`.
///
/// # Safety
/// `h` is NULL or a live handle; `buf` is NULL or `len` writable bytes.
#[no_mangle]
pub unsafe extern "C" fn pmx_rig_last_error(
    h: *const pmx_rig,
    buf: *mut c_char,
    len: usize,
) -> usize {
    // SAFETY: `h` is NULL or a live handle used by this thread only; `buf` as the caller guarantees.
    unsafe { last_error_of(h.as_ref().map(|h| &h.0), buf, len) }
}

/// Frees the rig; NULL does nothing.
///
/// # Safety
/// `h` is NULL or a handle not freed before and not in use.
#[no_mangle]
pub unsafe extern "C" fn pmx_rig_free(h: *mut pmx_rig) {
    // SAFETY: forwarded from the caller's guarantee.
    unsafe { free(h) }
}
