//! Shared counting global allocator of the allocation tests (included with `mod`). Including this
//! module installs [`Counting`] as the test binary's global allocator; [`measure`] counts the
//! allocations, reallocations and frees made while a closure runs (on any thread: keep one test
//! function a binary, the test harness allocates in other threads otherwise).
#![allow(dead_code)]

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

/// The system allocator, counting its calls while [`measure`] runs.
pub struct Counting;

static ACTIVE: AtomicBool = AtomicBool::new(false);
static ALLOCS: AtomicUsize = AtomicUsize::new(0);
static REALLOCS: AtomicUsize = AtomicUsize::new(0);
static FREES: AtomicUsize = AtomicUsize::new(0);

fn count(counter: &AtomicUsize) {
    if ACTIVE.load(Ordering::Relaxed) {
        counter.fetch_add(1, Ordering::Relaxed);
    }
}

// SAFETY: every method forwards its arguments unchanged to the system allocator and returns its result,
// so `Counting` keeps `System`'s contract; the counting touches only atomics and never allocates.
#[allow(unsafe_code)]
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count(&ALLOCS);
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        count(&ALLOCS);
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count(&REALLOCS);
        // SAFETY: same contract as the caller's.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        count(&FREES);
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// What [`measure`] counted.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Counts {
    /// Calls of `alloc` and `alloc_zeroed`.
    pub allocs: usize,
    /// Calls of `realloc`.
    pub reallocs: usize,
    /// Calls of `dealloc`.
    pub frees: usize,
}

impl Counts {
    /// (allocs, reallocs, frees).
    pub fn tuple(self) -> (usize, usize, usize) {
        (self.allocs, self.reallocs, self.frees)
    }
}

/// Runs `f` and returns its result with the allocator calls counted while it ran (only then).
pub fn measure<R>(f: impl FnOnce() -> R) -> (R, Counts) {
    ALLOCS.store(0, Ordering::SeqCst);
    REALLOCS.store(0, Ordering::SeqCst);
    FREES.store(0, Ordering::SeqCst);
    ACTIVE.store(true, Ordering::SeqCst);
    let r = f();
    ACTIVE.store(false, Ordering::SeqCst);
    let counts = Counts {
        allocs: ALLOCS.load(Ordering::SeqCst),
        reallocs: REALLOCS.load(Ordering::SeqCst),
        frees: FREES.load(Ordering::SeqCst),
    };
    (r, counts)
}

/// The control workload of the tests: exactly one allocation, one reallocation and one free (a vector
/// grown past its capacity, then dropped), for checking that [`measure`] does count.
pub fn alloc_realloc_free() {
    let mut v = std::hint::black_box(Vec::<f64>::with_capacity(4));
    v.extend_from_slice(&[1.0; 64]);
    drop(std::hint::black_box(v));
}
