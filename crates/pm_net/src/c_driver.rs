//! Drivers in C: `pmx_io`, the versioned struct of callbacks that is the runner's IO driver interface in
//! the C ABI (include/pm_axis.h), [`CIo`], a checked `pmx_io` as the runner's `Io`, and [`NativeIo`],
//! a driver loaded from a shared library that exports
//!
//! ```c
//! int32_t pmx_driver_open(const char *config, pmx_io *out, char *err, size_t err_len);
//! ```
//!
//! (0 = `PMX_OK`; `config` is the driver's own text; on failure `err` holds the message), for
//! `pm_axis.NativeIO`: the runner then calls the driver from its thread, without the GIL.
//!
//! Real-time rules for a driver: `read` and `write` are called from the runner's loop thread, once per
//! cycle each, in that order; they must not block longer than the period allows, allocate, or take locks
//! shared with a thread of lower priority. `read` writes the four doubles of the measurement (a NaN for
//! a reading that did not come: the supervisor treats it as a sensor dropout) and returns 0 (`PMX_OK`);
//! any other value ends the run in the safe stop. `close` is called once, when the runner is freed.
#![allow(unsafe_code)] // The C driver interface: callbacks and pointers from C; every unsafe block says why.

use pm_core::error::{Error, Result};
use pm_core::runner::Io;
use std::ffi::{c_char, c_void, CStr, CString};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

/// The version of `pmx_io` this header describes (`pmx_io.version`).
pub const PMX_IO_VERSION: u32 = 1;

type ReadFn = unsafe extern "C" fn(user: *mut c_void, measurement: *mut f64) -> i32;
type WriteFn = unsafe extern "C" fn(user: *mut c_void, command: *const f64) -> i32;

/// An IO driver: the plant side of the runner's loop. Fill every field (zero what you do not use); the
/// runner copies the struct and owns the driver from `pmx_runner_new` on (it calls `close` when it is
/// freed; if `pmx_runner_new` fails, the driver stays the caller's). The callbacks return `PMX_OK` (0)
/// or another `pmx_status`. Real-time rules: `read` and `write` are called from the runner's loop
/// thread, once per cycle each, in that order; they must not block longer than the period allows,
/// allocate, or take locks shared with a thread of lower priority. A reading that did not come is NaN
/// (the supervisor treats it as a sensor dropout); a status other than `PMX_OK` ends the run in the safe
/// stop, with a last write of closed valves.
#[repr(C)]
#[derive(Debug, Clone, Copy)]
#[allow(non_camel_case_types)]
pub struct pmx_io {
    /// `PMX_IO_VERSION`.
    pub version: u32,
    /// True if the loop must keep to the wall clock (hardware; a simulation in real time).
    pub paced: bool,
    /// The period the driver requires, s (0: none; else the runner's period must equal it).
    pub period: f64,
    /// Passed to every callback.
    pub user: *mut c_void,
    /// Reads the measurement `(x_S, v_S, p_l, p_r)` into `measurement` (4 doubles). Required.
    pub read: Option<unsafe extern "C" fn(user: *mut c_void, measurement: *mut f64) -> i32>,
    /// Applies the spool commands `(s_l, s_r)` (2 doubles, each in [-1, 1]) until the next write.
    /// Required.
    pub write: Option<unsafe extern "C" fn(user: *mut c_void, command: *const f64) -> i32>,
    /// Releases the driver (called once, by `pmx_runner_free`). Optional (NULL: nothing to release).
    pub close: Option<unsafe extern "C" fn(user: *mut c_void)>,
    /// The driver's own clock, s (monotonic), for a driver that owns the clock: its `read` returns with
    /// each sample of its hardware, and the runner times the loop by this clock instead of sleeping.
    /// Optional (NULL: the runner's clock).
    pub now: Option<unsafe extern "C" fn(user: *mut c_void) -> f64>,
}

/// Why a `pmx_io` is refused: a NULL callback, or another field's value (the message names the field).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Refusal {
    /// A required callback is NULL.
    Null(&'static str),
    /// The version or the period.
    Invalid(&'static str),
}

/// A checked `pmx_io` as the runner's `Io`.
pub struct CIo {
    io: pmx_io,
    read: ReadFn,
    write: WriteFn,
    /// Set once the runner owns the driver: only then does dropping this close it.
    owned: Arc<AtomicBool>,
    /// The last time of the driver's clock, ns (a non-finite or earlier reading keeps it).
    last_now: u64,
}

// SAFETY: the driver's contract (docs/c_api.md): its callbacks are called from the runner's loop thread,
// one call at a time, and `user` belongs to the runner from `pmx_runner_new` on.
unsafe impl Send for CIo {}

impl CIo {
    /// The driver `io`, checked: its version, its callbacks, its period. It closes the driver when
    /// dropped only after `owned` is set (a runner that is refused leaves the driver to the caller).
    pub fn new(io: &pmx_io, owned: Arc<AtomicBool>) -> std::result::Result<Self, Refusal> {
        if io.version != PMX_IO_VERSION {
            return Err(Refusal::Invalid(
                "io.version: must be PMX_IO_VERSION (a driver of another header)",
            ));
        }
        let read = io.read.ok_or(Refusal::Null("io.read: must not be NULL"))?;
        let write = io
            .write
            .ok_or(Refusal::Null("io.write: must not be NULL"))?;
        if !(io.period.is_finite() && io.period >= 0.0) {
            return Err(Refusal::Invalid("io.period: must be finite and >= 0 s"));
        }
        Ok(CIo {
            io: *io,
            read,
            write,
            owned,
            last_now: 0,
        })
    }
}

impl Io for CIo {
    fn read(&mut self) -> Result<[f64; 4]> {
        let mut m = [f64::NAN; 4];
        // SAFETY: the driver's contract: `read` writes 4 doubles into `m`.
        let s = unsafe { (self.read)(self.io.user, m.as_mut_ptr()) };
        if s == 0 {
            Ok(m)
        } else {
            Err(Error::Solver {
                reason: "pmx_io: the driver's read failed",
            })
        }
    }

    fn write(&mut self, command: [f64; 2]) -> Result<()> {
        // SAFETY: the driver's contract: `write` reads 2 doubles.
        let s = unsafe { (self.write)(self.io.user, command.as_ptr()) };
        if s == 0 {
            Ok(())
        } else {
            Err(Error::Solver {
                reason: "pmx_io: the driver's write failed",
            })
        }
    }

    fn paced(&self) -> bool {
        self.io.paced
    }

    fn period(&self) -> Option<f64> {
        (self.io.period > 0.0).then_some(self.io.period)
    }

    fn now_ns(&mut self) -> Option<u64> {
        let now = self.io.now?;
        // SAFETY: the driver's contract: `now` reads its clock.
        let t = unsafe { now(self.io.user) };
        if t.is_finite() && t >= 0.0 {
            self.last_now = self.last_now.max((t * 1e9) as u64);
        }
        Some(self.last_now)
    }
}

impl Drop for CIo {
    fn drop(&mut self) {
        if let (Some(close), true) = (self.io.close, self.owned.load(Ordering::Acquire)) {
            // SAFETY: the driver's contract: `close` is called once, here.
            unsafe { close(self.io.user) };
        }
    }
}

/// The constructor a driver library exports.
type OpenFn = unsafe extern "C" fn(*const c_char, *mut pmx_io, *mut c_char, usize) -> i32;

/// A driver loaded from a shared library: the library stays loaded for as long as the driver lives.
pub struct NativeIo {
    io: Option<CIo>,
    lib: *mut c_void,
}

// SAFETY: as `CIo`; the library handle is only closed, once, in `drop`.
unsafe impl Send for NativeIo {}

fn dl_error() -> String {
    // SAFETY: dlerror returns NULL or a NUL-terminated string owned by the loader.
    let e = unsafe { libc::dlerror() };
    if e.is_null() {
        "unknown error".into()
    } else {
        // SAFETY: as above.
        unsafe { CStr::from_ptr(e) }.to_string_lossy().into_owned()
    }
}

impl NativeIo {
    /// Loads the shared library at `path` and opens its driver with `config` (`pmx_driver_open`).
    /// Errors are messages naming the library.
    pub fn open(path: &str, config: &str) -> std::result::Result<Self, String> {
        let c_path = CString::new(path).map_err(|_| format!("{path}: a NUL in the path"))?;
        let c_config = CString::new(config).map_err(|_| "config: a NUL in the text".to_string())?;
        // SAFETY: a NUL-terminated path; RTLD_NOW resolves every symbol before the run.
        let lib = unsafe { libc::dlopen(c_path.as_ptr(), libc::RTLD_NOW | libc::RTLD_LOCAL) };
        if lib.is_null() {
            return Err(format!("{path}: cannot load it: {}", dl_error()));
        }
        let close_lib = |msg: String| {
            // SAFETY: `lib` came from dlopen and is closed once, here, on this failure path.
            unsafe { libc::dlclose(lib) };
            msg
        };
        // SAFETY: `lib` is a loaded library; the symbol's name is NUL-terminated.
        let sym = unsafe { libc::dlsym(lib, c"pmx_driver_open".as_ptr()) };
        if sym.is_null() {
            return Err(close_lib(format!(
                "{path}: exports no pmx_driver_open (see docs/runner.md)"
            )));
        }
        // SAFETY: the documented signature of `pmx_driver_open`.
        let open: OpenFn = unsafe { std::mem::transmute::<*mut c_void, OpenFn>(sym) };
        let mut io = std::mem::MaybeUninit::<pmx_io>::zeroed();
        let mut err = [0 as c_char; 512];
        // SAFETY: a NUL-terminated config, a writable pmx_io and 512 writable bytes.
        let s = unsafe {
            open(
                c_config.as_ptr(),
                io.as_mut_ptr(),
                err.as_mut_ptr(),
                err.len(),
            )
        };
        if s != 0 {
            err[err.len() - 1] = 0;
            // SAFETY: NUL-terminated (set above).
            let msg = unsafe { CStr::from_ptr(err.as_ptr()) }
                .to_string_lossy()
                .into_owned();
            return Err(close_lib(format!(
                "{path}: pmx_driver_open failed (status {s}): {msg}"
            )));
        }
        // SAFETY: filled by the driver on success (zeroed before: NULL callbacks are refused below).
        let io = unsafe { io.assume_init() };
        match CIo::new(&io, Arc::new(AtomicBool::new(true))) {
            Ok(c) => Ok(NativeIo { io: Some(c), lib }),
            Err(Refusal::Null(m) | Refusal::Invalid(m)) => {
                if let Some(close) = io.close {
                    // SAFETY: the driver it opened, refused: closed once, here.
                    unsafe { close(io.user) };
                }
                Err(close_lib(format!("{path}: {m}")))
            }
        }
    }
}

impl Io for NativeIo {
    fn read(&mut self) -> Result<[f64; 4]> {
        match &mut self.io {
            Some(io) => io.read(),
            None => Err(Error::Solver {
                reason: "NativeIO: closed",
            }),
        }
    }

    fn write(&mut self, command: [f64; 2]) -> Result<()> {
        match &mut self.io {
            Some(io) => io.write(command),
            None => Err(Error::Solver {
                reason: "NativeIO: closed",
            }),
        }
    }

    fn paced(&self) -> bool {
        self.io.as_ref().is_some_and(Io::paced)
    }

    fn period(&self) -> Option<f64> {
        self.io.as_ref().and_then(Io::period)
    }

    fn now_ns(&mut self) -> Option<u64> {
        self.io.as_mut().and_then(Io::now_ns)
    }
}

impl Drop for NativeIo {
    fn drop(&mut self) {
        // The driver first (its code is in the library), then the library.
        drop(self.io.take());
        // SAFETY: `lib` came from dlopen and is closed once, here.
        unsafe { libc::dlclose(self.lib) };
    }
}
