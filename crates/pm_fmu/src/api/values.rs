//! Getting and setting variable values: the Float64 inputs, outputs and time, the String parameter
//! `scenario`, and the types these FMUs have no variable of (refused, logged).

use super::*;

// ---------------------------------------------------------------------------------------------------
// Getting and setting variable values

/// The scalars' rule (one value per value reference), then the value references as a slice (`what`:
/// their name in messages).
///
/// # Safety
/// `value_references` is NULL or of its length.
unsafe fn references<'a>(
    h: &mut Handle,
    function: &str,
    what: &str,
    value_references: *const fmi3ValueReference,
    n_value_references: usize,
    n_values: usize,
) -> Res<&'a [fmi3ValueReference]> {
    scalars(h, function, n_value_references, n_values)?;
    // SAFETY: the caller's guarantees.
    unsafe { slice(h, value_references, n_value_references, what) }
}

/// A getter's work: the scalars' rule, the value references and the values as slices (`what`: their
/// names in messages), then `get` of each value reference; none written past the first failure.
///
/// # Safety
/// `instance` is NULL or live; the arrays NULL or of their lengths.
#[allow(clippy::too_many_arguments)]
unsafe fn get_each<T>(
    instance: fmi3Instance,
    function: &'static str,
    what: [&'static str; 2],
    value_references: *const fmi3ValueReference,
    n_value_references: usize,
    values: *mut T,
    n_values: usize,
    get: fn(&mut Instance, u32) -> Res<T>,
) -> fmi3Status {
    // SAFETY: the caller's guarantees.
    unsafe {
        with(instance, function, |h| {
            let vrs = references(
                h,
                function,
                what[0],
                value_references,
                n_value_references,
                n_values,
            )?;
            let out = slice_mut(h, values, n_values, what[1])?;
            for (o, vr) in out.iter_mut().zip(vrs) {
                *o = get(&mut h.inst, *vr)?;
            }
            Ok(())
        })
    }
}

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
    const WHAT: [&str; 2] = ["fmi3GetFloat64: valueReferences", "fmi3GetFloat64: values"];
    // SAFETY: the caller's guarantees.
    unsafe {
        get_each(
            instance,
            "fmi3GetFloat64",
            WHAT,
            value_references,
            n_value_references,
            values,
            n_values,
            Instance::get_float64,
        )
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
            let what = "fmi3SetFloat64: valueReferences";
            let vrs = references(h, F, what, value_references, n_value_references, n_values)?;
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
    const WHAT: [&str; 2] = ["fmi3GetString: valueReferences", "fmi3GetString: values"];
    // SAFETY: the caller's guarantees.
    unsafe {
        get_each(
            instance,
            "fmi3GetString",
            WHAT,
            value_references,
            n_value_references,
            values,
            n_values,
            Instance::get_string,
        )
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
            let what = "fmi3SetString: valueReferences";
            let vrs = references(h, F, what, value_references, n_value_references, n_values)?;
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
