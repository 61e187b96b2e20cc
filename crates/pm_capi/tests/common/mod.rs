//! Shared helpers of the ABI tests (included with `mod`): handles made through the extern functions,
//! their last errors as Rust strings.
#![allow(
    dead_code,
    unsafe_code,
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic
)]

use pm_axis::*;
use std::ffi::{c_char, CString};
use std::ptr::null_mut;

/// A built-in config through `pmx_config_builtin`; panics with the message on failure.
pub fn builtin(name: &str) -> *mut pmx_config {
    let n = CString::new(name).unwrap();
    let mut c = null_mut();
    let mut err = [0 as c_char; 256];
    // SAFETY: valid C string, out pointer and buffer.
    let s = unsafe { pmx_config_builtin(n.as_ptr(), &mut c, err.as_mut_ptr(), err.len()) };
    assert_eq!(s, pmx_status::PMX_OK, "{name}: {}", text(&err));
    c
}

/// A config from TOML text; the status and the error text.
pub fn from_toml(text_: &str) -> (pmx_status, *mut pmx_config, String) {
    let mut c = null_mut();
    let mut err = [0 as c_char; 512];
    // SAFETY: `text_` has len readable bytes; valid out pointer and buffer.
    let s = unsafe {
        pmx_config_from_toml(
            text_.as_ptr().cast(),
            text_.len(),
            &mut c,
            err.as_mut_ptr(),
            err.len(),
        )
    };
    (s, c, text(&err))
}

/// The NUL-terminated text of a C buffer.
pub fn text(buf: &[c_char]) -> String {
    let n = buf.iter().position(|&c| c == 0).expect("no NUL");
    let bytes: Vec<u8> = buf[..n].iter().map(|&c| c as u8).collect();
    String::from_utf8(bytes).expect("not UTF-8")
}

/// A last-error text through a `*_last_error` function.
pub fn last(f: impl Fn(*mut c_char, usize) -> usize) -> String {
    let mut buf = [0 as c_char; 512];
    let n = f(buf.as_mut_ptr(), buf.len());
    let t = text(&buf);
    assert_eq!(n, t.len(), "returned length");
    t
}

pub fn controller(c: *const pmx_config) -> *mut pmx_controller {
    let mut h = null_mut();
    // SAFETY: live config, valid out pointer.
    let s = unsafe { pmx_controller_new(c, &mut h, null_mut(), 0) };
    assert_eq!(s, pmx_status::PMX_OK);
    h
}

pub fn supervisor(c: *const pmx_config) -> *mut pmx_supervisor {
    let mut h = null_mut();
    // SAFETY: live config, valid out pointer.
    let s = unsafe { pmx_supervisor_new(c, &mut h, null_mut(), 0) };
    assert_eq!(s, pmx_status::PMX_OK);
    h
}

pub fn plant(c: *const pmx_config) -> *mut pmx_plant {
    let mut h = null_mut();
    // SAFETY: live config, valid out pointer.
    let s = unsafe { pmx_plant_new(c, &mut h, null_mut(), 0) };
    assert_eq!(s, pmx_status::PMX_OK);
    h
}

pub fn rig(c: *const pmx_config) -> *mut pmx_rig {
    let mut h = null_mut();
    // SAFETY: live config, valid out pointer.
    let s = unsafe { pmx_rig_new(c, &mut h, null_mut(), 0) };
    assert_eq!(s, pmx_status::PMX_OK);
    h
}

/// A controller reset at its start state, with the plant started there; returns (controller, plant,
/// the start measurement).
pub fn started(c: *const pmx_config) -> (*mut pmx_controller, *mut pmx_plant, [f64; 4]) {
    let (h, p) = (controller(c), plant(c));
    let mut s = [0.0; 6];
    // SAFETY: live handles, 6-double buffers, 4-double measurement.
    unsafe {
        assert_eq!(
            pmx_controller_start_state(h, s.as_mut_ptr(), 6),
            pmx_status::PMX_OK
        );
        assert_eq!(pmx_plant_set_state(p, s.as_ptr(), 6), pmx_status::PMX_OK);
        let m = [s[0], s[1], s[2], s[3]];
        assert_eq!(pmx_controller_reset(h, m.as_ptr()), pmx_status::PMX_OK);
        (h, p, m)
    }
}
