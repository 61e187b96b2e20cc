//! Getting, setting and serializing the FMU state (a state saved and restored replays bit for bit).

use super::*;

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
