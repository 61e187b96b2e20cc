//! The 75 functions of the standard's `fmi3Functions.h`, exported under their own names (an FMU's
//! shared library). The co-simulation ones run the instance (`instance`); the others (model exchange,
//! scheduled execution, clocks, event mode, derivatives, dependencies, the variable types these FMUs have
//! none of) answer `fmi3Error` with a log message. No panic crosses the ABI (each entry catches it:
//! `fmi3Fatal`, logged); a NULL instance is `fmi3Error` (with the message on stderr, there being no
//! logger to give it to); `fmi3DoStep` allocates nothing.

use crate::fmi3::*;
use crate::instance::{Failed, Instance, Res, Snapshot};
use crate::variables::Kind;
use std::ffi::{c_char, c_void, CStr, CString};
use std::fmt::Write;
use std::panic::{catch_unwind, AssertUnwindSafe};

/// An instance as the importer holds it: the logger beside the safe [`Instance`].
pub struct Handle {
    magic: u64,
    inst: Instance,
    env: fmi3InstanceEnvironment,
    logger: fmi3LogMessageCallback,
}

const HANDLE_MAGIC: u64 = 0x504d_5846_4d55_4931; // "PMXFMUI1"

const CAT_ERROR: &CStr = c"logStatusError";
const CAT_EVENTS: &CStr = c"logEvents";

impl Handle {
    /// Sends the instance's message to the logger with `status`.
    fn log(&self, status: fmi3Status, category: &CStr) {
        if let Some(f) = self.logger {
            // SAFETY: the importer's callback, with its environment, a category and a message that
            // outlive the call.
            unsafe {
                f(
                    self.env,
                    status,
                    category.as_ptr(),
                    self.inst.msg.as_cstr().as_ptr(),
                )
            };
        }
    }

    /// Logs an event (with debug logging on).
    fn event(&mut self, args: std::fmt::Arguments<'_>) {
        if self.inst.logging_on && self.logger.is_some() {
            self.inst.msg.clear();
            let _ = self.inst.msg.write_fmt(args);
            self.log(FMI3_OK, CAT_EVENTS);
        }
    }
}

/// Writes a message about a call without an instance to stderr (there is no logger to send it to).
fn no_instance(function: &str) -> fmi3Status {
    eprintln!("pm_axis_fmu: {function}: instance is NULL");
    FMI3_ERROR
}

/// The handle behind `instance`, or None for NULL or a pointer that is not one of ours.
///
/// # Safety
/// `instance` is NULL or a pointer from `fmi3InstantiateCoSimulation` not freed.
unsafe fn handle<'a>(instance: fmi3Instance) -> Option<&'a mut Handle> {
    // SAFETY: NULL or a live `Handle` (caller).
    let h = unsafe { instance.cast::<Handle>().as_mut() }?;
    (h.magic == HANDLE_MAGIC).then_some(h)
}

/// Runs `f` on the instance behind `instance`: a NULL instance is `fmi3Error` (stderr), a failure is
/// `fmi3Error` with its message logged, a panic is `fmi3Fatal` (logged).
///
/// # Safety
/// `instance` is NULL or a live instance, used by one thread at a time.
unsafe fn with(
    instance: fmi3Instance,
    function: &str,
    f: impl FnOnce(&mut Handle) -> Res,
) -> fmi3Status {
    // SAFETY: forwarded from the caller's guarantee.
    let Some(h) = (unsafe { handle(instance) }) else {
        return no_instance(function);
    };
    match catch_unwind(AssertUnwindSafe(|| f(h))) {
        Ok(Ok(())) => FMI3_OK,
        Ok(Err(Failed)) => {
            h.log(FMI3_ERROR, CAT_ERROR);
            FMI3_ERROR
        }
        Err(_) => {
            h.inst.state.failed = true;
            h.inst.msg.clear();
            let _ = write!(
                h.inst.msg,
                "{function}: internal error (a bug in pm-axis's FMU; free the instance)"
            );
            h.log(FMI3_FATAL, CAT_ERROR);
            FMI3_FATAL
        }
    }
}

/// A refused call of a function these FMUs do not support.
///
/// # Safety
/// As [`with`].
unsafe fn unsupported(instance: fmi3Instance, function: &'static str) -> fmi3Status {
    // SAFETY: forwarded from the caller's guarantee.
    unsafe {
        with(instance, function, |h| {
            Err(h.inst.fail(format_args!(
                "{function}: not supported by the pm-axis {} FMU (FMI 3.0 co-simulation without event mode, clocks, derivatives or dependencies)",
                h.inst.kind.name()
            )))
        })
    }
}

/// The slice of `n` values at `p` (an empty slice for `n == 0`), or a failure naming `what`.
///
/// # Safety
/// `p` is NULL or points to `n` readable values.
unsafe fn slice<'a, T>(h: &mut Handle, p: *const T, n: usize, what: &str) -> Res<&'a [T]> {
    if n == 0 {
        return Ok(&[]);
    }
    if p.is_null() {
        return Err(h.inst.fail(format_args!("{what}: must not be NULL")));
    }
    // SAFETY: not NULL, `n` readable values (caller).
    Ok(unsafe { std::slice::from_raw_parts(p, n) })
}

/// The mutable slice of `n` values at `p`.
///
/// # Safety
/// `p` is NULL or points to `n` writable values.
unsafe fn slice_mut<'a, T>(h: &mut Handle, p: *mut T, n: usize, what: &str) -> Res<&'a mut [T]> {
    if n == 0 {
        return Ok(&mut []);
    }
    if p.is_null() {
        return Err(h.inst.fail(format_args!("{what}: must not be NULL")));
    }
    // SAFETY: not NULL, `n` writable values (caller).
    Ok(unsafe { std::slice::from_raw_parts_mut(p, n) })
}

fn scalars(h: &mut Handle, function: &str, nvr: usize, nv: usize) -> Res {
    if nvr != nv {
        return Err(h.inst.fail(format_args!(
            "{function}: nValues ({nv}) must equal nValueReferences ({nvr}) (every variable is a scalar)"
        )));
    }
    Ok(())
}

/// The text of a C string argument (NULL: None).
///
/// # Safety
/// `s` is NULL or NUL-terminated.
unsafe fn text<'a>(s: fmi3String) -> Option<&'a CStr> {
    // SAFETY: NUL-terminated (caller).
    (!s.is_null()).then(|| unsafe { CStr::from_ptr(s) })
}

mod lifecycle;
mod state;
mod values;
pub use lifecycle::*;
pub use state::*;
pub use values::*;

// ---------------------------------------------------------------------------------------------------
// Inquire version and set debug logging

/// `fmi3GetVersion`: "3.0".
#[no_mangle]
pub extern "C" fn fmi3GetVersion() -> *const c_char {
    FMI3_VERSION.as_ptr()
}

/// `fmi3SetDebugLogging`: events are logged with `loggingOn`; errors always are. Categories:
/// `logStatusError`, `logEvents` (0 categories: all).
///
/// # Safety
/// `instance` is NULL or live; `categories` is NULL or `nCategories` C strings.
#[no_mangle]
pub unsafe extern "C" fn fmi3SetDebugLogging(
    instance: fmi3Instance,
    logging_on: fmi3Boolean,
    n_categories: usize,
    categories: *const fmi3String,
) -> fmi3Status {
    // SAFETY: the caller's guarantees.
    unsafe {
        with(instance, "fmi3SetDebugLogging", |h| {
            let cats = slice(
                h,
                categories,
                n_categories,
                "fmi3SetDebugLogging: categories",
            )?;
            for c in cats {
                let known = text(*c).is_some_and(|c| c == CAT_ERROR || c == CAT_EVENTS);
                if !known {
                    let name = text(*c).map_or("NULL".into(), |c| c.to_string_lossy());
                    return Err(h.inst.fail(format_args!(
                        "fmi3SetDebugLogging: unknown category {name:?} (known: logStatusError, logEvents)"
                    )));
                }
            }
            h.inst.logging_on = logging_on;
            Ok(())
        })
    }
}

// ---------------------------------------------------------------------------------------------------
// Not fmi3: the model description, for pm_axis.fmu (Python, through ctypes)

/// The model description of the `kind` FMU (`controller` or `rig`) for the scenario `toml` (`toml_len`
/// bytes of UTF-8, the exact text of the FMU's `resources/scenario.toml`): 0 and the XML in `buf`, or 1
/// and the error message in `buf` (NUL-terminated; truncated to `len` bytes). `*needed` is the length
/// of the whole text without the NUL: call again with a larger `buf` if it is `>= len`.
///
/// # Safety
/// `kind` is NULL or NUL-terminated; `toml` NULL or `toml_len` bytes; `buf` NULL or `len` writable
/// bytes; `needed` NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn pm_axis_fmu_model_description(
    kind: *const c_char,
    toml: *const c_char,
    toml_len: usize,
    buf: *mut c_char,
    len: usize,
    needed: *mut usize,
) -> i32 {
    let res = catch_unwind(AssertUnwindSafe(|| {
        // SAFETY: NULL or NUL-terminated (caller).
        let kind = unsafe { text(kind) }
            .and_then(|k| k.to_str().ok())
            .and_then(Kind::from_name)
            .ok_or_else(|| "kind: must be controller or rig".to_string())?;
        if toml.is_null() {
            return Err("toml: must not be NULL".to_string());
        }
        // SAFETY: `toml_len` readable bytes (caller).
        let bytes = unsafe { std::slice::from_raw_parts(toml.cast::<u8>(), toml_len) };
        let t = std::str::from_utf8(bytes).map_err(|_| "toml: not valid UTF-8".to_string())?;
        crate::describe::model_description(kind, t)
    }))
    .unwrap_or_else(|_| Err("internal error (a bug in pm-axis's FMU)".to_string()));
    let (code, s) = match res {
        Ok(s) => (0, s),
        Err(e) => (1, e),
    };
    if !needed.is_null() {
        // SAFETY: writable (caller).
        unsafe { *needed = s.len() };
    }
    if !buf.is_null() && len > 0 {
        let n = s.len().min(len - 1);
        // SAFETY: `len` writable bytes at `buf` (caller); `n + 1 <= len`.
        unsafe {
            std::ptr::copy_nonoverlapping(s.as_ptr(), buf.cast::<u8>(), n);
            *buf.add(n) = 0;
        }
    }
    code
}

/// The version of pm-axis this binary is of (NUL-terminated, static).
#[no_mangle]
pub extern "C" fn pm_axis_fmu_version() -> *const c_char {
    static V: &str = concat!(env!("CARGO_PKG_VERSION"), "\0");
    V.as_ptr().cast()
}
