//! `pmx_config`: a validated scenario (the same TOML and built-ins as `pm-axis`), from which the
//! controller, supervisor, plant and rig handles are made.

use crate::ffi::{catch_or, construct, free, null, Failure, LastError, PMX_INVALID_INPUT};
use crate::pmx_status;
use std::ffi::{c_char, CStr};

use pm_core::scenario_file;

/// A validated scenario: the plant, sensors, controller, supervisor, faults, duration and trajectory.
/// Opaque; made by `pmx_config_from_toml` or `pmx_config_builtin`, freed by `pmx_config_free`.
pub struct pmx_config {
    pub(crate) file: scenario_file::ScenarioFile,
}

fn config_error(e: scenario_file::ConfigError) -> Failure {
    Failure(PMX_INVALID_INPUT, LastError::Text(e.to_string()))
}

/// Reads a scenario from its TOML text (`toml`, `len` bytes, UTF-8, need not be NUL-terminated; the
/// same keys, `base`, built-ins and checks as `pm-axis simulate FILE`). Text has no folder of its own: a
/// `base` that names a file (not a built-in) is read relative to the process's working directory; give
/// it as an absolute path, or use a self-contained file (`pm-axis simulate --save-model` writes one).
///
/// On success `*out` is a new handle (free it with `pmx_config_free`) and `err` holds "". On failure
/// `*out` is NULL and `err` holds Python's message, e.g. `plant.valve.time_constant: must be within
/// [0, 1], got -0.001` (NUL-terminated, truncated to `err_len` bytes). `err` may be NULL (`err_len` is
/// then ignored).
///
/// Returns `PMX_OK`; `PMX_INVALID_INPUT` (malformed TOML, an unknown key or built-in, a value out of its
/// range, text not UTF-8); `PMX_NULL_ARGUMENT` (`toml` or `out` NULL); `PMX_INTERNAL`.
///
/// # Safety
/// `toml` is NULL or `len` readable bytes; `out` is NULL or writable; `err` is NULL or `err_len`
/// writable bytes.
#[no_mangle]
pub unsafe extern "C" fn pmx_config_from_toml(
    toml: *const c_char,
    len: usize,
    out: *mut *mut pmx_config,
    err: *mut c_char,
    err_len: usize,
) -> pmx_status {
    let make = || {
        if toml.is_null() {
            return Err(null("toml: must not be NULL"));
        }
        // SAFETY: `toml` is not NULL and has `len` readable bytes (caller).
        let bytes = unsafe { std::slice::from_raw_parts(toml.cast::<u8>(), len) };
        let text = std::str::from_utf8(bytes).map_err(|_| {
            Failure(
                PMX_INVALID_INPUT,
                LastError::Static("toml: not valid UTF-8"),
            )
        })?;
        let file = scenario_file::ScenarioFile::from_toml(text).map_err(config_error)?;
        Ok(pmx_config { file })
    };
    // SAFETY: forwarded from the caller's guarantees.
    unsafe { construct(out, err, err_len, make) }
}

/// A built-in scenario by name (NUL-terminated): `nominal`, `rig`, `rig_no_observer`, `rig_hard`,
/// `rig_hard_no_observer` (as `pm-axis simulate --help` lists them).
///
/// `*out`, `err` and the statuses as `pmx_config_from_toml`; an unknown name is `PMX_INVALID_INPUT`.
///
/// # Safety
/// `name` is NULL or a NUL-terminated string; `out` is NULL or writable; `err` is NULL or `err_len`
/// writable bytes.
#[no_mangle]
pub unsafe extern "C" fn pmx_config_builtin(
    name: *const c_char,
    out: *mut *mut pmx_config,
    err: *mut c_char,
    err_len: usize,
) -> pmx_status {
    let make = || {
        if name.is_null() {
            return Err(null("name: must not be NULL"));
        }
        // SAFETY: `name` is not NULL and NUL-terminated (caller).
        let name = unsafe { CStr::from_ptr(name) };
        let name = name.to_str().map_err(|_| {
            Failure(
                PMX_INVALID_INPUT,
                LastError::Static("name: not valid UTF-8"),
            )
        })?;
        let file = scenario_file::ScenarioFile::builtin(name).map_err(config_error)?;
        Ok(pmx_config { file })
    };
    // SAFETY: forwarded from the caller's guarantees.
    unsafe { construct(out, err, err_len, make) }
}

/// Reads a field of a config, or `fallback` for NULL.
///
/// # Safety
/// `c` is NULL or a live `pmx_config`.
unsafe fn with_config<R>(c: *const pmx_config, fallback: R, f: impl FnOnce(&pmx_config) -> R) -> R {
    // SAFETY: `c` is NULL or a live handle (caller); only read.
    match unsafe { c.as_ref() } {
        Some(c) => catch_or(fallback, || f(c)),
        None => fallback,
    }
}

/// The inner sample time Dt of the scenario's controller, s (the `dt` of every `*_step` loop; 1e-3 by
/// default); NaN for NULL.
///
/// # Safety
/// `c` is NULL or a live `pmx_config`.
#[no_mangle]
pub unsafe extern "C" fn pmx_config_inner_sample_time(c: *const pmx_config) -> f64 {
    // SAFETY: forwarded from the caller's guarantee.
    unsafe { with_config(c, f64::NAN, |c| c.file.sim.controller.inner_sample_time) }
}

/// The scenario's `duration`, s (29.4 s for the `paper` trajectory); NaN for NULL.
///
/// # Safety
/// `c` is NULL or a live `pmx_config`.
#[no_mangle]
pub unsafe extern "C" fn pmx_config_duration(c: *const pmx_config) -> f64 {
    // SAFETY: forwarded from the caller's guarantee.
    unsafe { with_config(c, f64::NAN, |c| c.file.sim.duration) }
}

/// The number of inner samples of the scenario's run (`duration / inner_sample_time`, as `pm-axis
/// simulate` runs it); 0 for NULL.
///
/// # Safety
/// `c` is NULL or a live `pmx_config`.
#[no_mangle]
pub unsafe extern "C" fn pmx_config_sample_count(c: *const pmx_config) -> usize {
    // SAFETY: forwarded from the caller's guarantee.
    unsafe { with_config(c, 0, |c| c.file.sim.samples().map_or(0, |(n, _)| n)) }
}

/// The scenario's name, NUL-terminated into `buf` (`len` bytes, truncated to fit); returns its length
/// without the NUL (0 for a NULL `c`). `buf` may be NULL to ask for the length.
///
/// # Safety
/// `c` is NULL or a live `pmx_config`; `buf` is NULL or `len` writable bytes.
#[no_mangle]
pub unsafe extern "C" fn pmx_config_name(
    c: *const pmx_config,
    buf: *mut c_char,
    len: usize,
) -> usize {
    // SAFETY: forwarded from the caller's guarantees.
    unsafe { with_config(c, 0, |c| crate::ffi::write_text(&c.file.name, buf, len)) }
}

/// Frees a config; NULL does nothing. Handles made from it stay valid (they hold copies).
///
/// # Safety
/// `c` is NULL or a `pmx_config` not freed before.
#[no_mangle]
pub unsafe extern "C" fn pmx_config_free(c: *mut pmx_config) {
    // SAFETY: forwarded from the caller's guarantee.
    unsafe { free(c) }
}
