//! The layers of `pm_core`, checked: every file of `crates/pm_core/src` uses only modules of its own layer
//! or of a layer below it, and no files import each other, directly or around a ring.
//!
//! The layer table is read from `docs/architecture.md` (the one place it is written down): the rows between
//! `<!-- begin: rust layers -->` and `<!-- end -->`, bottom layer first, each naming its modules in
//! backticks in its second column. A use is any path through `crate::`, `super::`, `self::` or a child
//! module's name, in code (comments and string literals are skipped), test modules included.

#![allow(clippy::panic, clippy::unwrap_used, clippy::expect_used)]

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// A module path inside the crate, e.g. `["nmpc", "solver"]`; the crate root is `[]`.
type ModPath = Vec<String>;

fn src_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("src")
}

/// Every `.rs` file under `dir` with its module path.
fn files(dir: &Path, prefix: &ModPath, out: &mut BTreeMap<ModPath, PathBuf>) {
    let mut entries: Vec<_> = std::fs::read_dir(dir)
        .unwrap_or_else(|e| panic!("reading {}: {e}", dir.display()))
        .map(|e| e.map(|e| e.path()))
        .collect::<Result<_, _>>()
        .unwrap_or_else(|e| panic!("reading {}: {e}", dir.display()));
    entries.sort();
    for path in entries {
        let name = path
            .file_stem()
            .and_then(|s| s.to_str())
            .unwrap_or_default()
            .to_string();
        if path.is_dir() {
            let mut sub = prefix.clone();
            sub.push(name);
            files(&path, &sub, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            let mut module = prefix.clone();
            if name != "mod" && name != "lib" {
                module.push(name);
            }
            out.insert(module, path);
        }
    }
}

/// The code of a Rust file as tokens: identifiers, `::` and single punctuation characters, with comments,
/// string and character literals removed.
fn tokens(text: &str) -> Vec<String> {
    let c: Vec<char> = text.chars().collect();
    let mut out = Vec::new();
    let mut i = 0;
    while i < c.len() {
        let ch = c[i];
        let next = c.get(i + 1).copied().unwrap_or('\0');
        if ch == '/' && next == '/' {
            while i < c.len() && c[i] != '\n' {
                i += 1;
            }
        } else if ch == '/' && next == '*' {
            let mut depth = 0;
            while i < c.len() {
                if c[i] == '/' && c.get(i + 1) == Some(&'*') {
                    depth += 1;
                    i += 2;
                } else if c[i] == '*' && c.get(i + 1) == Some(&'/') {
                    depth -= 1;
                    i += 2;
                    if depth == 0 {
                        break;
                    }
                } else {
                    i += 1;
                }
            }
        } else if ch == 'r'
            && (next == '"' || next == '#')
            && !c.get(i.wrapping_sub(1)).is_some_and(|p| is_ident(*p))
        {
            // A raw string r"..." or r#"..."#.
            let mut j = i + 1;
            let mut hashes = 0;
            while c.get(j) == Some(&'#') {
                hashes += 1;
                j += 1;
            }
            if c.get(j) != Some(&'"') {
                out.push("r".into());
                i += 1;
                continue;
            }
            j += 1;
            loop {
                if j >= c.len() {
                    break;
                }
                if c[j] == '"' && (0..hashes).all(|k| c.get(j + 1 + k) == Some(&'#')) {
                    j += 1 + hashes;
                    break;
                }
                j += 1;
            }
            i = j;
        } else if ch == '"' {
            i += 1;
            while i < c.len() && c[i] != '"' {
                i += if c[i] == '\\' { 2 } else { 1 };
            }
            i += 1;
        } else if ch == '\'' {
            // A character literal ('a', '\n', '\u{..}') or a lifetime ('a).
            if next == '\\' {
                i += 2;
                while i < c.len() && c[i] != '\'' {
                    i += 1;
                }
                i += 1;
            } else if c.get(i + 2) == Some(&'\'') {
                i += 3;
            } else {
                i += 1;
                while i < c.len() && is_ident(c[i]) {
                    i += 1;
                }
            }
        } else if is_ident(ch) {
            let start = i;
            while i < c.len() && is_ident(c[i]) {
                i += 1;
            }
            out.push(c[start..i].iter().collect());
        } else if ch == ':' && next == ':' {
            out.push("::".into());
            i += 2;
        } else if ch.is_whitespace() {
            i += 1;
        } else {
            out.push(ch.to_string());
            i += 1;
        }
    }
    out
}

fn is_ident(c: char) -> bool {
    c.is_alphanumeric() || c == '_'
}

/// The module paths a file refers to, resolved against the crate's files: for each path, the longest
/// prefix that is a file's module.
fn uses(module: &ModPath, toks: &[String], modules: &BTreeSet<ModPath>) -> BTreeSet<ModPath> {
    let mut found = BTreeSet::new();
    // Inline modules (`mod tests { ... }`) nest inside the file's module.
    let mut inline: Vec<(String, usize)> = Vec::new();
    let mut depth = 0usize;
    let children: BTreeSet<&str> = modules
        .iter()
        .filter(|m| m.len() == module.len() + 1 && m.starts_with(module))
        .map(|m| m[m.len() - 1].as_str())
        .collect();
    let mut i = 0;
    while i < toks.len() {
        let t = toks[i].as_str();
        match t {
            "{" => depth += 1,
            "}" => {
                depth = depth.saturating_sub(1);
                if inline.last().is_some_and(|(_, d)| *d == depth) {
                    inline.pop();
                }
            }
            "mod" if toks.get(i + 2).is_some_and(|b| b == "{") => {
                inline.push((toks[i + 1].clone(), depth));
            }
            _ => {}
        }
        let here: ModPath = module
            .iter()
            .cloned()
            .chain(inline.iter().map(|(n, _)| n.clone()))
            .collect();
        let preceded_by_path = i > 0 && toks[i - 1] == "::";
        let base: Option<ModPath> = if preceded_by_path || toks.get(i + 1).is_none_or(|n| n != "::")
        {
            None
        } else if t == "crate" {
            Some(Vec::new())
        } else if t == "super" {
            Some(here[..here.len().saturating_sub(1)].to_vec())
        } else if t == "self" {
            Some(here.clone())
        } else if inline.is_empty() && children.contains(t) {
            Some(module.clone())
        } else {
            None
        };
        if let Some(base) = base {
            // Paths starting at a child name keep that name as their first segment.
            let start = if t == "crate" || t == "super" || t == "self" {
                i + 2
            } else {
                i
            };
            let mut paths = Vec::new();
            expand(toks, start, base, &mut paths);
            for p in paths {
                let target = (0..=p.len())
                    .rev()
                    .map(|n| p[..n].to_vec())
                    .find(|q| modules.contains(q));
                if let Some(target) = target {
                    if &target != module {
                        found.insert(target);
                    }
                }
            }
        }
        i += 1;
    }
    found
}

/// The full paths of a path or use tree starting at `toks[i]`, below `base`; `{a, b::c}` groups expand.
fn expand(toks: &[String], mut i: usize, mut base: ModPath, out: &mut Vec<ModPath>) -> usize {
    loop {
        match toks.get(i).map(String::as_str) {
            Some("{") => {
                i += 1;
                loop {
                    i = expand(toks, i, base.clone(), out);
                    match toks.get(i).map(String::as_str) {
                        Some(",") => i += 1,
                        Some("}") => return i + 1,
                        _ => return i,
                    }
                    if toks.get(i).is_some_and(|t| t == "}") {
                        return i + 1;
                    }
                }
            }
            Some("super") => {
                base.pop();
            }
            Some("self") => {}
            Some(t)
                if t.chars()
                    .next()
                    .is_some_and(|c| is_ident(c) && !c.is_ascii_digit()) =>
            {
                base.push(t.to_string())
            }
            _ => {
                out.push(base);
                return i;
            }
        }
        i += 1;
        if toks.get(i).is_some_and(|t| t == "::") {
            i += 1;
        } else {
            out.push(base);
            return i;
        }
    }
}

/// The layer table of docs/architecture.md: for each top-level module, its layer (0 at the bottom) and
/// the layer's name.
fn layer_table() -> BTreeMap<String, (usize, String)> {
    let doc = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs/architecture.md");
    let text =
        std::fs::read_to_string(&doc).unwrap_or_else(|e| panic!("reading {}: {e}", doc.display()));
    let begin = text
        .find("<!-- begin: rust layers -->")
        .expect("docs/architecture.md has no rust layer table");
    let rest = &text[begin..];
    let end = rest
        .find("<!-- end -->")
        .expect("the rust layer table has no end marker");
    let mut table = BTreeMap::new();
    let rows: Vec<&str> = rest[..end]
        .lines()
        .filter(|l| l.starts_with('|'))
        .skip(2)
        .collect();
    // The document lists the top layer first.
    for (layer, row) in rows.iter().rev().enumerate() {
        let cols: Vec<&str> = row.split('|').map(str::trim).collect();
        let name = cols[1].to_string();
        for m in cols[2].split('`').skip(1).step_by(2) {
            let prev = table.insert(m.to_string(), (layer, name.clone()));
            assert!(
                prev.is_none(),
                "module `{m}` is listed twice in the layer table"
            );
        }
    }
    table
}

/// `path` relative to the crate's `src` folder, e.g. `nmpc/mod.rs`.
fn rel(path: &Path) -> String {
    path.strip_prefix(src_dir())
        .unwrap_or(path)
        .display()
        .to_string()
}

/// Every file's uses, as file paths.
fn graph() -> (
    BTreeMap<ModPath, PathBuf>,
    BTreeMap<ModPath, BTreeSet<ModPath>>,
) {
    let mut all = BTreeMap::new();
    files(&src_dir(), &Vec::new(), &mut all);
    let modules: BTreeSet<ModPath> = all.keys().cloned().collect();
    let mut edges = BTreeMap::new();
    for (module, path) in &all {
        let text = std::fs::read_to_string(path)
            .unwrap_or_else(|e| panic!("reading {}: {e}", path.display()));
        edges.insert(module.clone(), uses(module, &tokens(&text), &modules));
    }
    (all, edges)
}

#[test]
fn every_module_is_in_the_layer_table_and_uses_only_layers_at_or_below_its_own() {
    let table = layer_table();
    let (files, edges) = graph();
    let mut bad = Vec::new();
    for module in files.keys().filter(|m| !m.is_empty()) {
        if !table.contains_key(&module[0]) {
            bad.push(format!(
                "{}: module `{}` is in no layer of docs/architecture.md",
                rel(&files[module]),
                module[0]
            ));
        }
    }
    for (from, tos) in &edges {
        let (Some(a), true) = (from.first().and_then(|m| table.get(m)), true) else {
            continue;
        };
        for to in tos {
            let Some(b) = to.first().and_then(|m| table.get(m)) else {
                continue;
            };
            if b.0 > a.0 {
                bad.push(format!(
                    "{} (layer `{}`) uses {} (layer `{}`, above it)",
                    rel(&files[from]),
                    a.1,
                    rel(&files[to]),
                    b.1
                ));
            }
        }
    }
    assert!(
        bad.is_empty(),
        "imports running up the layers:\n{}",
        bad.join("\n")
    );
}

#[test]
fn no_files_import_each_other_directly_or_around_a_ring() {
    let (files, edges) = graph();
    // Tarjan's strongly connected components: a component of more than one file is a circle.
    let nodes: Vec<&ModPath> = files.keys().collect();
    let index_of: BTreeMap<&ModPath, usize> =
        nodes.iter().enumerate().map(|(i, m)| (*m, i)).collect();
    let adj: Vec<Vec<usize>> = nodes
        .iter()
        .map(|m| edges[*m].iter().map(|t| index_of[t]).collect())
        .collect();
    let sccs = strongly_connected(&adj);
    let mut circles = Vec::new();
    for scc in sccs.iter().filter(|s| s.len() > 1) {
        let set: BTreeSet<usize> = scc.iter().copied().collect();
        let ring = shortest_ring(&adj, &set, *scc.iter().min().unwrap_or(&0));
        let names: Vec<String> = ring.iter().map(|&i| rel(&files[nodes[i]])).collect();
        circles.push(format!("  {} uses {}", names.join(" uses "), names[0]));
    }
    assert!(
        circles.is_empty(),
        "circles of imports:\n{}",
        circles.join("\n--\n")
    );
}

/// The shortest ring of uses from `start` back to it inside `set` (breadth-first).
fn shortest_ring(adj: &[Vec<usize>], set: &BTreeSet<usize>, start: usize) -> Vec<usize> {
    let mut prev: BTreeMap<usize, usize> = BTreeMap::new();
    let mut queue = std::collections::VecDeque::from([start]);
    while let Some(v) = queue.pop_front() {
        for &w in adj[v].iter().filter(|w| set.contains(w)) {
            if w == start {
                let mut ring = vec![v];
                while let Some(&p) = prev.get(ring.last().unwrap_or(&start)) {
                    ring.push(p);
                }
                ring.reverse();
                return ring;
            }
            if let std::collections::btree_map::Entry::Vacant(e) = prev.entry(w) {
                e.insert(v);
                queue.push_back(w);
            }
        }
    }
    vec![start]
}

fn strongly_connected(adj: &[Vec<usize>]) -> Vec<Vec<usize>> {
    struct State<'a> {
        adj: &'a [Vec<usize>],
        index: Vec<Option<usize>>,
        low: Vec<usize>,
        on_stack: Vec<bool>,
        stack: Vec<usize>,
        next: usize,
        out: Vec<Vec<usize>>,
    }
    fn visit(s: &mut State, v: usize) {
        s.index[v] = Some(s.next);
        s.low[v] = s.next;
        s.next += 1;
        s.stack.push(v);
        s.on_stack[v] = true;
        for &w in &s.adj[v] {
            match s.index[w] {
                None => {
                    visit(s, w);
                    s.low[v] = s.low[v].min(s.low[w]);
                }
                Some(iw) if s.on_stack[w] => s.low[v] = s.low[v].min(iw),
                _ => {}
            }
        }
        if Some(s.low[v]) == s.index[v] {
            let mut comp = Vec::new();
            while let Some(w) = s.stack.pop() {
                s.on_stack[w] = false;
                comp.push(w);
                if w == v {
                    break;
                }
            }
            s.out.push(comp);
        }
    }
    let n = adj.len();
    let mut s = State {
        adj,
        index: vec![None; n],
        low: vec![0; n],
        on_stack: vec![false; n],
        stack: Vec::new(),
        next: 0,
        out: Vec::new(),
    };
    for v in 0..n {
        if s.index[v].is_none() {
            visit(&mut s, v);
        }
    }
    s.out
}

#[test]
fn the_scanner_sees_every_kind_of_use_and_skips_comments_and_strings() {
    let modules: BTreeSet<ModPath> = [
        vec![],
        vec!["a".into()],
        vec!["a".into(), "b".into()],
        vec!["c".into()],
        vec!["d".into()],
    ]
    .into_iter()
    .collect();
    let text = r#"
        // use crate::c;
        /* crate::d::x */
        use crate::{c::Thing, a::b::{self, f}};
        let s = "crate::d::y";
        fn g<'a>(x: &'a str) -> char { 'x' }
        mod tests { use super::*; }
    "#;
    let found = uses(&vec!["a".into()], &tokens(text), &modules);
    let expect: BTreeSet<ModPath> = [vec!["c".into()], vec!["a".into(), "b".into()]]
        .into_iter()
        .collect();
    assert_eq!(found, expect);
    let child = uses(
        &vec!["a".into(), "b".into()],
        &tokens("use super::X; fn f() { crate::d::g() }"),
        &modules,
    );
    assert_eq!(
        child,
        [vec!["a".to_string()], vec!["d".to_string()]]
            .into_iter()
            .collect()
    );
    let parent = uses(&vec!["a".into()], &tokens("let y = b::z();"), &modules);
    assert_eq!(
        parent,
        [vec!["a".to_string(), "b".to_string()]]
            .into_iter()
            .collect()
    );
}
