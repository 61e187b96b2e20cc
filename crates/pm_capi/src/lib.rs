//! The C ABI of pm-axis (`libpm_axis.a`, `libpm_axis.so`, header `include/pm_axis.h` made by cbindgen):
//! the scenario configuration, the cascade (`AxisController`), the supervisor around it, the truth plant
//! and the simulated rig with its measuring chain and faults, as opaque handles for C and C++ programs on
//! a rig's own computer. A thin layer: argument checks, errors as status codes and texts, panics caught;
//! every formula is `pm_core`'s, so a C loop gives the numbers of the Python loop bit for bit.
//!
//! Rules every entry point keeps (docs/c_api.md): no panic crosses the ABI (`PMX_INTERNAL` with the
//! message in the handle's last error); a NULL handle or array is `PMX_NULL_ARGUMENT`; `*_free(NULL)`
//! does nothing; a short output buffer is `PMX_BUFFER_TOO_SMALL`; error texts are Python's, NUL-terminated
//! and truncated at a character boundary; a rejected call changes nothing. `*_step` allocates nothing,
//! takes no lock and makes no system call.
#![allow(unsafe_code)] // The C ABI: raw pointers from C; every unsafe block states why it is sound.
#![allow(non_camel_case_types)] // C names: pmx_config, pmx_status, ...

mod config;
mod controller;
mod ffi;
mod io;
mod learning;
mod plant;
mod rig;
mod runner;
mod runner_types;
mod supervisor;

pub use config::*;
pub use controller::*;
pub use ffi::pmx_status;
pub use io::*;
pub use learning::*;
pub use plant::*;
pub use rig::*;
pub use runner::*;
pub use supervisor::*;

/// The version of the C ABI, as `pmx_abi_version()` returns it: bumped on any incompatible change of a
/// function, type or struct layout (appending a field to a versioned out-struct is compatible).
pub const PMX_ABI_VERSION: u32 = 1;

/// The length of the plant state `(x_S, v_S, p_l, p_r, s_l, s_r)`, doubles.
pub const PMX_STATE_LEN: usize = 6;
const _: () = assert!(PMX_STATE_LEN == pm_core::plant::NX);

/// The length of a measurement `(x_S, v_S, p_l, p_r)`, doubles.
pub const PMX_MEASUREMENT_LEN: usize = 4;

/// The length of a command `(s_l, s_r)`, doubles.
pub const PMX_COMMAND_LEN: usize = 2;

/// The package version, NUL-terminated (the workspace version, as `pm-axis --version` prints it).
static VERSION: &str = concat!(env!("CARGO_PKG_VERSION"), "\0");

/// The package version (e.g. "0.1.0"), the same as `pm-axis --version` prints; a static string, never
/// freed.
#[no_mangle]
pub extern "C" fn pmx_version() -> *const std::ffi::c_char {
    VERSION.as_ptr().cast()
}

/// The version of the C ABI (`PMX_ABI_VERSION` of the header the library was built with); a program
/// compares it with the header's at start-up.
#[no_mangle]
pub extern "C" fn pmx_abi_version() -> u32 {
    PMX_ABI_VERSION
}
