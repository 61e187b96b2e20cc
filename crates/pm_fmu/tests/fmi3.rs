//! The fmi3 functions called as an importer calls them (from Rust, through the same `extern "C"`
//! functions): `fmi3DoStep` allocates nothing, on the controller (with the supervisor and every NMPC
//! sample) and on the rig; a saved state restored replays bit for bit, serialized and deserialized too;
//! the step rule; a panic never crosses the ABI (no call here panics, but a bad call is an error).
#![allow(unsafe_code, clippy::unwrap_used, clippy::expect_used, clippy::panic)]

#[path = "../../pm_core/tests/alloc_counter/mod.rs"]
mod alloc_counter;

use pm_axis_fmu::api::*;
use pm_axis_fmu::fmi3::*;
use pm_axis_fmu::{token, Kind};
use pm_core::scenario_file::{resolved_tree, toml_text, ScenarioFile};
use std::ffi::{c_char, CStr, CString};
use std::path::PathBuf;
use std::sync::atomic::{AtomicUsize, Ordering};

static MESSAGES: AtomicUsize = AtomicUsize::new(0);

unsafe extern "C" fn logger(
    _env: fmi3InstanceEnvironment,
    _status: fmi3Status,
    _category: fmi3String,
    _message: fmi3String,
) {
    MESSAGES.fetch_add(1, Ordering::SeqCst);
}

/// The scenario text of `name` with the supervisor on or off, as `pm_axis.fmu.export` writes it.
fn scenario_text(name: &str, supervisor: bool) -> String {
    let file = ScenarioFile::builtin(name).unwrap();
    let tree = resolved_tree(&file.tree);
    if supervisor {
        let text = toml_text(&tree).replace(
            "[supervisor]\nenabled = false",
            "[supervisor]\nenabled = true",
        );
        assert!(text.contains("[supervisor]\nenabled = true"), "{text}");
        return text;
    }
    toml_text(&tree)
}

/// A resources folder of the `kind` FMU with `scenario`, and its token.
fn resources(kind: Kind, scenario: &str, tag: &str) -> (PathBuf, String) {
    let dir = std::env::temp_dir().join(format!(
        "pm_fmu_test_{}_{}_{tag}",
        std::process::id(),
        kind.name()
    ));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("scenario.toml"), scenario).unwrap();
    std::fs::write(dir.join("kind"), kind.name()).unwrap();
    (dir, token(kind, scenario.as_bytes()))
}

fn instantiate(kind: Kind, scenario: &str, tag: &str) -> fmi3Instance {
    instantiate_at(kind, scenario, tag, 0.0)
}

fn instantiate_at(kind: Kind, scenario: &str, tag: &str, start: f64) -> fmi3Instance {
    let (dir, tok) = resources(kind, scenario, tag);
    let dir = CString::new(format!("{}/", dir.display())).unwrap();
    let tok = CString::new(tok).unwrap();
    // SAFETY: valid C strings, no arrays.
    let inst = unsafe {
        fmi3InstantiateCoSimulation(
            c"test".as_ptr(),
            tok.as_ptr(),
            dir.as_ptr(),
            false,
            false,
            false,
            false,
            std::ptr::null(),
            0,
            std::ptr::null_mut(),
            Some(logger),
            None,
        )
    };
    assert!(!inst.is_null());
    // SAFETY: a live instance.
    unsafe {
        assert_eq!(
            fmi3EnterInitializationMode(inst, false, 0.0, start, true, start + 5.0),
            FMI3_OK
        );
        assert_eq!(fmi3ExitInitializationMode(inst), FMI3_OK);
    }
    inst
}

fn step(inst: fmi3Instance, t: f64, h: f64) -> fmi3Status {
    let (mut a, mut b, mut c, mut last) = (false, false, false, 0.0);
    // SAFETY: a live instance, writable flags.
    unsafe { fmi3DoStep(inst, t, h, true, &mut a, &mut b, &mut c, &mut last) }
}

fn get(inst: fmi3Instance, vrs: &[u32]) -> Vec<f64> {
    let mut v = vec![0.0; vrs.len()];
    // SAFETY: a live instance, arrays of their lengths.
    let s = unsafe { fmi3GetFloat64(inst, vrs.as_ptr(), vrs.len(), v.as_mut_ptr(), v.len()) };
    assert_eq!(s, FMI3_OK);
    v
}

fn set(inst: fmi3Instance, vrs: &[u32], v: &[f64]) {
    // SAFETY: a live instance, arrays of their lengths.
    let s = unsafe { fmi3SetFloat64(inst, vrs.as_ptr(), vrs.len(), v.as_ptr(), v.len()) };
    assert_eq!(s, FMI3_OK);
}

/// One Gauss-Seidel sample of the pair: the rig's measurement into the controller, its command into the
/// rig. Returns x_true before the step.
fn pair_step(
    c: fmi3Instance,
    r: fmi3Instance,
    k: usize,
    y: &mut [f64; 5],
    u: &mut [f64; 2],
) -> f64 {
    let t = k as f64 * 1e-3;
    let meas = [3, 4, 5, 6, 7];
    // SAFETY: live instances, arrays of their lengths (no allocation: fixed arrays).
    unsafe {
        assert_eq!(
            fmi3GetFloat64(r, meas.as_ptr(), 5, y.as_mut_ptr(), 5),
            FMI3_OK
        );
        assert_eq!(
            fmi3SetFloat64(c, [1, 2, 3, 4].as_ptr(), 4, y.as_ptr(), 4),
            FMI3_OK
        );
        assert_eq!(step(c, t, 1e-3), FMI3_OK);
        assert_eq!(
            fmi3GetFloat64(c, [5, 6].as_ptr(), 2, u.as_mut_ptr(), 2),
            FMI3_OK
        );
        assert_eq!(
            fmi3SetFloat64(r, [1, 2].as_ptr(), 2, u.as_ptr(), 2),
            FMI3_OK
        );
        assert_eq!(step(r, t, 1e-3), FMI3_OK);
    }
    y[4]
}

#[test]
fn do_step_allocates_nothing_with_the_supervisor_and_every_nmpc_sample() {
    let text = scenario_text("rig", true);
    let c = instantiate(Kind::Controller, &text, "alloc");
    let r = instantiate(Kind::Rig, &text, "alloc");
    let (mut y, mut u) = ([0.0; 5], [0.0; 2]);
    // The first samples (the reset at k = 0, the NMPC's warm start) before counting.
    for k in 0..20 {
        pair_step(c, r, k, &mut y, &mut u);
    }
    let (_, counts) = alloc_counter::measure(|| {
        for k in 20..1020 {
            pair_step(c, r, k, &mut y, &mut u);
        }
    });
    assert_eq!(counts.tuple(), (0, 0, 0), "1000 samples of both FMUs");
    // The counter counts in this test binary.
    let (_, control) = alloc_counter::measure(alloc_counter::alloc_realloc_free);
    assert_eq!(control.tuple(), (1, 1, 1));
    assert!(u.iter().all(|s| s.is_finite() && s.abs() <= 1.0));
    // SAFETY: live instances, freed once.
    unsafe {
        fmi3FreeInstance(c);
        fmi3FreeInstance(r);
    }
}

#[test]
fn a_saved_state_replays_bit_for_bit_restored_and_deserialized() {
    let text = scenario_text("rig_hard", false);
    let c = instantiate(Kind::Controller, &text, "state");
    let r = instantiate(Kind::Rig, &text, "state");
    let (mut y, mut u) = ([0.0; 5], [0.0; 2]);
    for k in 0..700 {
        pair_step(c, r, k, &mut y, &mut u);
    }
    let (mut cs, mut rs): (fmi3FMUState, fmi3FMUState) =
        (std::ptr::null_mut(), std::ptr::null_mut());
    // SAFETY: live instances, writable state pointers.
    unsafe {
        assert_eq!(fmi3GetFMUState(c, &mut cs), FMI3_OK);
        assert_eq!(fmi3GetFMUState(r, &mut rs), FMI3_OK);
    }
    let serialize = |inst: fmi3Instance, s: fmi3FMUState| {
        let mut n = 0;
        // SAFETY: a live instance and state; a buffer of the size asked.
        unsafe {
            assert_eq!(fmi3SerializedFMUStateSize(inst, s, &mut n), FMI3_OK);
            let mut b = vec![0u8; n];
            assert_eq!(fmi3SerializeFMUState(inst, s, b.as_mut_ptr(), n), FMI3_OK);
            b
        }
    };
    let (cb, rb) = (serialize(c, cs), serialize(r, rs));
    let run = |y: &mut [f64; 5], u: &mut [f64; 2]| -> Vec<u64> {
        (700..1200)
            .map(|k| pair_step(c, r, k, y, u).to_bits())
            .collect()
    };
    let first = run(&mut y, &mut u);
    // SAFETY: live instances and states.
    unsafe {
        assert_eq!(fmi3SetFMUState(c, cs), FMI3_OK);
        assert_eq!(fmi3SetFMUState(r, rs), FMI3_OK);
    }
    let second = run(&mut y, &mut u);
    let (mut cs2, mut rs2): (fmi3FMUState, fmi3FMUState) =
        (std::ptr::null_mut(), std::ptr::null_mut());
    // SAFETY: live instances; byte buffers of their lengths.
    unsafe {
        assert_eq!(
            fmi3DeserializeFMUState(c, cb.as_ptr(), cb.len(), &mut cs2),
            FMI3_OK
        );
        assert_eq!(
            fmi3DeserializeFMUState(r, rb.as_ptr(), rb.len(), &mut rs2),
            FMI3_OK
        );
        assert_eq!(fmi3SetFMUState(c, cs2), FMI3_OK);
        assert_eq!(fmi3SetFMUState(r, rs2), FMI3_OK);
    }
    let third = run(&mut y, &mut u);
    assert_eq!(first, second);
    assert_eq!(first, third);
    // Into instances reset since: the same samples, and the state after them still serializes.
    // SAFETY: live instances and states.
    unsafe {
        assert_eq!(fmi3Reset(c), FMI3_OK);
        assert_eq!(fmi3Reset(r), FMI3_OK);
        assert_eq!(fmi3SetFMUState(c, cs), FMI3_OK);
        assert_eq!(fmi3SetFMUState(r, rs), FMI3_OK);
    }
    assert_eq!(run(&mut y, &mut u), first);
    let mut after = std::ptr::null_mut();
    // SAFETY: a live instance, a writable state pointer.
    unsafe { assert_eq!(fmi3GetFMUState(c, &mut after), FMI3_OK) };
    assert!(serialize(c, after).len() > cb.len());
    // SAFETY: a state of `c`.
    unsafe { assert_eq!(fmi3FreeFMUState(c, &mut after), FMI3_OK) };
    let x: Vec<f64> = first.iter().map(|b| f64::from_bits(*b)).collect();
    let span =
        x.iter().cloned().fold(f64::MIN, f64::max) - x.iter().cloned().fold(f64::MAX, f64::min);
    assert!(
        span > 1e-3,
        "the carriage moves over the replayed samples ({span} m)"
    );
    // A state of one kind is refused by the other; a damaged serialization too.
    let before = MESSAGES.load(Ordering::SeqCst);
    // SAFETY: live instances and states; byte buffers of their lengths.
    unsafe {
        assert_eq!(fmi3SetFMUState(r, cs), FMI3_ERROR);
        let mut s = std::ptr::null_mut();
        assert_eq!(
            fmi3DeserializeFMUState(c, cb.as_ptr(), cb.len() - 3, &mut s),
            FMI3_ERROR
        );
        assert!(s.is_null());
        assert_eq!(
            fmi3DeserializeFMUState(r, cb.as_ptr(), cb.len(), &mut s),
            FMI3_ERROR
        );
        for s in [&mut cs, &mut cs2] {
            assert_eq!(fmi3FreeFMUState(c, s), FMI3_OK);
            assert!(s.is_null());
        }
        for s in [&mut rs, &mut rs2] {
            assert_eq!(fmi3FreeFMUState(r, s), FMI3_OK);
        }
        fmi3FreeInstance(c);
        fmi3FreeInstance(r);
    }
    assert!(MESSAGES.load(Ordering::SeqCst) >= before + 3);
}

#[test]
fn a_step_of_n_samples_is_n_steps_of_one_and_other_steps_are_refused() {
    let text = scenario_text("rig", false);
    let a = instantiate(Kind::Rig, &text, "rule_a");
    let b = instantiate(Kind::Rig, &text, "rule_b");
    let out: Vec<u32> = (3..=12).collect();
    set(a, &[1, 2], &[0.3, -0.2]);
    set(b, &[1, 2], &[0.3, -0.2]);
    assert_eq!(step(a, 0.0, 5e-3), FMI3_OK);
    for k in 0..5 {
        assert_eq!(step(b, k as f64 * 1e-3, 1e-3), FMI3_OK);
    }
    let (ya, yb) = (get(a, &out), get(b, &out));
    assert_eq!(
        ya.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
        yb.iter().map(|v| v.to_bits()).collect::<Vec<_>>()
    );
    assert_eq!(get(a, &[0]), vec![5e-3]);
    // FMPy's accumulated times and steps (within 1e-6 Dt) are the whole multiples they mean.
    assert_eq!(
        step(a, 0.005000000000000001, 0.0009999999999999998),
        FMI3_OK
    );
    for (t, h) in [
        (6e-3, 1.5e-3),
        (6e-3, 0.0),
        (6e-3, f64::NAN),
        (7e-3, 1e-3),
        (6e-3, -1e-3),
    ] {
        assert_eq!(step(a, t, h), FMI3_ERROR, "t {t} h {h}");
    }
    assert_eq!(get(a, &[0]), vec![6e-3], "a refused step changes nothing");
    // A start time other than 0: the FMU's time starts there, the model's sample 0 with it.
    let c = instantiate_at(Kind::Rig, &text, "rule_c", 2.0);
    set(c, &[1, 2], &[0.3, -0.2]);
    assert_eq!(step(c, 0.0, 1e-3), FMI3_ERROR);
    assert_eq!(step(c, 2.0, 5e-3), FMI3_OK);
    assert_eq!(get(c, &[0]), vec![2.005]);
    assert_eq!(
        get(c, &out).iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
        ya.iter().map(|v| v.to_bits()).collect::<Vec<_>>()
    );
    // SAFETY: NULL instances are refused; the instances are live and freed once.
    unsafe {
        assert_eq!(step(std::ptr::null_mut(), 0.0, 1e-3), FMI3_ERROR);
        assert_eq!(fmi3Terminate(std::ptr::null_mut()), FMI3_ERROR);
        let name = CStr::from_ptr(fmi3GetVersion());
        assert_eq!(name.to_str().unwrap(), "3.0");
        let v: *const c_char = pm_axis_fmu_version();
        assert_eq!(CStr::from_ptr(v).to_str().unwrap(), pm_axis_fmu::VERSION);
        fmi3FreeInstance(a);
        fmi3FreeInstance(b);
        fmi3FreeInstance(c);
    }
}
