//! The C ABI's cost: `pmx_controller_step` (through `extern "C"`, with its NULL checks, panic guard and
//! error store) against the `AxisController::step` it wraps, on the same controller (`nominal`) fed the
//! same recorded closed-loop measurements. One iteration replays the whole 4 s recording (4000 steps,
//! NMPC samples included); the reset at its start is untimed. Per-step figures: the medians / 4000.
//! Run the two in alternation (`cargo bench -p pm_benches --bench capi`, several times) and compare
//! the medians.
#![allow(unsafe_code, clippy::expect_used, clippy::unwrap_used, missing_docs)] // calls through the C ABI

use criterion::{criterion_group, criterion_main, Criterion};
use pm_axis::*;
use std::hint::black_box;
use std::ptr::null_mut;
use std::time::{Duration, Instant};

const N: usize = 4000;
const DT: f64 = 1e-3;

/// The nominal config and its closed-loop measurements over N samples (plant through the ABI).
fn setup() -> (*mut pmx_config, Vec<[f64; 4]>) {
    let mut c = null_mut();
    // SAFETY: valid pointers; the handles are freed here or live for the bench.
    unsafe {
        assert_eq!(
            pmx_config_builtin(c"nominal".as_ptr(), &mut c, null_mut(), 0),
            pmx_status::PMX_OK
        );
        let (mut h, mut p) = (null_mut(), null_mut());
        assert_eq!(
            pmx_controller_new(c, &mut h, null_mut(), 0),
            pmx_status::PMX_OK
        );
        assert_eq!(pmx_plant_new(c, &mut p, null_mut(), 0), pmx_status::PMX_OK);
        let mut s = [0.0; 6];
        pmx_controller_start_state(h, s.as_mut_ptr(), 6);
        pmx_plant_set_state(p, s.as_ptr(), 6);
        pmx_controller_reset(h, s.as_ptr());
        let mut meas = Vec::with_capacity(N);
        let mut u = [0.0; 2];
        for k in 0..N {
            pmx_plant_state(p, s.as_mut_ptr(), 6);
            let m = [s[0], s[1], s[2], s[3]];
            meas.push(m);
            assert_eq!(
                pmx_controller_step(h, k as f64 * DT, m.as_ptr(), u.as_mut_ptr()),
                pmx_status::PMX_OK
            );
            pmx_plant_step(p, u[0], u[1], DT);
        }
        pmx_controller_free(h);
        pmx_plant_free(p);
        (c, meas)
    }
}

fn capi(c: &mut Criterion) {
    let (cfg, meas) = setup();
    let mut g = c.benchmark_group("capi");
    g.sample_size(30).measurement_time(Duration::from_secs(6));

    // SAFETY: `cfg` is live until the end of this function.
    let mut rust = axis_controller(unsafe { &*cfg }).unwrap();
    g.bench_function("AxisController::step x4000", |b| {
        b.iter_custom(|iters| {
            let mut total = Duration::ZERO;
            for _ in 0..iters {
                rust.reset(meas[0]).unwrap();
                let t0 = Instant::now();
                for (k, m) in meas.iter().enumerate() {
                    black_box(
                        rust.step(black_box(k as f64 * DT), black_box(*m))
                            .expect("valid step"),
                    );
                }
                total += t0.elapsed();
            }
            total
        });
    });

    let mut h = null_mut();
    // SAFETY: valid pointers; `h` lives until it is freed below.
    unsafe {
        assert_eq!(
            pmx_controller_new(cfg, &mut h, null_mut(), 0),
            pmx_status::PMX_OK
        )
    };
    g.bench_function("pmx_controller_step x4000", |b| {
        b.iter_custom(|iters| {
            let mut total = Duration::ZERO;
            let mut u = [0.0; 2];
            for _ in 0..iters {
                // SAFETY: a live handle; 4- and 2-double arrays.
                unsafe { pmx_controller_reset(h, meas[0].as_ptr()) };
                let t0 = Instant::now();
                for (k, m) in meas.iter().enumerate() {
                    // SAFETY: as above.
                    let s = unsafe {
                        pmx_controller_step(
                            black_box(h),
                            black_box(k as f64 * DT),
                            black_box(m.as_ptr()),
                            u.as_mut_ptr(),
                        )
                    };
                    assert!(s == pmx_status::PMX_OK);
                    black_box(u);
                }
                total += t0.elapsed();
            }
            total
        });
    });
    g.finish();
    // SAFETY: live handles, freed once.
    unsafe {
        pmx_controller_free(h);
        pmx_config_free(cfg);
    }
}

criterion_group!(benches, capi);
criterion_main!(benches);
