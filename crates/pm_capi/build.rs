//! Gives `libpm_axis.so` the SONAME `libpm_axis.so.N`, N the C ABI's version (`PMX_ABI_VERSION` of
//! src/lib.rs, read from there: one place), so that a program links against the ABI it was built for and
//! a library of another ABI is refused by the dynamic loader.

use std::fs;

fn main() {
    println!("cargo:rerun-if-changed=src/lib.rs");
    let src = fs::read_to_string("src/lib.rs").unwrap_or_default();
    let abi = src
        .lines()
        .find_map(|l| l.trim().strip_prefix("pub const PMX_ABI_VERSION: u32 = "))
        .and_then(|rest| rest.trim_end_matches(';').trim().parse::<u32>().ok());
    let Some(abi) = abi else {
        println!("cargo:warning=PMX_ABI_VERSION not found in src/lib.rs: no SONAME");
        return;
    };
    if std::env::var("CARGO_CFG_TARGET_OS").as_deref() == Ok("linux") {
        println!("cargo:rustc-cdylib-link-arg=-Wl,-soname,libpm_axis.so.{abi}");
    }
}
