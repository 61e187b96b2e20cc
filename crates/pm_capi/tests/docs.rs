//! docs/c_api.md's generated sections are current: the status codes (`<!-- begin: c status -->`) and
//! every function with its contract (`<!-- begin: c functions -->`) come from include/pm_axis.h's doc
//! comments. `PMX_BLESS=1 cargo test -p pm_capi --test docs` rewrites them; the rest of the page is
//! hand-written. Every exported function is documented.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::fmt::Write;
use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// The header's items: (doc text, declaration) in order.
fn items(header: &str) -> Vec<(String, String)> {
    let mut out = Vec::new();
    let mut lines = header.lines().peekable();
    while let Some(l) = lines.next() {
        if l.trim_start() != "/**" {
            continue;
        }
        let mut doc = Vec::new();
        for l in lines.by_ref() {
            let t = l.trim_start();
            if t == "*/" {
                break;
            }
            doc.push(
                t.strip_prefix("* ")
                    .unwrap_or(t.trim_start_matches('*'))
                    .to_string(),
            );
        }
        let decl = lines.next().unwrap_or_default().trim().to_string();
        out.push((doc.join("\n"), decl));
    }
    out
}

/// The "# Safety" part of a Rust doc is for Rust readers; C readers get the rest.
fn contract(doc: &str) -> String {
    let mut s = String::new();
    let mut safety = false;
    for l in doc.lines() {
        if l.starts_with("# Safety") {
            safety = true;
            s.push_str("\n*Pointers:* ");
            continue;
        }
        if safety {
            s.push_str(l.trim());
            s.push(' ');
        } else {
            s.push_str(l);
            s.push('\n');
        }
    }
    s.trim_end().to_string()
}

fn status_section(items: &[(String, String)]) -> String {
    let mut s = String::from("| code | value | meaning |\n| --- | ---: | --- |\n");
    for (doc, decl) in items {
        if let Some((name, v)) = decl.trim_end_matches(',').split_once(" = ") {
            if name.starts_with("PMX_") && !decl.starts_with("#define") {
                writeln!(s, "| `{name}` | {v} | {} |", doc.replace('\n', " ")).unwrap();
            }
        }
    }
    s
}

fn functions_section(items: &[(String, String)]) -> String {
    let mut s = String::new();
    let mut group = "";
    for (doc, decl) in items {
        if !decl.contains('(') || decl.starts_with('#') {
            continue;
        }
        let name = decl
            .split('(')
            .next()
            .unwrap()
            .split_whitespace()
            .last()
            .unwrap();
        let name = name.trim_start_matches('*');
        let g = match name.split('_').nth(1).unwrap_or("") {
            "config" => "Configs",
            "controller" => "The controller",
            "supervisor" | "reason" | "safe" => "The supervisor",
            "plant" => "The plant",
            "rig" => "The simulated rig",
            _ => "Versions",
        };
        if g != group {
            writeln!(s, "### {g}\n").unwrap();
            group = g;
        }
        writeln!(
            s,
            "#### `{name}`\n\n```c\n{decl}\n```\n\n{}\n",
            contract(doc)
        )
        .unwrap();
    }
    s
}

fn replace_section(page: &str, tag: &str, body: &str) -> String {
    let begin = format!("<!-- begin: {tag} -->\n");
    let i = page
        .find(&begin)
        .unwrap_or_else(|| panic!("docs/c_api.md lacks {begin:?}"))
        + begin.len();
    let j = i + page[i..].find("<!-- end -->").expect("no end marker");
    format!("{}{}{}", &page[..i], body, &page[j..])
}

#[test]
fn c_api_page_is_current() {
    let header = std::fs::read_to_string(root().join("include/pm_axis.h")).unwrap();
    let items = items(&header);
    let path = root().join("docs/c_api.md");
    let page = std::fs::read_to_string(&path).unwrap();
    let fresh = replace_section(&page, "c status", &status_section(&items));
    let fresh = replace_section(&fresh, "c functions", &functions_section(&items));
    if std::env::var_os("PMX_BLESS").is_some() {
        std::fs::write(&path, &fresh).unwrap();
        return;
    }
    assert!(
        page == fresh,
        "docs/c_api.md is stale: run PMX_BLESS=1 cargo test -p pm_capi --test docs"
    );
}

#[test]
fn every_function_has_a_contract() {
    let header = std::fs::read_to_string(root().join("include/pm_axis.h")).unwrap();
    let documented: Vec<_> = items(&header).into_iter().map(|(_, d)| d).collect();
    for l in header.lines() {
        if l.contains("pmx_") && l.contains('(') && !l.starts_with(' ') && !l.starts_with('/') {
            assert!(
                documented.iter().any(|d| d == l.trim()),
                "{l} has no doc comment"
            );
        }
    }
}
