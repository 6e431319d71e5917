//! Repository rules that a reviewer would otherwise check by hand:
//! no ignored tests, every example graph named by a test, every Rust source
//! file opening with a `//!` line that says what it is, and `docs/nodes.md`
//! up to date with the registry.

use std::path::{Path, PathBuf};

/// Directories scanned for Rust sources (relative to the root).
const SOURCE_DIRS: &[&str] = &["crates", "tests", "benches", "xtask", "examples"];

fn walk(dir: &Path, ext: &str, out: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else { return };
    for e in entries.flatten() {
        let p = e.path();
        let name = p.file_name().and_then(|n| n.to_str()).unwrap_or_default();
        if p.is_dir() {
            if name != "target" && !name.starts_with('.') {
                walk(&p, ext, out);
            }
        } else if p.extension().and_then(|x| x.to_str()) == Some(ext) {
            out.push(p);
        }
    }
}

/// Every `.rs` file of the workspace, sorted.
pub fn rust_sources(root: &Path) -> Vec<PathBuf> {
    let mut v = Vec::new();
    for d in SOURCE_DIRS {
        walk(&root.join(d), "rs", &mut v);
    }
    v.sort();
    v
}

/// Example graphs: `graphs/*.ron` and `examples/*/graphs/*.ron`.
pub fn graph_files(root: &Path) -> Vec<PathBuf> {
    let mut v = Vec::new();
    walk(&root.join("graphs"), "ron", &mut v);
    let mut ex = Vec::new();
    walk(&root.join("examples"), "ron", &mut ex);
    v.extend(ex.into_iter().filter(|p| p.parent().and_then(|d| d.file_name()).and_then(|n| n.to_str()) == Some("graphs")));
    v.sort();
    v
}

fn is_test_source(root: &Path, p: &Path) -> bool {
    p.strip_prefix(root).map(|r| r.components().any(|c| c.as_os_str() == "tests")).unwrap_or(false)
}

/// Every rule violation, one line each, with the file.
pub fn check(root: &Path) -> Vec<String> {
    let mut problems = Vec::new();
    let sources = rust_sources(root);
    // Spelled in two pieces so this file does not match itself.
    let ignore_attr = concat!("#[", "ignore");
    let mut test_text = String::new();
    for p in &sources {
        let rel = p.strip_prefix(root).unwrap_or(p).display().to_string();
        let Ok(text) = std::fs::read_to_string(p) else {
            problems.push(format!("{rel}: not readable as UTF-8"));
            continue;
        };
        if !text.starts_with("//!") {
            problems.push(format!("{rel}: the file must start with a `//!` line saying what it is"));
        }
        for (i, line) in text.lines().enumerate() {
            if line.trim_start().starts_with(ignore_attr) {
                problems.push(format!("{rel}:{}: ignored test (the ignore attribute); gate slow cases with an environment variable instead", i + 1));
            }
        }
        if is_test_source(root, p) {
            test_text.push_str(&text);
        }
    }
    for g in graph_files(root) {
        let name = g.file_name().and_then(|n| n.to_str()).unwrap_or_default();
        if !test_text.contains(name) {
            problems.push(format!("{}: no test names this graph (every example graph is exercised by a test)", g.strip_prefix(root).unwrap_or(&g).display()));
        }
    }
    let md = root.join("docs").join("nodes.md");
    if std::fs::read_to_string(&md).ok().as_deref() != Some(crate::nodes_markdown().as_str()) {
        problems.push(format!("docs/nodes.md is missing or stale; regenerate it with `{}`", crate::DOCS_COMMAND));
    }
    problems
}
