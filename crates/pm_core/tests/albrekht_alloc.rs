//! Evaluating a solved `pm_core::albrekht::PolynomialLaw` (feedback, value, gradient, HJB residual)
//! allocates nothing. The counting allocator counts only the allocations of the thread that armed it
//! (a thread-local flag and counter), so other test threads cannot disturb the count.
#![allow(clippy::unwrap_used)]

use pm_core::albrekht::{solve, Problem, Sparse, StateCost, MAX_STATES};
use pm_core::params::AxisModel;
use pm_core::pressure::{PressureLaw, PressureLoops, PressureOptions};
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

thread_local! {
    static ARMED: Cell<bool> = const { Cell::new(false) };
    static COUNT: Cell<usize> = const { Cell::new(0) };
}

/// The system allocator, counting the calls made by an armed thread.
struct PerThreadCounting;

fn note() {
    // `try_with`: thread-locals may be gone while a thread shuts down; const-initialised cells never
    // allocate.
    let _ = ARMED.try_with(|a| {
        if a.get() {
            let _ = COUNT.try_with(|c| c.set(c.get() + 1));
        }
    });
}

// SAFETY: every method forwards its arguments unchanged to the system allocator and returns its result;
// the counting only touches const-initialised thread-local cells and never allocates.
#[allow(unsafe_code)]
unsafe impl GlobalAlloc for PerThreadCounting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        note();
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        note();
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        note();
        // SAFETY: same contract as the caller's.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        note();
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: PerThreadCounting = PerThreadCounting;

/// Runs `f` with this thread's counter armed; returns its result and the allocator calls it made.
fn count<R>(f: impl FnOnce() -> R) -> (R, usize) {
    COUNT.with(|c| c.set(0));
    ARMED.with(|a| a.set(true));
    let r = f();
    ARMED.with(|a| a.set(false));
    (r, COUNT.with(|c| c.get()))
}

fn term(e: &[u8], c: f64) -> ([u8; MAX_STATES], f64) {
    let mut x = [0u8; MAX_STATES];
    x[..e.len()].copy_from_slice(e);
    (x, c)
}

#[test]
fn evaluation_allocates_nothing() {
    // n = 4, m = 2, degree 5, with nonlinear f and g.
    let f: Vec<Sparse> = vec![
        vec![term(&[0, 1, 0, 0], 1.0), term(&[2, 0, 0, 0], 0.2)],
        vec![
            term(&[1, 0, 0, 0], -1.0),
            term(&[3, 0, 0, 0], -0.3),
            term(&[0, 1, 1, 0], 0.1),
        ],
        vec![term(&[0, 0, 0, 1], 1.0)],
        vec![
            term(&[0, 0, 1, 0], -2.0),
            term(&[0, 0, 0, 1], -0.1),
            term(&[1, 0, 1, 0], 0.2),
        ],
    ];
    let g: Vec<Sparse> = vec![
        vec![],
        vec![],
        vec![term(&[0, 0, 0, 0], 1.0), term(&[1, 0, 0, 0], 0.1)],
        vec![],
        vec![],
        vec![],
        vec![],
        vec![term(&[0, 0, 0, 0], 1.0)],
    ];
    let mut q = vec![0.0; 16];
    for i in 0..4 {
        q[i * 4 + i] = 1.0;
    }
    let law = solve(
        &Problem {
            n: 4,
            m: 2,
            f,
            g,
            q: StateCost::Matrix(q),
            r: vec![1.0, 0.0, 0.0, 2.0],
        },
        5,
    )
    .unwrap();
    let x = [0.1, -0.2, 0.05, 0.3];
    let mut u = [0.0; 2];
    let mut grad = [0.0; 4];
    let (sum, calls) = count(|| {
        let mut s = 0.0;
        for k in 0..100 {
            let xs = x.map(|c| c * (1.0 + 0.01 * k as f64));
            law.eval(&xs, &mut u).unwrap();
            law.gradient(&xs, &mut grad).unwrap();
            s += u[0] + u[1] + grad[0] + law.value(&xs).unwrap() + law.hjb_residual(&xs).unwrap();
        }
        // Errors are values, without allocation either.
        s += law.eval(&[f64::NAN; 4], &mut u).map_or(1.0, |_| 0.0);
        s
    });
    assert!(sum.is_finite());
    assert_eq!(calls, 0, "evaluation made {calls} allocator calls");
    // The counter works: an allocation in an armed section is seen.
    let (v, calls) = count(|| vec![1.0; 8]);
    assert_eq!(v.len(), 8);
    assert!(calls >= 1);
}

#[test]
fn coupled_pressure_step_allocates_nothing() {
    let opts = PressureOptions {
        law: PressureLaw::Coupled {
            mean_bandwidth: 80.0,
            difference_bandwidth: 160.0,
        },
        ..PressureOptions::default()
    };
    let mut loops = PressureLoops::new(AxisModel::NOMINAL, opts).unwrap();
    let (spool, calls) = count(|| {
        let mut s = 0.0;
        for k in 0..200 {
            let t = k as f64 * 1e-3;
            let meas = [
                0.1 + 0.05 * t,
                0.05,
                3.9e5 + 1e3 * k as f64,
                4.2e5 - 5e2 * k as f64,
            ];
            let out = loops.step(meas, [4e5, 4.1e5], [1e4, -1e4]).unwrap();
            s += out[0].spool - out[1].spool;
        }
        // A bad measurement is an error value, without allocation, and changes nothing.
        s += loops
            .step([0.1, 0.0, f64::NAN, 4e5], [4e5, 4e5], [0.0, 0.0])
            .map_or(0.0, |_| 1.0);
        s
    });
    assert!(spool.is_finite());
    assert_eq!(
        calls, 0,
        "the coupled pressure step made {calls} allocator calls"
    );
}
