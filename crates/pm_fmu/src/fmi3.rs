//! The types of the standard's `fmi3PlatformTypes.h` and `fmi3FunctionTypes.h` (FMI 3.0, modelica/
//! fmi-standard, BSD-2-Clause) as Rust declares them: the C ABI of every exported function.

#![allow(non_camel_case_types)]

use std::ffi::{c_char, c_void};

/// `fmi3Instance`.
pub type fmi3Instance = *mut c_void;
/// `fmi3InstanceEnvironment`.
pub type fmi3InstanceEnvironment = *mut c_void;
/// `fmi3FMUState`.
pub type fmi3FMUState = *mut c_void;
/// `fmi3ValueReference`.
pub type fmi3ValueReference = u32;
/// `fmi3Float32`.
pub type fmi3Float32 = f32;
/// `fmi3Float64`.
pub type fmi3Float64 = f64;
/// `fmi3Int8`.
pub type fmi3Int8 = i8;
/// `fmi3UInt8`.
pub type fmi3UInt8 = u8;
/// `fmi3Int16`.
pub type fmi3Int16 = i16;
/// `fmi3UInt16`.
pub type fmi3UInt16 = u16;
/// `fmi3Int32`.
pub type fmi3Int32 = i32;
/// `fmi3UInt32`.
pub type fmi3UInt32 = u32;
/// `fmi3Int64`.
pub type fmi3Int64 = i64;
/// `fmi3UInt64`.
pub type fmi3UInt64 = u64;
/// `fmi3Boolean` (C's `bool`).
pub type fmi3Boolean = bool;
/// `fmi3String`.
pub type fmi3String = *const c_char;
/// `fmi3Byte`.
pub type fmi3Byte = u8;
/// `fmi3Binary`.
pub type fmi3Binary = *const fmi3Byte;
/// `fmi3Clock`.
pub type fmi3Clock = bool;

/// `fmi3Status` (a C enum: an `int`).
pub type fmi3Status = i32;
/// `fmi3OK`.
pub const FMI3_OK: fmi3Status = 0;
/// `fmi3Warning`.
pub const FMI3_WARNING: fmi3Status = 1;
/// `fmi3Discard`.
pub const FMI3_DISCARD: fmi3Status = 2;
/// `fmi3Error`.
pub const FMI3_ERROR: fmi3Status = 3;
/// `fmi3Fatal`.
pub const FMI3_FATAL: fmi3Status = 4;

/// `fmi3DependencyKind` (a C enum).
pub type fmi3DependencyKind = i32;
/// `fmi3IntervalQualifier` (a C enum).
pub type fmi3IntervalQualifier = i32;

/// `fmi3LogMessageCallback`.
pub type fmi3LogMessageCallback = Option<
    unsafe extern "C" fn(
        instance_environment: fmi3InstanceEnvironment,
        status: fmi3Status,
        category: fmi3String,
        message: fmi3String,
    ),
>;
/// `fmi3ClockUpdateCallback`.
pub type fmi3ClockUpdateCallback =
    Option<unsafe extern "C" fn(instance_environment: fmi3InstanceEnvironment)>;
/// `fmi3IntermediateUpdateCallback`.
pub type fmi3IntermediateUpdateCallback = Option<
    unsafe extern "C" fn(
        instance_environment: fmi3InstanceEnvironment,
        intermediate_update_time: fmi3Float64,
        intermediate_variable_set_requested: fmi3Boolean,
        intermediate_variable_get_allowed: fmi3Boolean,
        intermediate_step_finished: fmi3Boolean,
        can_return_early: fmi3Boolean,
        early_return_requested: *mut fmi3Boolean,
        early_return_time: *mut fmi3Float64,
    ),
>;
/// `fmi3LockPreemptionCallback`.
pub type fmi3LockPreemptionCallback = Option<unsafe extern "C" fn()>;
/// `fmi3UnlockPreemptionCallback`.
pub type fmi3UnlockPreemptionCallback = Option<unsafe extern "C" fn()>;

/// The FMI version `fmi3GetVersion` returns.
pub const FMI3_VERSION: &std::ffi::CStr = c"3.0";
