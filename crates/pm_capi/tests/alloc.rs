//! The real-time calls allocate nothing, through the C ABI: `pmx_controller_step`,
//! `pmx_supervisor_step` (also on garbage measurements), the rejected steps with their errors,
//! `*_last_error`, `pmx_supervisor_status`, `pmx_plant_step`, `pmx_rig_measure` / `pmx_rig_advance`,
//! counted per thread by pm_core's counting allocator.
#![allow(unsafe_code, clippy::unwrap_used, clippy::expect_used, clippy::panic)] // calls through the C ABI

#[path = "../../pm_core/tests/alloc_counter/mod.rs"]
mod alloc_counter;
mod common;

use alloc_counter::{alloc_realloc_free, measure};
use common::*;
use pm_axis::pmx_status::*;
use pm_axis::*;
use std::ffi::c_char;

#[test]
fn the_counter_counts() {
    let ((), n) = measure(alloc_realloc_free);
    assert_eq!(n.tuple(), (1, 1, 1));
}

#[test]
fn steps_allocate_nothing_through_the_abi() {
    let c = builtin("nominal");
    let (h, p, m0) = started(c);
    let sv = supervisor(c);
    let rg = rig(c);
    let mut buf = [0 as c_char; 128];
    // SAFETY: live handles, arrays of the right lengths.
    unsafe {
        assert_eq!(pmx_supervisor_reset(sv, m0.as_ptr()), PMX_OK);
        let mut m = [0.0; 4];
        assert_eq!(pmx_rig_measure(rg, m.as_mut_ptr()), PMX_OK);
        let mut rep: pmx_supervisor_report = std::mem::zeroed();
        let (status, n) = measure(|| {
            let mut s = [0.0; 6];
            let (mut cmd, mut cs, mut cr) = ([0.0; 2], [0.0; 2], [0.0; 2]);
            let mut bad = 0;
            for k in 0..2000u32 {
                let t = f64::from(k) * 1e-3;
                pmx_plant_state(p, s.as_mut_ptr(), 6);
                let y = [s[0], s[1], s[2], s[3]];
                if pmx_controller_step(h, t, y.as_ptr(), cmd.as_mut_ptr()) != PMX_OK {
                    bad += 1;
                }
                pmx_plant_step(p, cmd[0], cmd[1], 1e-3);
                let garbage = [y[0], f64::NAN, y[2], if k % 7 == 0 { 1e9 } else { y[3] }];
                let ys = if k % 50 < 5 { garbage } else { y };
                pmx_supervisor_step(sv, t, ys.as_ptr(), cs.as_mut_ptr());
                pmx_rig_measure(rg, m.as_mut_ptr());
                pmx_rig_advance(rg, cr.as_ptr());
                cr = cmd;
                // A rejected step and its message.
                let nan = [f64::NAN; 4];
                pmx_controller_step(h, t + 1e-3, nan.as_ptr(), cmd.as_mut_ptr());
                pmx_controller_last_error(h, buf.as_mut_ptr(), buf.len());
                pmx_controller_step(h, t, y.as_ptr(), cmd.as_mut_ptr());
                pmx_controller_last_error(h, buf.as_mut_ptr(), buf.len());
                rep.size = std::mem::size_of::<pmx_supervisor_report>();
                pmx_supervisor_status(sv, &mut rep);
            }
            bad
        });
        assert_eq!(status, 0, "valid steps failed");
        assert_eq!(n.tuple(), (0, 0, 0), "allocations in the real-time calls");
        assert!(rep.level_max >= 2, "the garbage was detected");
    }
}
