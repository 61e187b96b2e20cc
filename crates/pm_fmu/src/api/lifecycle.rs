//! Creating and freeing an instance, its modes (initialization, step, termination, reset) and the
//! co-simulation step `fmi3DoStep`.

use super::*;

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
