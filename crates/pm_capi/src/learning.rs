//! What online learning (`[controller.learning]`) does in a `pmx_controller` or `pmx_supervisor`: which
//! model is in use and why (`pm_axis.AxisController.learning()`, `Supervisor.status()["learning"]`), as
//! a versioned out-struct.

use crate::controller::pmx_controller;
use crate::ffi::{call_mut, call_ref, read_array, write_versioned};
use crate::pmx_status;
use crate::supervisor::pmx_supervisor;
use pm_core::cascade::AxisController;
use pm_core::scenario_file::{learned_members, toml_text, with_learned_model, ScenarioFile};
use pm_core::simulation::Learned;

/// What learning does (docs/learning.md). Versioned: set `size = sizeof(pmx_learning_report)` before the
/// call; fields past the size the caller knows are not written.
#[repr(C)]
#[derive(Debug, Clone, Copy)]
pub struct pmx_learning_report {
    /// Set by the caller to `sizeof(pmx_learning_report)`; on return the bytes filled.
    pub size: usize,
    /// True with `[controller.learning] enabled = true` (else every other field is -1 or 0).
    pub enabled: bool,
    /// The model in use: 0 the prior (the configured model), 1 the last good learned model, 2 the
    /// current estimate; -1 without learning.
    pub in_use: i32,
    /// What learning does: 0 learning, 1 held (the supervisor's level 2 or above), 2 reverted; -1
    /// without learning.
    pub state: i32,
    /// Why the model was last reverted: 0 its prediction residual, 1 the tracking error, 2 the
    /// supervisor, 3 reset_fault; -1 never.
    pub reason: i32,
    /// Reverts so far.
    pub reverts: u32,
    /// The pressure sensors' offset difference in use, b_l - b_r, Pa (the controller uses p_l - b/2
    /// and p_r + b/2).
    pub pressure_offset: f64,
    /// Updates taken, refused (unusable or non-finite), refused as outliers.
    pub updates: u64,
    /// See `updates`.
    pub rejected: u64,
    /// See `updates`.
    pub outliers: u64,
}

pub(crate) fn report_of(c: &AxisController) -> pmx_learning_report {
    let mut r = pmx_learning_report {
        size: std::mem::size_of::<pmx_learning_report>(),
        enabled: false,
        in_use: -1,
        state: -1,
        reason: -1,
        reverts: 0,
        pressure_offset: 0.0,
        updates: 0,
        rejected: 0,
        outliers: 0,
    };
    if let Some(est) = c.learning() {
        // What the recording keeps (`OnlineEstimator::sample`), and the counts.
        let st = est.sample();
        let counts = est.counts();
        r.enabled = true;
        r.in_use = st.in_use.map_or(-1, |u| i32::from(u.code()));
        r.state = st.state.map_or(-1, |u| i32::from(u.code()));
        r.reason = st.reason.map_or(-1, |x| i32::from(x.code()) - 1);
        r.reverts = st.reverts;
        r.pressure_offset = st.pressure_offset;
        r.updates = counts.updates;
        r.rejected = counts.rejected;
        r.outliers = counts.outliers;
    }
    r
}

/// Fills `*out` with what learning does in the controller (see `pmx_learning_report`: set `out->size`
/// first). Read-only; allocates nothing.
///
/// Returns `PMX_OK`; `PMX_NULL_ARGUMENT`; `PMX_INVALID_INPUT` (`out->size` smaller than the `size`
/// field itself); `PMX_INTERNAL`.
///
/// # Safety
/// `h` is NULL or a live handle; `out` is NULL or `out->size` writable bytes.
#[no_mangle]
pub unsafe extern "C" fn pmx_controller_learning(
    h: *const pmx_controller,
    out: *mut pmx_learning_report,
) -> pmx_status {
    // SAFETY: `h` is NULL or a live handle used by this thread only (caller).
    let h = unsafe { h.as_ref() }.map(|h| &h.0);
    call_ref(h, |c| {
        // SAFETY: `out` is NULL or `out->size` writable bytes (caller).
        unsafe { write_versioned(&report_of(c), out) }
    })
}

/// [`pmx_controller_learning`] of the supervisor's cascade.
///
/// # Safety
/// `h` is NULL or a live handle; `out` is NULL or `out->size` writable bytes.
#[no_mangle]
pub unsafe extern "C" fn pmx_supervisor_learning(
    h: *const pmx_supervisor,
    out: *mut pmx_learning_report,
) -> pmx_status {
    // SAFETY: `h` is NULL or a live handle used by this thread only (caller).
    let h = unsafe { h.as_ref() }.map(|h| &h.0);
    call_ref(h, |s| {
        // SAFETY: `out` is NULL or `out->size` writable bytes (caller).
        unsafe { write_versioned(&report_of(s.controller()), out) }
    })
}

/// The start-up calibration of the pressure sensors: with both muscles vented at the ambient pressure
/// `ambient` (Pa) they read `vented[0..2]` = `(p_l, p_r)` (Pa); their offsets are taken off every later
/// reading (docs/learning.md). Call it before `pmx_controller_reset`. Allocates nothing.
///
/// Returns `PMX_OK`; `PMX_NULL_ARGUMENT`; `PMX_INVALID_INPUT` (a reading not finite, or more than 1
/// bar off the ambient pressure; nothing changes); `PMX_INTERNAL`.
///
/// # Safety
/// `h` is NULL or a live handle; `vented` is NULL or 2 readable doubles.
#[no_mangle]
pub unsafe extern "C" fn pmx_controller_calibrate_pressures(
    h: *mut pmx_controller,
    vented: *const f64,
    ambient: f64,
) -> pmx_status {
    // SAFETY: `h` is NULL or a live handle used by this thread only (caller).
    let h = unsafe { h.as_mut() }.map(|h| &mut h.0);
    call_mut(h, |c| {
        // SAFETY: `vented` is NULL or 2 readable doubles (caller).
        let v: [f64; 2] = unsafe { read_array(vented, "vented: must not be NULL") }?;
        Ok(c.calibrate_pressure_offsets(v, ambient)?)
    })
}

/// The learned model of `ctrl` as the self-contained scenario TOML of `file` (the text
/// `pm-axis simulate --save-model` writes, without its comment header), or `PMX_INVALID_INPUT` without
/// learning.
pub(crate) fn learned_toml(
    file: &ScenarioFile,
    ctrl: &AxisController,
) -> Result<String, crate::ffi::Failure> {
    let Some(l) = Learned::of(ctrl) else {
        return Err(crate::ffi::Failure(
            crate::ffi::PMX_INVALID_INPUT,
            crate::ffi::LastError::Static(
                "learned model: the controller does not learn (set [controller.learning] enabled = true)",
            ),
        ));
    };
    let members = learned_members(&l.model, l.friction.as_ref(), l.hysteresis.as_ref());
    Ok(toml_text(&with_learned_model(&file.tree, &members)))
}
