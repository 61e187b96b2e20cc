//! What every entry point shares: the status codes, panics caught, the last error of a handle, error
//! texts written into C buffers (NUL-terminated, truncated at a character boundary), reads and writes of
//! C arrays after their NULL and length checks.

use std::ffi::c_char;
use std::fmt::{self, Display, Write};
use std::panic::{catch_unwind, AssertUnwindSafe};

/// The result of a call.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum pmx_status {
    /// Success.
    PMX_OK = 0,
    /// A bad argument, configuration value, measurement or time; the message names it.
    PMX_INVALID_INPUT = 1,
    /// A NULL handle, array or output pointer where one is required.
    PMX_NULL_ARGUMENT = 2,
    /// A numerical failure that valid input should not produce.
    PMX_SOLVER_FAILED = 3,
    /// An output array shorter than the result (the length needed is the documented one).
    PMX_BUFFER_TOO_SMALL = 4,
    /// A bug in the library (a caught panic); the message says where. Free the handle.
    PMX_INTERNAL = 99,
}

pub use pmx_status::*;

/// The status of a core error.
pub fn status_of(e: &pm_core::Error) -> pmx_status {
    match e {
        pm_core::Error::InvalidInput { .. } => PMX_INVALID_INPUT,
        pm_core::Error::Solver { .. } => PMX_SOLVER_FAILED,
        pm_core::Error::Cancelled => PMX_INTERNAL,
    }
}

/// The last error of a handle. `Core` and `Static` are `Copy` and allocate nothing, so a failing step
/// stores its error without allocating; `Text` only on the paths that allocate anyway (a panic, a
/// constructor).
#[derive(Debug, Clone, Default)]
pub enum LastError {
    /// No error yet, or the last call succeeded.
    #[default]
    None,
    /// A core error (its text is Python's).
    Core(pm_core::Error),
    /// A binding-level message.
    Static(&'static str),
    /// A buffer shorter than needed: the argument and the length needed.
    Short(&'static str, usize, usize),
    /// A caught panic's message.
    Text(String),
}

impl Display for LastError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            LastError::None => Ok(()),
            LastError::Core(e) => e.fmt(f),
            LastError::Static(s) => f.write_str(s),
            LastError::Short(what, need, got) => {
                write!(
                    f,
                    "{what}: buffer too small: needs {need} doubles, got {got}"
                )
            }
            LastError::Text(s) => f.write_str(s),
        }
    }
}

/// A failed call: its status and message.
#[derive(Debug, Clone)]
pub struct Failure(pub pmx_status, pub LastError);

impl From<pm_core::Error> for Failure {
    fn from(e: pm_core::Error) -> Self {
        Failure(status_of(&e), LastError::Core(e))
    }
}

/// A NULL argument `what` ("measurement: must not be NULL").
pub fn null(what: &'static str) -> Failure {
    Failure(PMX_NULL_ARGUMENT, LastError::Static(what))
}

/// The message of a caught panic.
fn panic_text(payload: &(dyn std::any::Any + Send)) -> String {
    let msg = payload
        .downcast_ref::<&str>()
        .map(|s| (*s).to_string())
        .or_else(|| payload.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "unknown panic".to_string());
    format!("internal error (a bug in libpm_axis; free the handle): {msg}")
}

/// Runs `f`, turning a panic into `PMX_INTERNAL` with its message. The happy path allocates nothing.
pub fn catch<R>(f: impl FnOnce() -> Result<R, Failure>) -> Result<R, Failure> {
    match catch_unwind(AssertUnwindSafe(f)) {
        Ok(r) => r,
        Err(p) => Err(Failure(PMX_INTERNAL, LastError::Text(panic_text(&*p)))),
    }
}

/// Runs `f` and returns its value, or `fallback` if it panics (the functions without a status).
pub fn catch_or<R>(fallback: R, f: impl FnOnce() -> R) -> R {
    catch_unwind(AssertUnwindSafe(f)).unwrap_or(fallback)
}

/// A `fmt::Write` into a C buffer of `len` bytes: copies what fits with room for the NUL (cut at a
/// character boundary), counts every byte of the whole text.
struct CBuf<'a> {
    buf: &'a mut [u8],
    at: usize,
    full: bool,
    total: usize,
}

impl Write for CBuf<'_> {
    fn write_str(&mut self, s: &str) -> fmt::Result {
        self.total += s.len();
        if self.full {
            return Ok(());
        }
        let room = self.buf.len().saturating_sub(1 + self.at);
        let mut n = s.len().min(room);
        while !s.is_char_boundary(n) {
            n -= 1;
        }
        self.buf[self.at..self.at + n].copy_from_slice(&s.as_bytes()[..n]);
        self.at += n;
        self.full = n < s.len();
        Ok(())
    }
}

/// Writes `msg` into the C buffer `buf` of `len` bytes, NUL-terminated and truncated to fit (nothing
/// when `buf` is NULL or `len` is 0), and returns the length of the whole text without the NUL (as
/// `snprintf`). Allocates nothing.
///
/// # Safety
/// `buf` is NULL or points to `len` writable bytes.
pub unsafe fn write_text(msg: &dyn Display, buf: *mut c_char, len: usize) -> usize {
    let mut w = if buf.is_null() || len == 0 {
        CBuf {
            buf: &mut [],
            at: 0,
            full: true,
            total: 0,
        }
    } else {
        // SAFETY: the caller guarantees `len` writable bytes at `buf`, which is not NULL.
        let buf = unsafe { std::slice::from_raw_parts_mut(buf.cast::<u8>(), len) };
        CBuf {
            buf,
            at: 0,
            full: false,
            total: 0,
        }
    };
    // A `Display` of ours never fails; a failure would only shorten the text.
    let _ = write!(w, "{msg}");
    if !w.buf.is_empty() {
        w.buf[w.at] = 0;
    }
    w.total
}

/// Copies `N` doubles from the C array `p` (`what` names it in the NULL error).
///
/// # Safety
/// `p` is NULL or points to `N` readable doubles.
pub unsafe fn read_array<const N: usize>(
    p: *const f64,
    what: &'static str,
) -> Result<[f64; N], Failure> {
    if p.is_null() {
        return Err(null(what));
    }
    let mut out = [0.0; N];
    // SAFETY: `p` is not NULL and the caller guarantees N readable doubles; `out` is a distinct local.
    unsafe { std::ptr::copy_nonoverlapping(p, out.as_mut_ptr(), N) };
    Ok(out)
}

/// Copies `src` into the C array `p` of `len` doubles: `PMX_NULL_ARGUMENT` for NULL,
/// `PMX_BUFFER_TOO_SMALL` (naming the length needed) for `len < src.len()`.
///
/// # Safety
/// `p` is NULL or points to `len` writable doubles.
pub unsafe fn write_array(
    src: &[f64],
    p: *mut f64,
    len: usize,
    what: &'static str,
    null_what: &'static str,
) -> Result<(), Failure> {
    if p.is_null() {
        return Err(null(null_what));
    }
    if len < src.len() {
        return Err(Failure(
            PMX_BUFFER_TOO_SMALL,
            LastError::Short(what, src.len(), len),
        ));
    }
    // SAFETY: `p` is not NULL, has `len >= src.len()` writable doubles (caller), and cannot overlap
    // `src`, which is ours.
    unsafe { std::ptr::copy_nonoverlapping(src.as_ptr(), p, src.len()) };
    Ok(())
}

/// Writes the versioned out-struct `v` (a `repr(C)` struct whose first field is its `size`, a `usize`)
/// into `out`: the first `min(out->size, sizeof)` bytes, then `out->size` set to that count. A caller
/// built against an older, shorter struct gets the fields it knows.
///
/// # Safety
/// `T` is such a struct; `out` is NULL or has `out->size` writable bytes.
pub unsafe fn write_versioned<T: Copy>(v: &T, out: *mut T) -> Result<(), Failure> {
    if out.is_null() {
        return Err(null("out: must not be NULL"));
    }
    // SAFETY: `out` is not NULL and its leading `usize` (the size) is readable (caller); read
    // unaligned, the struct being the caller's.
    let size = unsafe { out.cast::<usize>().read_unaligned() };
    if size < std::mem::size_of::<usize>() {
        return Err(Failure(
            PMX_INVALID_INPUT,
            LastError::Static("out->size: must be set to the struct's sizeof"),
        ));
    }
    let n = size.min(std::mem::size_of::<T>());
    // SAFETY: `out` has `size >= n` writable bytes (caller); `v` is ours, `n <= sizeof(T)` bytes, and
    // does not overlap `out`. Then the leading `usize` is set to `n`.
    unsafe {
        std::ptr::copy_nonoverlapping(std::ptr::from_ref(v).cast::<u8>(), out.cast::<u8>(), n);
        out.cast::<usize>().write_unaligned(n);
    }
    Ok(())
}

/// What every handle holds besides its core object: the error of the last call that changes it and
/// whether a panic left the object in doubt. Only the calls that change the handle (`call_mut`, through a
/// `&mut`) write either: a read-only call (`call_ref`, `read`, `last_error_of`) writes nothing, so that
/// read-only calls may run in several threads at once (never beside a call that changes the handle).
pub struct Handle<T> {
    /// The core object.
    pub inner: T,
    last: LastError,
    poisoned: bool,
}

impl<T> Handle<T> {
    /// A handle of `inner`, no error yet.
    pub fn new(inner: T) -> Self {
        Handle {
            inner,
            last: LastError::None,
            poisoned: false,
        }
    }

    /// Stores the result of a call that changes the handle: `PMX_OK` clears the last error, a failure
    /// stores it (allocation free unless it carries a panic's text); a panic poisons the handle.
    fn settle(&mut self, res: Result<(), Failure>) -> pmx_status {
        match res {
            Ok(()) => {
                // The old error dropped; `None` and the `Copy` variants own nothing.
                self.last = LastError::None;
                PMX_OK
            }
            Err(Failure(status, e)) => {
                if status == PMX_INTERNAL {
                    self.poisoned = true;
                }
                self.last = e;
                status
            }
        }
    }

    /// Writes the last error into `buf` (see `write_text`). Reads only.
    ///
    /// # Safety
    /// `buf` is NULL or `len` writable bytes.
    pub unsafe fn last_error(&self, buf: *mut c_char, len: usize) -> usize {
        // SAFETY: forwarded from the caller's guarantee.
        unsafe { write_text(&self.last, buf, len) }
    }
}

/// Runs `f` on the object of the handle `h` (NULL: `PMX_NULL_ARGUMENT`; poisoned: `PMX_INTERNAL`),
/// panics caught, the result stored as the handle's last error.
///
/// After a panic the handle answers `PMX_INTERNAL` and keeps the panic's message as its last error.
pub fn call_mut<T>(
    h: Option<&mut Handle<T>>,
    f: impl FnOnce(&mut T) -> Result<(), Failure>,
) -> pmx_status {
    let Some(h) = h else {
        return PMX_NULL_ARGUMENT;
    };
    if h.poisoned {
        return PMX_INTERNAL;
    }
    let res = catch(|| f(&mut h.inner));
    h.settle(res)
}

/// `call_mut` for the calls that only read the object: they write nothing, not even the last error (a
/// failed read reports by its status alone; `*_last_error` keeps the error of the last call that
/// changed the handle).
pub fn call_ref<T>(h: Option<&Handle<T>>, f: impl FnOnce(&T) -> Result<(), Failure>) -> pmx_status {
    let Some(h) = h else {
        return PMX_NULL_ARGUMENT;
    };
    if h.poisoned {
        return PMX_INTERNAL;
    }
    match catch(|| f(&h.inner)) {
        Ok(()) => PMX_OK,
        Err(Failure(status, _)) => status,
    }
}

/// A value read from the object of the handle `h`, or `fallback` for NULL, a poisoned handle or a panic.
pub fn read<T, R>(h: Option<&Handle<T>>, fallback: R, f: impl FnOnce(&T) -> R) -> R {
    match h {
        Some(h) if !h.poisoned => catch_or(fallback, || f(&h.inner)),
        _ => fallback,
    }
}

/// The last error of the handle `h` into `buf` (0 and "" for NULL).
///
/// # Safety
/// `buf` is NULL or `len` writable bytes.
pub unsafe fn last_error_of<T>(h: Option<&Handle<T>>, buf: *mut c_char, len: usize) -> usize {
    match h {
        // SAFETY: `buf` as the caller guarantees.
        Some(h) => catch_or(0, || unsafe { h.last_error(buf, len) }),
        // SAFETY: `buf` as the caller guarantees.
        None => unsafe { write_text(&"", buf, len) },
    }
}

/// Writes a constructor's result: the handle into `*out` (NULL on failure) and the message into `err`.
///
/// # Safety
/// `out` is NULL or a writable pointer; `err` is NULL or points to `err_len` writable bytes.
pub unsafe fn construct<T>(
    out: *mut *mut T,
    err: *mut c_char,
    err_len: usize,
    make: impl FnOnce() -> Result<T, Failure>,
) -> pmx_status {
    let res = if out.is_null() {
        Err(null("out: must not be NULL"))
    } else {
        catch(make)
    };
    match res {
        Ok(v) => {
            // SAFETY: `out` is not NULL and writable (caller); it receives a fresh Box's pointer that the
            // matching `*_free` takes back.
            unsafe { *out = Box::into_raw(Box::new(v)) };
            // SAFETY: `err` is NULL or `err_len` writable bytes (caller).
            unsafe { write_text(&"", err, err_len) };
            PMX_OK
        }
        Err(Failure(status, e)) => {
            if !out.is_null() {
                // SAFETY: as above.
                unsafe { *out = std::ptr::null_mut() };
            }
            // SAFETY: `err` is NULL or `err_len` writable bytes (caller).
            unsafe { write_text(&e, err, err_len) };
            status
        }
    }
}

/// Frees a handle made by `construct` (nothing for NULL).
///
/// # Safety
/// `h` is NULL or a pointer from `construct::<T>` not freed before.
pub unsafe fn free<T>(h: *mut T) {
    if !h.is_null() {
        // SAFETY: `h` came from `Box::into_raw` in `construct` and is freed once (caller). A panic in a
        // destructor is caught so it cannot cross the ABI.
        let b = unsafe { Box::from_raw(h) };
        let _ = catch_unwind(AssertUnwindSafe(move || drop(b)));
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::panic, clippy::unwrap_used)]
    use super::*;

    #[test]
    fn a_panic_becomes_internal_with_its_message() {
        let r: Result<(), Failure> = catch(|| panic!("boom"));
        let Err(Failure(s, e)) = r else {
            panic!("not caught")
        };
        assert_eq!(s, PMX_INTERNAL);
        assert!(e.to_string().ends_with("boom"), "{e}");
    }

    #[test]
    fn texts_are_truncated_at_a_character_boundary_and_terminated() {
        let mut buf = [0x7f_u8 as c_char; 6];
        // SAFETY: `buf` has 6 writable bytes.
        let n = unsafe { write_text(&"ab\u{e9}cd", buf.as_mut_ptr(), 4) };
        assert_eq!(n, 6);
        assert_eq!(&buf[..4], &[b'a' as c_char, b'b' as c_char, 0, 0x7f]);
        // SAFETY: `buf` has 6 writable bytes.
        let n = unsafe { write_text(&"abc", buf.as_mut_ptr(), 1) };
        assert_eq!((n, buf[0]), (3, 0));
    }
}
