//! Shared counting global allocator of the allocation tests (included with `mod`). Including this
//! module installs [`Counting`] as the test binary's global allocator; [`measure`] counts the
//! allocations, reallocations and frees that the calling thread makes while a closure runs. The counters
//! are thread-local, so the test harness's other threads (and other tests running in parallel) are never
//! counted: the counts do not depend on the machine's load.
#![allow(dead_code)]

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

/// The system allocator, counting the calls of the thread inside [`measure`].
pub struct Counting;

/// Per-thread counters: (active, allocs, reallocs, frees). `const`-initialised `Cell`s: touching them
/// never allocates, so the allocator may use them.
struct Counters {
    active: Cell<bool>,
    allocs: Cell<usize>,
    reallocs: Cell<usize>,
    frees: Cell<usize>,
}

thread_local! {
    static COUNTERS: Counters = const {
        Counters {
            active: Cell::new(false),
            allocs: Cell::new(0),
            reallocs: Cell::new(0),
            frees: Cell::new(0),
        }
    };
}

fn count(pick: fn(&Counters) -> &Cell<usize>) {
    // `try_with`: during thread teardown the thread-local may be gone; such calls are not counted.
    let _ = COUNTERS.try_with(|c| {
        if c.active.get() {
            let n = pick(c);
            n.set(n.get() + 1);
        }
    });
}

// SAFETY: every method forwards its arguments unchanged to the system allocator and returns its result,
// so `Counting` keeps `System`'s contract; the counting touches only atomics and never allocates.
#[allow(unsafe_code)]
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count(|c| &c.allocs);
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        count(|c| &c.allocs);
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count(|c| &c.reallocs);
        // SAFETY: same contract as the caller's.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        count(|c| &c.frees);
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

/// Runs `f` and returns its result with the calling thread's allocator calls counted while it ran (only
/// then, and only on this thread).
pub fn measure<R>(f: impl FnOnce() -> R) -> (R, Counts) {
    COUNTERS.with(|c| {
        c.allocs.set(0);
        c.reallocs.set(0);
        c.frees.set(0);
        c.active.set(true);
    });
    let r = f();
    let counts = COUNTERS.with(|c| {
        c.active.set(false);
        Counts {
            allocs: c.allocs.get(),
            reallocs: c.reallocs.get(),
            frees: c.frees.get(),
        }
    });
    (r, counts)
}

/// The control workload of the tests: exactly one allocation, one reallocation and one free (a vector
/// grown past its capacity, then dropped), for checking that [`measure`] does count.
pub fn alloc_realloc_free() {
    let mut v = std::hint::black_box(Vec::<f64>::with_capacity(4));
    v.extend_from_slice(&[1.0; 64]);
    drop(std::hint::black_box(v));
}
