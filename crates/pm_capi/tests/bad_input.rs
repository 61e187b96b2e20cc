//! Bad input through the C ABI: NULL for every pointer argument of every function, NaN and inf in
//! every measurement entry, a t that goes backwards, a malformed TOML, an unknown key and built-in,
//! buffers of length 0 and 1, a short state buffer. Each gives its status and message and changes
//! nothing. (The C examples run the same library under ASan and UBSan in .ci/run.)
#![allow(unsafe_code, clippy::unwrap_used, clippy::expect_used, clippy::panic)] // calls through the C ABI

mod common;
use common::*;
use pm_axis::pmx_status::*;
use pm_axis::*;
use std::ffi::c_char;
use std::ptr::{null, null_mut};

#[test]
fn version_is_the_workspace_version_and_abi_is_1() {
    // SAFETY: a static NUL-terminated string.
    let v = unsafe { std::ffi::CStr::from_ptr(pmx_version()) };
    assert_eq!(v.to_str().unwrap(), env!("CARGO_PKG_VERSION"));
    assert_eq!(pmx_abi_version(), 1);
}

#[test]
fn null_for_every_pointer_argument() {
    let c = builtin("nominal");
    let (h, p, m) = started(c);
    let (sv, rg) = (supervisor(c), rig(c));
    let mut out6 = [0.0; 6];
    let mut cmd = [0.0; 2];
    let mut err = [1 as c_char; 64];
    let nm = c"nominal".as_ptr();
    // SAFETY: every pointer is NULL or valid; NULL is what is tested.
    unsafe {
        let mut oc = null_mut();
        assert_eq!(
            pmx_config_from_toml(null(), 3, &mut oc, err.as_mut_ptr(), 64),
            PMX_NULL_ARGUMENT
        );
        assert!(oc.is_null());
        assert_eq!(text(&err), "toml: must not be NULL");
        assert_eq!(
            pmx_config_from_toml(c"x".as_ptr(), 1, null_mut(), err.as_mut_ptr(), 64),
            PMX_NULL_ARGUMENT
        );
        assert_eq!(text(&err), "out: must not be NULL");
        assert_eq!(
            pmx_config_builtin(null(), &mut oc, null_mut(), 0),
            PMX_NULL_ARGUMENT
        );
        assert_eq!(
            pmx_config_builtin(nm, null_mut(), null_mut(), 0),
            PMX_NULL_ARGUMENT
        );
        assert!(pmx_config_inner_sample_time(null()).is_nan());
        assert!(pmx_config_duration(null()).is_nan());
        assert_eq!(pmx_config_sample_count(null()), 0);
        assert_eq!(pmx_config_name(null(), null_mut(), 0), 0);
        assert_eq!(pmx_config_name(c, null_mut(), 0), 7);
        pmx_config_free(null_mut());

        let mut oh = null_mut();
        assert_eq!(
            pmx_controller_new(null(), &mut oh, err.as_mut_ptr(), 64),
            PMX_NULL_ARGUMENT
        );
        assert_eq!(text(&err), "config: must not be NULL");
        assert_eq!(
            pmx_controller_new(c, null_mut(), null_mut(), 0),
            PMX_NULL_ARGUMENT
        );
        assert_eq!(
            pmx_controller_start_state(null(), out6.as_mut_ptr(), 6),
            PMX_NULL_ARGUMENT
        );
        assert_eq!(
            pmx_controller_start_state(h, null_mut(), 6),
            PMX_NULL_ARGUMENT
        );
        assert_eq!(
            pmx_controller_reset(null_mut(), m.as_ptr()),
            PMX_NULL_ARGUMENT
        );
        assert_eq!(pmx_controller_reset(h, null()), PMX_NULL_ARGUMENT);
        assert_eq!(
            last(|b, n| pmx_controller_last_error(h, b, n)),
            "measurement: must not be NULL"
        );
        assert_eq!(
            pmx_controller_step(null_mut(), 0.0, m.as_ptr(), cmd.as_mut_ptr()),
            PMX_NULL_ARGUMENT
        );
        assert_eq!(
            pmx_controller_step(h, 0.0, null(), cmd.as_mut_ptr()),
            PMX_NULL_ARGUMENT
        );
        assert_eq!(
            pmx_controller_step(h, 0.0, m.as_ptr(), null_mut()),
            PMX_NULL_ARGUMENT
        );
        assert_eq!(
            last(|b, n| pmx_controller_last_error(h, b, n)),
            "command: must not be NULL"
        );
        assert_eq!(pmx_controller_last_error(null(), err.as_mut_ptr(), 64), 0);
        assert_eq!(text(&err), "");
        assert!(pmx_controller_last_error(h, null_mut(), 5) > 0);
        pmx_controller_free(null_mut());
        // The rejected calls changed nothing: the first step still works at t = 0.
        assert_eq!(
            pmx_controller_step(h, 0.0, m.as_ptr(), cmd.as_mut_ptr()),
            PMX_OK
        );

        let mut os = null_mut();
        assert_eq!(
            pmx_supervisor_new(null(), &mut os, null_mut(), 0),
            PMX_NULL_ARGUMENT
        );
        assert_eq!(
            pmx_supervisor_new(c, null_mut(), null_mut(), 0),
            PMX_NULL_ARGUMENT
        );
        assert_eq!(
            pmx_supervisor_reset(null_mut(), m.as_ptr()),
            PMX_NULL_ARGUMENT
        );
        assert_eq!(pmx_supervisor_reset(sv, null()), PMX_NULL_ARGUMENT);
        assert_eq!(
            pmx_supervisor_step(null_mut(), 0.0, m.as_ptr(), cmd.as_mut_ptr()),
            PMX_NULL_ARGUMENT
        );
        assert_eq!(
            pmx_supervisor_step(sv, 0.0, null(), cmd.as_mut_ptr()),
            PMX_NULL_ARGUMENT
        );
        assert_eq!(
            pmx_supervisor_step(sv, 0.0, m.as_ptr(), null_mut()),
            PMX_NULL_ARGUMENT
        );
        assert_eq!(pmx_supervisor_reset_fault(null_mut()), PMX_NULL_ARGUMENT);
        let mut rep: pmx_supervisor_report = std::mem::zeroed();
        rep.size = std::mem::size_of::<pmx_supervisor_report>();
        assert_eq!(pmx_supervisor_status(null(), &mut rep), PMX_NULL_ARGUMENT);
        assert_eq!(pmx_supervisor_status(sv, null_mut()), PMX_NULL_ARGUMENT);
        assert_eq!(pmx_supervisor_last_error(null(), null_mut(), 0), 0);
        pmx_supervisor_free(null_mut());

        let mut op = null_mut();
        assert_eq!(
            pmx_plant_new(null(), &mut op, null_mut(), 0),
            PMX_NULL_ARGUMENT
        );
        assert_eq!(
            pmx_plant_new(c, null_mut(), null_mut(), 0),
            PMX_NULL_ARGUMENT
        );
        assert_eq!(pmx_plant_state_len(null()), 0);
        assert_eq!(pmx_plant_state_len(p), 6);
        assert_eq!(
            pmx_plant_set_state(null_mut(), out6.as_ptr(), 6),
            PMX_NULL_ARGUMENT
        );
        assert_eq!(pmx_plant_set_state(p, null(), 6), PMX_NULL_ARGUMENT);
        assert_eq!(
            pmx_plant_state(null(), out6.as_mut_ptr(), 6),
            PMX_NULL_ARGUMENT
        );
        assert_eq!(pmx_plant_state(p, null_mut(), 6), PMX_NULL_ARGUMENT);
        assert_eq!(
            pmx_plant_step(null_mut(), 0.0, 0.0, 1e-3),
            PMX_NULL_ARGUMENT
        );
        assert!(pmx_plant_time(null()).is_nan());
        assert!(!pmx_plant_end_stop_hit(null()));
        assert_eq!(pmx_plant_last_error(null(), null_mut(), 0), 0);
        pmx_plant_free(null_mut());

        let mut or = null_mut();
        assert_eq!(
            pmx_rig_new(null(), &mut or, null_mut(), 0),
            PMX_NULL_ARGUMENT
        );
        assert_eq!(pmx_rig_new(c, null_mut(), null_mut(), 0), PMX_NULL_ARGUMENT);
        assert_eq!(
            pmx_rig_measure(null_mut(), out6.as_mut_ptr()),
            PMX_NULL_ARGUMENT
        );
        assert_eq!(pmx_rig_measure(rg, null_mut()), PMX_NULL_ARGUMENT);
        assert_eq!(pmx_rig_advance(null_mut(), cmd.as_ptr()), PMX_NULL_ARGUMENT);
        assert_eq!(pmx_rig_advance(rg, null()), PMX_NULL_ARGUMENT);
        assert!(pmx_rig_time(null()).is_nan());
        assert_eq!(
            pmx_rig_state(null(), out6.as_mut_ptr(), 6),
            PMX_NULL_ARGUMENT
        );
        assert_eq!(pmx_rig_state(rg, null_mut(), 6), PMX_NULL_ARGUMENT);
        let mut met: pmx_metrics = std::mem::zeroed();
        met.size = std::mem::size_of::<pmx_metrics>();
        assert_eq!(pmx_rig_metrics(null(), &mut met), PMX_NULL_ARGUMENT);
        assert_eq!(pmx_rig_metrics(rg, null_mut()), PMX_NULL_ARGUMENT);
        assert_eq!(pmx_rig_last_error(null(), null_mut(), 0), 0);
        pmx_rig_free(null_mut());

        assert_eq!(
            std::ffi::CStr::from_ptr(pmx_reason_name(-1)).to_bytes(),
            b""
        );
        assert_eq!(
            std::ffi::CStr::from_ptr(pmx_reason_name(3)).to_bytes(),
            b"non_finite"
        );
        assert_eq!(
            std::ffi::CStr::from_ptr(pmx_safe_action_name(99)).to_bytes(),
            b""
        );

        pmx_controller_free(h);
        pmx_plant_free(p);
        pmx_supervisor_free(sv);
        pmx_rig_free(rg);
        pmx_config_free(c);
    }
}

#[test]
fn nan_and_inf_in_every_measurement_entry_are_rejected_and_change_nothing() {
    let c = builtin("nominal");
    let (h, _p, m) = started(c);
    let (fresh, _p2, _) = started(c);
    let sv = supervisor(c);
    let mut cmd = [7.0; 2];
    // SAFETY: live handles and arrays of the right lengths.
    unsafe {
        assert_eq!(pmx_supervisor_reset(sv, m.as_ptr()), PMX_OK);
        for i in 0..4 {
            for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
                let mut b = m;
                b[i] = bad;
                assert_eq!(
                    pmx_controller_step(h, 0.0, b.as_ptr(), cmd.as_mut_ptr()),
                    PMX_INVALID_INPUT
                );
                assert_eq!(cmd, [7.0; 2], "command written on a rejected step");
                let e = last(|b, n| pmx_controller_last_error(h, b, n));
                assert!(e.starts_with("measurement"), "{e}");
                assert_eq!(pmx_controller_reset(h, b.as_ptr()), PMX_INVALID_INPUT);
            }
        }
        // The supervisor takes any measurement and gives finite commands.
        let mut b = m;
        b[2] = f64::NAN;
        assert_eq!(
            pmx_supervisor_step(sv, 0.0, b.as_ptr(), cmd.as_mut_ptr()),
            PMX_OK
        );
        assert!(cmd.iter().all(|c| c.is_finite() && c.abs() <= 1.0));
        // Nothing changed: the same commands as a fresh controller's, bit for bit.
        let (mut a, mut f) = ([0.0; 2], [0.0; 2]);
        assert_eq!(
            pmx_controller_step(h, 0.0, m.as_ptr(), a.as_mut_ptr()),
            PMX_OK
        );
        assert_eq!(
            pmx_controller_step(fresh, 0.0, m.as_ptr(), f.as_mut_ptr()),
            PMX_OK
        );
        assert_eq!(a.map(f64::to_bits), f.map(f64::to_bits));
        assert_eq!(last(|b, n| pmx_controller_last_error(h, b, n)), "");
    }
}

#[test]
fn t_going_backwards_is_rejected_by_both() {
    let c = builtin("nominal");
    let (h, _p, m) = started(c);
    let sv = supervisor(c);
    let mut cmd = [0.0; 2];
    // SAFETY: live handles and arrays of the right lengths.
    unsafe {
        assert_eq!(pmx_supervisor_reset(sv, m.as_ptr()), PMX_OK);
        for k in 0..3 {
            let t = f64::from(k) * 1e-3;
            assert_eq!(
                pmx_controller_step(h, t, m.as_ptr(), cmd.as_mut_ptr()),
                PMX_OK
            );
            assert_eq!(
                pmx_supervisor_step(sv, t, m.as_ptr(), cmd.as_mut_ptr()),
                PMX_OK
            );
        }
        assert_eq!(
            pmx_controller_step(h, 1e-3, m.as_ptr(), cmd.as_mut_ptr()),
            PMX_INVALID_INPUT
        );
        assert!(last(|b, n| pmx_controller_last_error(h, b, n)).starts_with("t: "));
        assert_eq!(
            pmx_supervisor_step(sv, 1e-3, m.as_ptr(), cmd.as_mut_ptr()),
            PMX_INVALID_INPUT
        );
        assert!(last(|b, n| pmx_supervisor_last_error(sv, b, n)).starts_with("t: "));
        assert_eq!(
            pmx_supervisor_step(sv, f64::NAN, m.as_ptr(), cmd.as_mut_ptr()),
            PMX_INVALID_INPUT
        );
        assert_eq!(
            pmx_controller_step(h, 3e-3, m.as_ptr(), cmd.as_mut_ptr()),
            PMX_OK
        );
        assert_eq!(
            pmx_supervisor_step(sv, 3e-3, m.as_ptr(), cmd.as_mut_ptr()),
            PMX_OK
        );
    }
}

#[test]
fn unknown_builtin_and_error_buffers_of_length_0_and_1() {
    let mut c = null_mut();
    let mut err = [b'#' as c_char; 8];
    // SAFETY: valid pointers; buffers of the lengths passed.
    unsafe {
        assert_eq!(
            pmx_config_builtin(c"bogus".as_ptr(), &mut c, err.as_mut_ptr(), 0),
            PMX_INVALID_INPUT
        );
        assert!(c.is_null());
        assert_eq!(err[0], b'#' as c_char, "length 0: nothing written");
        assert_eq!(
            pmx_config_builtin(c"bogus".as_ptr(), &mut c, err.as_mut_ptr(), 1),
            PMX_INVALID_INPUT
        );
        assert_eq!(
            (err[0], err[1]),
            (0, b'#' as c_char),
            "length 1: only the NUL"
        );
        let mut big = [0 as c_char; 256];
        assert_eq!(
            pmx_config_builtin(c"bogus".as_ptr(), &mut c, big.as_mut_ptr(), 256),
            PMX_INVALID_INPUT
        );
        assert!(
            text(&big).starts_with("scenario: unknown built-in 'bogus'"),
            "{}",
            text(&big)
        );
        // NULL buffer with any length: no text, same status.
        assert_eq!(
            pmx_config_builtin(c"bogus".as_ptr(), &mut c, null_mut(), 99),
            PMX_INVALID_INPUT
        );
    }
    let h = controller(builtin("nominal"));
    let mut cmd = [0.0; 2];
    // SAFETY: live handle; the measurement is NULL on purpose.
    unsafe {
        assert_eq!(
            pmx_controller_step(h, 0.0, null(), cmd.as_mut_ptr()),
            PMX_NULL_ARGUMENT
        );
        let full = pmx_controller_last_error(h, null_mut(), 0);
        let mut one = [b'#' as c_char; 2];
        assert_eq!(pmx_controller_last_error(h, one.as_mut_ptr(), 1), full);
        assert_eq!(one, [0, b'#' as c_char]);
        assert_eq!(pmx_controller_last_error(h, one.as_mut_ptr(), 0), full);
    }
}

#[test]
fn short_state_buffers_give_buffer_too_small_and_the_length_needed() {
    let c = builtin("nominal");
    let (h, p) = (controller(c), plant(c));
    let mut s = [-1.0; 6];
    // SAFETY: buffers at least as long as the lengths passed.
    unsafe {
        for len in [0, 1, 5] {
            assert_eq!(
                pmx_controller_start_state(h, s.as_mut_ptr(), len),
                PMX_BUFFER_TOO_SMALL
            );
            assert_eq!(
                pmx_plant_state(p, s.as_mut_ptr(), len),
                PMX_BUFFER_TOO_SMALL
            );
            assert_eq!(s, [-1.0; 6], "nothing written");
            assert_eq!(pmx_plant_set_state(p, s.as_ptr(), len), PMX_INVALID_INPUT);
            assert_eq!(
                last(|b, n| pmx_plant_last_error(p, b, n)),
                format!("state: must have 6 elements, got {len}")
            );
            // A failed read-only call writes nothing: the last error stays the failed set_state's.
            assert_eq!(
                pmx_plant_state(p, s.as_mut_ptr(), len),
                PMX_BUFFER_TOO_SMALL
            );
            assert_eq!(
                last(|b, n| pmx_plant_last_error(p, b, n)),
                format!("state: must have 6 elements, got {len}")
            );
        }
        assert_eq!(pmx_plant_step(p, 2.0, 0.0, 1e-3), PMX_INVALID_INPUT);
        assert_eq!(pmx_plant_step(p, 0.0, 0.0, -1e-3), PMX_INVALID_INPUT);
        assert_eq!(pmx_plant_time(p), 0.0, "a rejected step changes nothing");
        let mut rep: pmx_supervisor_report = std::mem::zeroed();
        let sv = supervisor(c);
        rep.size = 1;
        assert_eq!(pmx_supervisor_status(sv, &mut rep), PMX_INVALID_INPUT);
        // An older, shorter struct: only its fields are written and size says how many bytes.
        let mut old = [0xAB_u8; 24];
        old[..8].copy_from_slice(&16usize.to_ne_bytes());
        assert_eq!(pmx_supervisor_status(sv, old.as_mut_ptr().cast()), PMX_OK);
        assert_eq!(usize::from_ne_bytes(old[..8].try_into().unwrap()), 16);
        assert_eq!(&old[16..], &[0xAB; 8], "bytes beyond size untouched");
    }
}

/// The scenario errors are pm_core::scenario_file's, with Python's texts.
#[test]
fn malformed_toml_and_unknown_key_name_the_problem() {
    let (s, c, e) = from_toml("[controller\nhorizon = 8");
    assert_eq!(s, PMX_INVALID_INPUT);
    assert!(c.is_null());
    assert!(!e.is_empty());
    let (s, _, e) = from_toml("[controller]\nhorizonn = 8\n");
    assert_eq!(s, PMX_INVALID_INPUT);
    assert!(e.contains("horizonn"), "{e}");
    let (s, _, e) = from_toml("base = \"bogus\"\n");
    assert_eq!(s, PMX_INVALID_INPUT);
    assert!(e.contains("bogus"), "{e}");
    let (s, _, e) = from_toml("[plant.valve]\ntime_constant = -0.001\n");
    assert_eq!(s, PMX_INVALID_INPUT);
    assert_eq!(
        e,
        "plant.valve.time_constant: must be within [0, 1], got -0.001"
    );
    let (s, c, e) = from_toml("base = \"rig\"\n[controller]\nhorizon = 8\n");
    assert_eq!(s, PMX_OK, "{e}");
    assert!(!c.is_null());
    // SAFETY: a live config.
    unsafe { pmx_config_free(c) };
    let bad_utf8 = [0xff_u8, 0xfe];
    let mut c = null_mut();
    // SAFETY: 2 readable bytes; valid out pointer.
    let s = unsafe { pmx_config_from_toml(bad_utf8.as_ptr().cast(), 2, &mut c, null_mut(), 0) };
    assert_eq!(s, PMX_INVALID_INPUT);
}

#[test]
fn every_builtin_loads() {
    for name in [
        "nominal",
        "rig",
        "rig_no_observer",
        "rig_hard",
        "rig_hard_no_observer",
    ] {
        let c = builtin(name);
        let mut buf = [0 as c_char; 64];
        // SAFETY: a live config and a 64-byte buffer.
        unsafe {
            assert_eq!(pmx_config_name(c, buf.as_mut_ptr(), 64), name.len());
            assert_eq!(pmx_config_inner_sample_time(c), 1e-3);
            pmx_config_free(c);
        }
        assert_eq!(text(&buf), name);
    }
}

/// Read-only calls are read-only: a successful query does not erase the error of the step that failed
/// before it, and a failed query does not replace it.
#[test]
fn queries_keep_the_error_of_the_call_that_failed() {
    let c = builtin("rig");
    let h = supervisor(c);
    let m = [0.155, 0.0, 3e5, 3e5];
    // SAFETY: live handle, buffers of the sizes passed.
    unsafe {
        assert_eq!(pmx_supervisor_reset(h, m.as_ptr()), PMX_OK);
        let mut cmd = [0.0; 2];
        assert_eq!(
            pmx_supervisor_step(h, f64::NAN, m.as_ptr(), cmd.as_mut_ptr()),
            PMX_INVALID_INPUT
        );
        let failed = last(|b, n| pmx_supervisor_last_error(h, b, n));
        assert!(failed.starts_with("t:"), "{failed}");
        let mut rep: pmx_supervisor_report = std::mem::zeroed();
        rep.size = std::mem::size_of::<pmx_supervisor_report>();
        assert_eq!(pmx_supervisor_status(h, &mut rep), PMX_OK);
        assert_eq!(last(|b, n| pmx_supervisor_last_error(h, b, n)), failed);
        rep.size = 1;
        assert_eq!(pmx_supervisor_status(h, &mut rep), PMX_INVALID_INPUT);
        assert_eq!(last(|b, n| pmx_supervisor_last_error(h, b, n)), failed);
        pmx_supervisor_free(h);
        pmx_config_free(c);
    }
}
