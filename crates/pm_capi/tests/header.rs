//! include/pm_axis.h is what cbindgen makes of this crate (with cbindgen.toml): a failing test names
//! the first differing line. `PMX_BLESS=1 cargo test -p pm_capi --test header` rewrites it. Every
//! exported name starts with `pmx_` / `PMX_`.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::path::Path;

fn generate() -> String {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR"));
    let cfg = cbindgen::Config::from_file(dir.join("cbindgen.toml")).unwrap();
    let mut b = cbindgen::Builder::new().with_config(cfg);
    // lib.rs and the modules it declares.
    b = b.with_src(dir.join("src/lib.rs"));
    // The driver interface (`pmx_io`) is pm_net's, shared with the Python `NativeIO`.
    b = b.with_src(dir.join("../pm_net/src/c_driver.rs"));
    let mut out = Vec::new();
    b.generate().unwrap().write(&mut out);
    String::from_utf8(out).unwrap()
}

fn header_path() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../include/pm_axis.h")
}

#[test]
fn committed_header_is_what_cbindgen_makes() {
    let fresh = generate();
    if std::env::var_os("PMX_BLESS").is_some() {
        std::fs::write(header_path(), &fresh).unwrap();
        return;
    }
    let committed = std::fs::read_to_string(header_path()).unwrap_or_default();
    if committed != fresh {
        let line = committed
            .lines()
            .zip(fresh.lines())
            .position(|(a, b)| a != b)
            .unwrap_or(committed.lines().count().min(fresh.lines().count()));
        panic!(
            "include/pm_axis.h is stale (first difference at line {}): run PMX_BLESS=1 cargo test -p pm_capi --test header",
            line + 1
        );
    }
}

#[test]
fn every_exported_name_has_the_prefix() {
    let h = generate();
    for line in h.lines() {
        let l = line.trim_start();
        let name = if let Some(r) = l.strip_prefix("#define ") {
            r.split_whitespace().next()
        } else if let Some(r) = l.strip_prefix("typedef struct ") {
            r.split_whitespace().next()
        } else if let Some(r) = l.strip_prefix("typedef enum ") {
            r.split_whitespace().next()
        } else if l.contains('(')
            // A function pointer member of a struct (indented) is not an exported name.
            && !line.starts_with(' ')
            && !l.starts_with('*')
            && !l.starts_with("/*")
            && !l.starts_with("//")
        {
            l.split('(')
                .next()
                .and_then(|s| s.split_whitespace().last())
                .map(|s| s.trim_start_matches('*'))
        } else {
            None
        };
        if let Some(n) = name {
            if n == "PM_AXIS_H" || n == "{" {
                continue;
            }
            assert!(
                n.starts_with("pmx_") || n.starts_with("PMX_"),
                "{n} in {line:?} lacks the pmx_/PMX_ prefix"
            );
        }
    }
    assert!(h.contains("pmx_status pmx_controller_step("));
}
