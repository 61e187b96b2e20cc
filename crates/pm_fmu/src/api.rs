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
// Creation and destruction

/// `fmi3InstantiateModelExchange`: not supported (NULL, logged).
///
/// # Safety
/// The strings are NULL or NUL-terminated; `log_message` is NULL or a callback.
#[no_mangle]
pub unsafe extern "C" fn fmi3InstantiateModelExchange(
    instance_name: fmi3String,
    _instantiation_token: fmi3String,
    _resource_path: fmi3String,
    _visible: fmi3Boolean,
    _logging_on: fmi3Boolean,
    instance_environment: fmi3InstanceEnvironment,
    log_message: fmi3LogMessageCallback,
) -> fmi3Instance {
    let _ = instance_name;
    refuse_instantiation(
        instance_environment,
        log_message,
        c"fmi3InstantiateModelExchange: the pm-axis FMUs are co-simulation FMUs only",
    );
    std::ptr::null_mut()
}

/// `fmi3InstantiateScheduledExecution`: not supported (NULL, logged).
///
/// # Safety
/// As `fmi3InstantiateModelExchange`.
#[no_mangle]
pub unsafe extern "C" fn fmi3InstantiateScheduledExecution(
    _instance_name: fmi3String,
    _instantiation_token: fmi3String,
    _resource_path: fmi3String,
    _visible: fmi3Boolean,
    _logging_on: fmi3Boolean,
    instance_environment: fmi3InstanceEnvironment,
    log_message: fmi3LogMessageCallback,
    _clock_update: fmi3ClockUpdateCallback,
    _lock_preemption: fmi3LockPreemptionCallback,
    _unlock_preemption: fmi3UnlockPreemptionCallback,
) -> fmi3Instance {
    refuse_instantiation(
        instance_environment,
        log_message,
        c"fmi3InstantiateScheduledExecution: the pm-axis FMUs are co-simulation FMUs only",
    );
    std::ptr::null_mut()
}

fn refuse_instantiation(env: fmi3InstanceEnvironment, log: fmi3LogMessageCallback, msg: &CStr) {
    match log {
        // SAFETY: the importer's callback with its environment; the strings outlive the call.
        Some(f) => unsafe { f(env, FMI3_ERROR, CAT_ERROR.as_ptr(), msg.as_ptr()) },
        None => eprintln!("pm_axis_fmu: {}", msg.to_string_lossy()),
    }
}

/// The kind and scenario of the FMU whose resources are at `resource_path`.
fn read_resources(resource_path: Option<&CStr>) -> Result<(Kind, CString), String> {
    let Some(dir) = resource_path else {
        return Err("resourcePath: must not be NULL (the FMU's scenario is in resources/)".into());
    };
    let dir = dir
        .to_str()
        .map_err(|_| "resourcePath: not valid UTF-8".to_string())?;
    // FMI 3.0 gives a path; some importers still give FMI 2.0's file URI.
    let dir = dir.strip_prefix("file://").unwrap_or(dir);
    let path = std::path::Path::new(dir);
    let read = |name: &str| {
        std::fs::read(path.join(name)).map_err(|e| {
            format!(
                "resourcePath: cannot read {}: {e}",
                path.join(name).display()
            )
        })
    };
    let kind_text = read("kind")?;
    let kind_name = String::from_utf8_lossy(&kind_text);
    let kind = Kind::from_name(kind_name.trim()).ok_or_else(|| {
        format!(
            "resources/kind: {:?} is not controller or rig",
            kind_name.trim()
        )
    })?;
    let scenario = CString::new(read("scenario.toml")?)
        .map_err(|_| "resources/scenario.toml: contains a NUL byte".to_string())?;
    Ok((kind, scenario))
}

/// `fmi3InstantiateCoSimulation`: a new instance of the FMU whose resources are at `resourcePath`
/// (its kind and scenario), or NULL with the reason logged (a wrong `instantiationToken`, unreadable
/// resources, a scenario the core refuses). Event mode and early return are not used.
///
/// # Safety
/// The strings are NULL or NUL-terminated; `log_message` is NULL or a callback; the arrays as the
/// standard says.
#[no_mangle]
pub unsafe extern "C" fn fmi3InstantiateCoSimulation(
    instance_name: fmi3String,
    instantiation_token: fmi3String,
    resource_path: fmi3String,
    _visible: fmi3Boolean,
    logging_on: fmi3Boolean,
    _event_mode_used: fmi3Boolean,
    _early_return_allowed: fmi3Boolean,
    _required_intermediate_variables: *const fmi3ValueReference,
    _n_required_intermediate_variables: usize,
    instance_environment: fmi3InstanceEnvironment,
    log_message: fmi3LogMessageCallback,
    _intermediate_update: fmi3IntermediateUpdateCallback,
) -> fmi3Instance {
    let made = catch_unwind(AssertUnwindSafe(|| {
        // SAFETY: NULL or NUL-terminated (caller).
        let (name, token, res) = unsafe {
            (
                text(instance_name),
                text(instantiation_token),
                text(resource_path),
            )
        };
        let name = name.map_or_else(|| c"".to_owned(), CStr::to_owned);
        let token = token.map(CStr::to_string_lossy).unwrap_or_default();
        let (kind, scenario) = read_resources(res)?;
        Instance::new(kind, name, scenario, &token, logging_on)
    }));
    let made = match made {
        Ok(r) => r,
        Err(_) => Err("internal error (a bug in pm-axis's FMU)".to_string()),
    };
    match made {
        Ok(inst) => {
            let mut h = Box::new(Handle {
                magic: HANDLE_MAGIC,
                inst,
                env: instance_environment,
                logger: log_message,
            });
            let kind = h.inst.kind.name();
            h.event(format_args!(
                "fmi3InstantiateCoSimulation: the pm-axis {kind} FMU"
            ));
            Box::into_raw(h).cast::<c_void>()
        }
        Err(e) => {
            let msg = CString::new(format!("fmi3InstantiateCoSimulation: {e}"))
                .unwrap_or_else(|_| c"fmi3InstantiateCoSimulation: failed".to_owned());
            refuse_instantiation(instance_environment, log_message, &msg);
            std::ptr::null_mut()
        }
    }
}

/// `fmi3FreeInstance`: frees the instance; NULL does nothing.
///
/// # Safety
/// `instance` is NULL or a live instance not used afterwards.
#[no_mangle]
pub unsafe extern "C" fn fmi3FreeInstance(instance: fmi3Instance) {
    // SAFETY: NULL or a live instance (caller).
    if unsafe { handle(instance) }.is_some() {
        // SAFETY: from `Box::into_raw` in `fmi3InstantiateCoSimulation`, freed once (caller). The
        // magic is cleared first so that a use after free is more likely caught than not.
        let _ = catch_unwind(AssertUnwindSafe(|| unsafe {
            let mut b = Box::from_raw(instance.cast::<Handle>());
            b.magic = 0;
            drop(b);
        }));
    }
}

// ---------------------------------------------------------------------------------------------------
// Enter and exit initialization mode, terminate and reset

/// `fmi3EnterInitializationMode`: builds the model of the scenario (the String parameter `scenario`),
/// its outputs of sample 0 computed.
///
/// # Safety
/// `instance` is NULL or live.
#[no_mangle]
pub unsafe extern "C" fn fmi3EnterInitializationMode(
    instance: fmi3Instance,
    _tolerance_defined: fmi3Boolean,
    _tolerance: fmi3Float64,
    start_time: fmi3Float64,
    stop_time_defined: fmi3Boolean,
    stop_time: fmi3Float64,
) -> fmi3Status {
    // SAFETY: the caller's guarantee.
    unsafe {
        with(instance, "fmi3EnterInitializationMode", |h| {
            h.inst
                .enter_initialization(start_time, stop_time_defined.then_some(stop_time))?;
            h.event(format_args!(
                "fmi3EnterInitializationMode: the model of the scenario is built"
            ));
            Ok(())
        })
    }
}

/// `fmi3ExitInitializationMode`.
///
/// # Safety
/// `instance` is NULL or live.
#[no_mangle]
pub unsafe extern "C" fn fmi3ExitInitializationMode(instance: fmi3Instance) -> fmi3Status {
    // SAFETY: the caller's guarantee.
    unsafe {
        with(instance, "fmi3ExitInitializationMode", |h| {
            h.inst.exit_initialization()
        })
    }
}

/// `fmi3EnterEventMode`: not supported.
///
/// # Safety
/// `instance` is NULL or live.
#[no_mangle]
pub unsafe extern "C" fn fmi3EnterEventMode(instance: fmi3Instance) -> fmi3Status {
    // SAFETY: the caller's guarantee.
    unsafe { unsupported(instance, "fmi3EnterEventMode") }
}

/// `fmi3Terminate`.
///
/// # Safety
/// `instance` is NULL or live.
#[no_mangle]
pub unsafe extern "C" fn fmi3Terminate(instance: fmi3Instance) -> fmi3Status {
    // SAFETY: the caller's guarantee.
    unsafe { with(instance, "fmi3Terminate", |h| h.inst.terminate()) }
}

/// `fmi3Reset`: back to the state after instantiation (the scenario of the resources).
///
/// # Safety
/// `instance` is NULL or live.
#[no_mangle]
pub unsafe extern "C" fn fmi3Reset(instance: fmi3Instance) -> fmi3Status {
    // SAFETY: the caller's guarantee.
    unsafe { with(instance, "fmi3Reset", |h| h.inst.reset()) }
}

// ---------------------------------------------------------------------------------------------------
// Getting and setting variable values

/// `fmi3GetFloat64`: `time` (0), the inputs as set and the outputs of the last communication point.
///
/// # Safety
/// `instance` is NULL or live; the arrays NULL or of their lengths.
#[no_mangle]
pub unsafe extern "C" fn fmi3GetFloat64(
    instance: fmi3Instance,
    value_references: *const fmi3ValueReference,
    n_value_references: usize,
    values: *mut fmi3Float64,
    n_values: usize,
) -> fmi3Status {
    const F: &str = "fmi3GetFloat64";
    // SAFETY: the caller's guarantees.
    unsafe {
        with(instance, F, |h| {
            scalars(h, F, n_value_references, n_values)?;
            let vrs = slice(
                h,
                value_references,
                n_value_references,
                "fmi3GetFloat64: valueReferences",
            )?;
            let out = slice_mut(h, values, n_values, "fmi3GetFloat64: values")?;
            for (o, vr) in out.iter_mut().zip(vrs) {
                *o = h.inst.get_float64(*vr)?;
            }
            Ok(())
        })
    }
}

/// `fmi3SetFloat64`: the inputs (all or nothing: a wrong value reference changes none).
///
/// # Safety
/// `instance` is NULL or live; the arrays NULL or of their lengths.
#[no_mangle]
pub unsafe extern "C" fn fmi3SetFloat64(
    instance: fmi3Instance,
    value_references: *const fmi3ValueReference,
    n_value_references: usize,
    values: *const fmi3Float64,
    n_values: usize,
) -> fmi3Status {
    const F: &str = "fmi3SetFloat64";
    // SAFETY: the caller's guarantees.
    unsafe {
        with(instance, F, |h| {
            scalars(h, F, n_value_references, n_values)?;
            let vrs = slice(
                h,
                value_references,
                n_value_references,
                "fmi3SetFloat64: valueReferences",
            )?;
            let vals = slice(h, values, n_values, "fmi3SetFloat64: values")?;
            let saved = h.inst.state.values;
            for (vr, v) in vrs.iter().zip(vals) {
                if let Err(e) = h.inst.set_float64(*vr, *v) {
                    h.inst.state.values = saved;
                    return Err(e);
                }
            }
            Ok(())
        })
    }
}

/// `fmi3GetString`: the scenario (valid until the next call on the instance).
///
/// # Safety
/// `instance` is NULL or live; the arrays NULL or of their lengths.
#[no_mangle]
pub unsafe extern "C" fn fmi3GetString(
    instance: fmi3Instance,
    value_references: *const fmi3ValueReference,
    n_value_references: usize,
    values: *mut fmi3String,
    n_values: usize,
) -> fmi3Status {
    const F: &str = "fmi3GetString";
    // SAFETY: the caller's guarantees.
    unsafe {
        with(instance, F, |h| {
            scalars(h, F, n_value_references, n_values)?;
            let vrs = slice(
                h,
                value_references,
                n_value_references,
                "fmi3GetString: valueReferences",
            )?;
            let out = slice_mut(h, values, n_values, "fmi3GetString: values")?;
            for (o, vr) in out.iter_mut().zip(vrs) {
                *o = h.inst.get_string(*vr)?;
            }
            Ok(())
        })
    }
}

/// `fmi3SetString`: the scenario (a fixed parameter: before `fmi3EnterInitializationMode`).
///
/// # Safety
/// `instance` is NULL or live; the arrays NULL or of their lengths, the strings NUL-terminated.
#[no_mangle]
pub unsafe extern "C" fn fmi3SetString(
    instance: fmi3Instance,
    value_references: *const fmi3ValueReference,
    n_value_references: usize,
    values: *const fmi3String,
    n_values: usize,
) -> fmi3Status {
    const F: &str = "fmi3SetString";
    // SAFETY: the caller's guarantees.
    unsafe {
        with(instance, F, |h| {
            scalars(h, F, n_value_references, n_values)?;
            let vrs = slice(
                h,
                value_references,
                n_value_references,
                "fmi3SetString: valueReferences",
            )?;
            let vals = slice(h, values, n_values, "fmi3SetString: values")?;
            for (vr, v) in vrs.iter().zip(vals) {
                let Some(t) = text(*v) else {
                    return Err(h
                        .inst
                        .fail(format_args!("fmi3SetString: values: a NULL string")));
                };
                h.inst.set_string(*vr, t)?;
            }
            Ok(())
        })
    }
}

/// Getters and setters of the types these FMUs have no variable of: OK for no value reference, else
/// `fmi3Error` naming the first.
macro_rules! no_variables {
    ($($name:ident, $kind:literal, $ty:ty, $mutability:ident;)*) => {$(
        #[doc = concat!("`", stringify!($name), "`: the FMUs have no ", $kind, " variable (OK for no value reference, else fmi3Error).")]
        ///
        /// # Safety
        /// `instance` is NULL or live; the arrays NULL or of their lengths.
        #[no_mangle]
        pub unsafe extern "C" fn $name(
            instance: fmi3Instance,
            value_references: *const fmi3ValueReference,
            n_value_references: usize,
            _values: *$mutability $ty,
            _n_values: usize,
        ) -> fmi3Status {
            // SAFETY: the caller's guarantees.
            unsafe {
                with(instance, stringify!($name), |h| {
                    let vrs = slice(h, value_references, n_value_references, concat!(stringify!($name), ": valueReferences"))?;
                    match vrs.first() {
                        None => Ok(()),
                        Some(vr) => Err(h.inst.fail(format_args!(
                            "{}: no {} variable has value reference {vr} (the pm-axis FMUs have Float64 variables and the String scenario)",
                            stringify!($name), $kind
                        ))),
                    }
                })
            }
        }
    )*};
}

no_variables! {
    fmi3GetFloat32, "Float32", fmi3Float32, mut;
    fmi3GetInt8, "Int8", fmi3Int8, mut;
    fmi3GetUInt8, "UInt8", fmi3UInt8, mut;
    fmi3GetInt16, "Int16", fmi3Int16, mut;
    fmi3GetUInt16, "UInt16", fmi3UInt16, mut;
    fmi3GetInt32, "Int32", fmi3Int32, mut;
    fmi3GetUInt32, "UInt32", fmi3UInt32, mut;
    fmi3GetInt64, "Int64", fmi3Int64, mut;
    fmi3GetUInt64, "UInt64", fmi3UInt64, mut;
    fmi3GetBoolean, "Boolean", fmi3Boolean, mut;
    fmi3SetFloat32, "Float32", fmi3Float32, const;
    fmi3SetInt8, "Int8", fmi3Int8, const;
    fmi3SetUInt8, "UInt8", fmi3UInt8, const;
    fmi3SetInt16, "Int16", fmi3Int16, const;
    fmi3SetUInt16, "UInt16", fmi3UInt16, const;
    fmi3SetInt32, "Int32", fmi3Int32, const;
    fmi3SetUInt32, "UInt32", fmi3UInt32, const;
    fmi3SetInt64, "Int64", fmi3Int64, const;
    fmi3SetUInt64, "UInt64", fmi3UInt64, const;
    fmi3SetBoolean, "Boolean", fmi3Boolean, const;
}

/// `fmi3GetBinary`: the FMUs have no Binary variable (OK for no value reference, else fmi3Error).
///
/// # Safety
/// `instance` is NULL or live; the arrays NULL or of their lengths.
#[no_mangle]
pub unsafe extern "C" fn fmi3GetBinary(
    instance: fmi3Instance,
    value_references: *const fmi3ValueReference,
    n_value_references: usize,
    _value_sizes: *mut usize,
    _values: *mut fmi3Binary,
    _n_values: usize,
) -> fmi3Status {
    // SAFETY: the caller's guarantees.
    unsafe {
        no_variable(
            instance,
            "fmi3GetBinary",
            "Binary",
            value_references,
            n_value_references,
        )
    }
}

/// `fmi3SetBinary`: the FMUs have no Binary variable (OK for no value reference, else fmi3Error).
///
/// # Safety
/// `instance` is NULL or live; the arrays NULL or of their lengths.
#[no_mangle]
pub unsafe extern "C" fn fmi3SetBinary(
    instance: fmi3Instance,
    value_references: *const fmi3ValueReference,
    n_value_references: usize,
    _value_sizes: *const usize,
    _values: *const fmi3Binary,
    _n_values: usize,
) -> fmi3Status {
    // SAFETY: the caller's guarantees.
    unsafe {
        no_variable(
            instance,
            "fmi3SetBinary",
            "Binary",
            value_references,
            n_value_references,
        )
    }
}

/// `fmi3GetClock`: the FMUs have no clock (OK for no value reference, else fmi3Error).
///
/// # Safety
/// `instance` is NULL or live; the arrays NULL or of their lengths.
#[no_mangle]
pub unsafe extern "C" fn fmi3GetClock(
    instance: fmi3Instance,
    value_references: *const fmi3ValueReference,
    n_value_references: usize,
    _values: *mut fmi3Clock,
) -> fmi3Status {
    // SAFETY: the caller's guarantees.
    unsafe {
        no_variable(
            instance,
            "fmi3GetClock",
            "Clock",
            value_references,
            n_value_references,
        )
    }
}

/// `fmi3SetClock`: the FMUs have no clock (OK for no value reference, else fmi3Error).
///
/// # Safety
/// `instance` is NULL or live; the arrays NULL or of their lengths.
#[no_mangle]
pub unsafe extern "C" fn fmi3SetClock(
    instance: fmi3Instance,
    value_references: *const fmi3ValueReference,
    n_value_references: usize,
    _values: *const fmi3Clock,
) -> fmi3Status {
    // SAFETY: the caller's guarantees.
    unsafe {
        no_variable(
            instance,
            "fmi3SetClock",
            "Clock",
            value_references,
            n_value_references,
        )
    }
}

/// # Safety
/// `instance` is NULL or live; `vrs` NULL or `n` readable.
unsafe fn no_variable(
    instance: fmi3Instance,
    function: &'static str,
    kind: &'static str,
    vrs: *const fmi3ValueReference,
    n: usize,
) -> fmi3Status {
    // SAFETY: the caller's guarantees.
    unsafe {
        with(instance, function, |h| {
            let vrs = slice(h, vrs, n, function)?;
            match vrs.first() {
                None => Ok(()),
                Some(vr) => Err(h.inst.fail(format_args!(
                    "{function}: no {kind} variable has value reference {vr}"
                ))),
            }
        })
    }
}

/// The functions these FMUs do not support: `fmi3Error`, logged.
macro_rules! unsupported {
    ($($name:ident ( $($arg:ident : $ty:ty),* );)*) => {$(
        #[doc = concat!("`", stringify!($name), "`: not supported by these co-simulation FMUs (fmi3Error, logged).")]
        ///
        /// # Safety
        /// `instance` is NULL or live.
        #[no_mangle]
        pub unsafe extern "C" fn $name(instance: fmi3Instance, $($arg: $ty),*) -> fmi3Status {
            // SAFETY: the caller's guarantee.
            unsafe { unsupported(instance, stringify!($name)) }
        }
    )*};
}

unsupported! {
    fmi3GetNumberOfVariableDependencies(_vr: fmi3ValueReference, _n: *mut usize);
    fmi3GetVariableDependencies(_dependent: fmi3ValueReference, _ei_dependent: *mut usize, _independents: *mut fmi3ValueReference, _ei_independents: *mut usize, _kinds: *mut fmi3DependencyKind, _n: usize);
    fmi3GetDirectionalDerivative(_unknowns: *const fmi3ValueReference, _n_unknowns: usize, _knowns: *const fmi3ValueReference, _n_knowns: usize, _seed: *const fmi3Float64, _n_seed: usize, _sensitivity: *mut fmi3Float64, _n_sensitivity: usize);
    fmi3GetAdjointDerivative(_unknowns: *const fmi3ValueReference, _n_unknowns: usize, _knowns: *const fmi3ValueReference, _n_knowns: usize, _seed: *const fmi3Float64, _n_seed: usize, _sensitivity: *mut fmi3Float64, _n_sensitivity: usize);
    fmi3EnterConfigurationMode();
    fmi3ExitConfigurationMode();
    fmi3GetIntervalDecimal(_vrs: *const fmi3ValueReference, _n: usize, _intervals: *mut fmi3Float64, _qualifiers: *mut fmi3IntervalQualifier);
    fmi3GetIntervalFraction(_vrs: *const fmi3ValueReference, _n: usize, _counters: *mut fmi3UInt64, _resolutions: *mut fmi3UInt64, _qualifiers: *mut fmi3IntervalQualifier);
    fmi3GetShiftDecimal(_vrs: *const fmi3ValueReference, _n: usize, _shifts: *mut fmi3Float64);
    fmi3GetShiftFraction(_vrs: *const fmi3ValueReference, _n: usize, _counters: *mut fmi3UInt64, _resolutions: *mut fmi3UInt64);
    fmi3SetIntervalDecimal(_vrs: *const fmi3ValueReference, _n: usize, _intervals: *const fmi3Float64);
    fmi3SetIntervalFraction(_vrs: *const fmi3ValueReference, _n: usize, _counters: *const fmi3UInt64, _resolutions: *const fmi3UInt64);
    fmi3SetShiftDecimal(_vrs: *const fmi3ValueReference, _n: usize, _shifts: *const fmi3Float64);
    fmi3SetShiftFraction(_vrs: *const fmi3ValueReference, _n: usize, _counters: *const fmi3UInt64, _resolutions: *const fmi3UInt64);
    fmi3EvaluateDiscreteStates();
    fmi3UpdateDiscreteStates(_discrete_states_need_update: *mut fmi3Boolean, _terminate_simulation: *mut fmi3Boolean, _nominals_changed: *mut fmi3Boolean, _values_changed: *mut fmi3Boolean, _next_event_time_defined: *mut fmi3Boolean, _next_event_time: *mut fmi3Float64);
    fmi3EnterContinuousTimeMode();
    fmi3CompletedIntegratorStep(_no_set_fmu_state_prior: fmi3Boolean, _enter_event_mode: *mut fmi3Boolean, _terminate_simulation: *mut fmi3Boolean);
    fmi3SetTime(_time: fmi3Float64);
    fmi3SetContinuousStates(_states: *const fmi3Float64, _n: usize);
    fmi3GetContinuousStateDerivatives(_derivatives: *mut fmi3Float64, _n: usize);
    fmi3GetEventIndicators(_indicators: *mut fmi3Float64, _n: usize);
    fmi3GetContinuousStates(_states: *mut fmi3Float64, _n: usize);
    fmi3GetNominalsOfContinuousStates(_nominals: *mut fmi3Float64, _n: usize);
    fmi3GetNumberOfEventIndicators(_n: *mut usize);
    fmi3GetNumberOfContinuousStates(_n: *mut usize);
    fmi3EnterStepMode();
    fmi3GetOutputDerivatives(_vrs: *const fmi3ValueReference, _n_vrs: usize, _orders: *const fmi3Int32, _values: *mut fmi3Float64, _n_values: usize);
    fmi3ActivateModelPartition(_clock_reference: fmi3ValueReference, _activation_time: fmi3Float64);
}

// ---------------------------------------------------------------------------------------------------
// Getting and setting the FMU state

/// The saved state behind `s`, if it is one of ours.
///
/// # Safety
/// `s` is NULL or a state from `fmi3GetFMUState` / `fmi3DeserializeFMUState` not freed.
unsafe fn snapshot<'a>(s: fmi3FMUState) -> Option<&'a Snapshot> {
    // SAFETY: NULL or a live `Snapshot` (caller).
    unsafe { s.cast::<Snapshot>().as_ref() }
}

/// `fmi3GetFMUState`: a copy of the whole instance (`*FMUState` NULL: a new state; else the state given
/// is overwritten).
///
/// # Safety
/// `instance` is NULL or live; `fmu_state` is NULL or points to NULL or to a state of this instance.
#[no_mangle]
pub unsafe extern "C" fn fmi3GetFMUState(
    instance: fmi3Instance,
    fmu_state: *mut fmi3FMUState,
) -> fmi3Status {
    // SAFETY: the caller's guarantees.
    unsafe {
        with(instance, "fmi3GetFMUState", |h| {
            if fmu_state.is_null() {
                return Err(h
                    .inst
                    .fail(format_args!("fmi3GetFMUState: FMUState must not be NULL")));
            }
            let snap = h.inst.snapshot();
            let old = (*fmu_state).cast::<Snapshot>();
            if old.is_null() {
                *fmu_state = Box::into_raw(Box::new(snap)).cast::<c_void>();
            } else {
                *old = snap;
            }
            Ok(())
        })
    }
}

/// `fmi3SetFMUState`: the instance as it was when the state was saved.
///
/// # Safety
/// `instance` is NULL or live; `fmu_state` is NULL or a state of an instance of this FMU.
#[no_mangle]
pub unsafe extern "C" fn fmi3SetFMUState(
    instance: fmi3Instance,
    fmu_state: fmi3FMUState,
) -> fmi3Status {
    // SAFETY: the caller's guarantees.
    unsafe {
        with(instance, "fmi3SetFMUState", |h| {
            let Some(s) = snapshot(fmu_state) else {
                return Err(h
                    .inst
                    .fail(format_args!("fmi3SetFMUState: FMUState must not be NULL")));
            };
            h.inst.restore(s)?;
            let t = h.inst.time();
            h.event(format_args!("fmi3SetFMUState: restored at t = {t} s"));
            Ok(())
        })
    }
}

/// `fmi3FreeFMUState`: frees the state and sets `*FMUState` to NULL (NULL or `*FMUState` NULL: nothing).
///
/// # Safety
/// `instance` is NULL or live; `fmu_state` is NULL or points to NULL or to a state not freed.
#[no_mangle]
pub unsafe extern "C" fn fmi3FreeFMUState(
    instance: fmi3Instance,
    fmu_state: *mut fmi3FMUState,
) -> fmi3Status {
    // SAFETY: the caller's guarantees.
    unsafe {
        with(instance, "fmi3FreeFMUState", |_| {
            if !fmu_state.is_null() && !(*fmu_state).is_null() {
                drop(Box::from_raw((*fmu_state).cast::<Snapshot>()));
                *fmu_state = std::ptr::null_mut();
            }
            Ok(())
        })
    }
}

/// `fmi3SerializedFMUStateSize`.
///
/// # Safety
/// `instance` is NULL or live; `fmu_state` NULL or a state; `size` NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn fmi3SerializedFMUStateSize(
    instance: fmi3Instance,
    fmu_state: fmi3FMUState,
    size: *mut usize,
) -> fmi3Status {
    // SAFETY: the caller's guarantees.
    unsafe {
        with(instance, "fmi3SerializedFMUStateSize", |h| {
            let Some(s) = snapshot(fmu_state) else {
                return Err(h.inst.fail(format_args!(
                    "fmi3SerializedFMUStateSize: FMUState must not be NULL"
                )));
            };
            if size.is_null() {
                return Err(h.inst.fail(format_args!(
                    "fmi3SerializedFMUStateSize: size must not be NULL"
                )));
            }
            *size = h.inst.serialize(s)?.len();
            Ok(())
        })
    }
}

/// `fmi3SerializeFMUState`: the scenario, the inputs so far and the outputs (see `instance`).
///
/// # Safety
/// `instance` is NULL or live; `fmu_state` NULL or a state; `serialized_state` NULL or `size` bytes.
#[no_mangle]
pub unsafe extern "C" fn fmi3SerializeFMUState(
    instance: fmi3Instance,
    fmu_state: fmi3FMUState,
    serialized_state: *mut fmi3Byte,
    size: usize,
) -> fmi3Status {
    // SAFETY: the caller's guarantees.
    unsafe {
        with(instance, "fmi3SerializeFMUState", |h| {
            let Some(s) = snapshot(fmu_state) else {
                return Err(h.inst.fail(format_args!(
                    "fmi3SerializeFMUState: FMUState must not be NULL"
                )));
            };
            let bytes = h.inst.serialize(s)?;
            if bytes.len() != size {
                return Err(h.inst.fail(format_args!(
                    "fmi3SerializeFMUState: size is {size}, the state needs {} bytes (fmi3SerializedFMUStateSize)",
                    bytes.len()
                )));
            }
            let out = slice_mut(
                h,
                serialized_state,
                size,
                "fmi3SerializeFMUState: serializedState",
            )?;
            out.copy_from_slice(&bytes);
            Ok(())
        })
    }
}

/// `fmi3DeserializeFMUState`: a new state from the bytes (the model built again, the inputs replayed,
/// the outputs checked).
///
/// # Safety
/// `instance` is NULL or live; `serialized_state` NULL or `size` bytes; `fmu_state` NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn fmi3DeserializeFMUState(
    instance: fmi3Instance,
    serialized_state: *const fmi3Byte,
    size: usize,
    fmu_state: *mut fmi3FMUState,
) -> fmi3Status {
    // SAFETY: the caller's guarantees.
    unsafe {
        with(instance, "fmi3DeserializeFMUState", |h| {
            if fmu_state.is_null() {
                return Err(h.inst.fail(format_args!(
                    "fmi3DeserializeFMUState: FMUState must not be NULL"
                )));
            }
            let bytes = slice(
                h,
                serialized_state,
                size,
                "fmi3DeserializeFMUState: serializedState",
            )?;
            let snap = h.inst.deserialize(bytes)?;
            *fmu_state = Box::into_raw(Box::new(snap)).cast::<c_void>();
            Ok(())
        })
    }
}

// ---------------------------------------------------------------------------------------------------
// Co-simulation

/// `fmi3DoStep`: `n = communicationStepSize / Dt` inner samples with the inputs held (the step rule);
/// never an event, a termination or an early return. Allocates nothing.
///
/// # Safety
/// `instance` is NULL or live; the output pointers NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn fmi3DoStep(
    instance: fmi3Instance,
    current_communication_point: fmi3Float64,
    communication_step_size: fmi3Float64,
    _no_set_fmu_state_prior_to_current_point: fmi3Boolean,
    event_handling_needed: *mut fmi3Boolean,
    terminate_simulation: *mut fmi3Boolean,
    early_return: *mut fmi3Boolean,
    last_successful_time: *mut fmi3Float64,
) -> fmi3Status {
    // SAFETY: the caller's guarantees.
    unsafe {
        with(instance, "fmi3DoStep", |h| {
            let r = h
                .inst
                .do_step(current_communication_point, communication_step_size);
            let flags = [event_handling_needed, terminate_simulation, early_return];
            for p in flags {
                if !p.is_null() {
                    *p = false;
                }
            }
            if !last_successful_time.is_null() {
                *last_successful_time = h.inst.time();
            }
            r.map(|_| ())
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
