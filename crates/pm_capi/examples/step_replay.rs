//! The Rust side of benches/c/step_replay.c: the same `nominal` controller and the same 4000 recorded
//! measurements, replayed through `AxisController::step` (what `pmx_controller_step` wraps); prints the
//! median time per step over the replays. `cargo run --release -p pm_capi --example step_replay [ROUNDS]`.
#![allow(unsafe_code, clippy::expect_used, clippy::unwrap_used, missing_docs)] // records through the C ABI

use pm_axis::*;
use std::hint::black_box;
use std::ptr::null_mut;
use std::time::Instant;

const N: usize = 4000;
const DT: f64 = 1e-3;

fn main() {
    let rounds: usize = std::env::args()
        .nth(1)
        .and_then(|a| a.parse().ok())
        .filter(|&r| (1..=10000).contains(&r))
        .unwrap_or(61);
    let mut c = null_mut();
    let mut meas = vec![[0.0; 4]; N];
    // SAFETY: valid pointers and lengths; the handles live until the end of main.
    unsafe {
        assert_eq!(
            pmx_config_builtin(c"nominal".as_ptr(), &mut c, null_mut(), 0),
            pmx_status::PMX_OK
        );
        let (mut h, mut p) = (null_mut(), null_mut());
        pmx_controller_new(c, &mut h, null_mut(), 0);
        pmx_plant_new(c, &mut p, null_mut(), 0);
        let mut s = [0.0; 6];
        let mut u = [0.0; 2];
        pmx_controller_start_state(h, s.as_mut_ptr(), 6);
        pmx_plant_set_state(p, s.as_ptr(), 6);
        pmx_controller_reset(h, s.as_ptr());
        for (k, m) in meas.iter_mut().enumerate() {
            pmx_plant_state(p, s.as_mut_ptr(), 6);
            *m = [s[0], s[1], s[2], s[3]];
            pmx_controller_step(h, k as f64 * DT, m.as_ptr(), u.as_mut_ptr());
            pmx_plant_step(p, u[0], u[1], DT);
        }
        pmx_controller_free(h);
        pmx_plant_free(p);
    }
    // SAFETY: `c` is live here.
    let mut ctrl = axis_controller(unsafe { &*c }).unwrap();
    let mut per_step = Vec::with_capacity(rounds);
    let mut sink = 0.0;
    for _ in 0..rounds {
        ctrl.reset(meas[0]).unwrap();
        let t0 = Instant::now();
        for (k, m) in meas.iter().enumerate() {
            let u = ctrl.step(black_box(k as f64 * DT), black_box(*m)).unwrap();
            sink += u[0];
        }
        per_step.push(t0.elapsed().as_secs_f64() / N as f64);
    }
    per_step.sort_by(f64::total_cmp);
    println!(
        "AxisController::step from Rust: median {:.1} ns per step over {rounds} replays of {N} steps (checksum {sink:.6})",
        1e9 * per_step[rounds / 2]
    );
    // SAFETY: freed once.
    unsafe { pmx_config_free(c) };
}
