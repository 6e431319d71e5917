//! Repository rules that a reviewer would otherwise check by hand:
//! no ignored tests, every example graph named by a test, every Rust source
//! file opening with a `//!` line that says what it is, `docs/nodes.md`
//! up to date with the registry ([`check`]), and the size limits of the
//! library sources ([`size_limits`]).
//!
//! **Size limits.** In `crates/*/src`, no file over [`MAX_FILE_LINES`] lines and
//! no function over [`MAX_FN_LINES`] lines, counted from the line of its `fn`
//! to the line of its closing brace, unless a comment line starting with
//! [`ONE_PIECE`] and saying why is the first line of its body or stands among
//! the comments and attributes right above its signature:
//!
//! ```text
//! fn assemble(...) {
//!     // One piece: the stamp order is the pattern order, and splitting it hides that.
//!     ...
//! }
//! ```

use std::fmt;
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

/// Longest source file allowed in `crates/*/src`, lines.
pub const MAX_FILE_LINES: usize = 700;
/// Longest function allowed in `crates/*/src` without the exemption, lines.
pub const MAX_FN_LINES: usize = 120;
/// The start of the comment line that exempts a long function (a reason must follow).
pub const ONE_PIECE: &str = "// One piece:";

/// A source file or function over its size limit.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Violation {
    /// Relative to the root.
    pub path: PathBuf,
    /// 1-based; the `fn` line of a function, 1 for a file.
    pub line: usize,
    pub limit: Limit,
}

#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Limit {
    FileLines(usize),
    FnLines { name: String, lines: usize },
}

impl fmt::Display for Violation {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let path = self.path.display();
        match &self.limit {
            Limit::FileLines(n) => write!(f, "{path}: {n} lines (at most {MAX_FILE_LINES}); split the file by the ideas it holds"),
            Limit::FnLines { name, lines } => write!(f, "{path}:{}: fn `{name}` is {lines} lines (at most {MAX_FN_LINES}); split it, or say why it must be one piece in a `{ONE_PIECE}` comment", self.line),
        }
    }
}

/// Every file and function of `crates/*/src` over its limit, in path order.
pub fn size_limits(root: &Path) -> Vec<Violation> {
    let mut sources = Vec::new();
    walk(&root.join("crates"), "rs", &mut sources);
    sources.sort();
    let mut out = Vec::new();
    for p in sources {
        let rel = p.strip_prefix(root).unwrap_or(&p).to_path_buf();
        // crates/<crate>/src/...: the library and binary sources, not tests or benches.
        if rel.components().nth(2).map(|c| c.as_os_str()) != Some("src".as_ref()) {
            continue;
        }
        let Ok(text) = std::fs::read_to_string(&p) else { continue };
        let n = text.lines().count();
        if n > MAX_FILE_LINES {
            out.push(Violation { path: rel.clone(), line: 1, limit: Limit::FileLines(n) });
        }
        for f in long_functions(&text) {
            out.push(Violation { path: rel.clone(), line: f.start_line, limit: Limit::FnLines { lines: f.lines(), name: f.name } });
        }
    }
    out
}

/// One function with a body, as the scanner sees it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct FnSpan {
    pub name: String,
    /// 1-based lines of the `fn` keyword and of the closing brace.
    pub start_line: usize,
    pub end_line: usize,
    /// Carries the [`ONE_PIECE`] comment with a reason.
    pub one_piece: bool,
}

impl FnSpan {
    pub fn lines(&self) -> usize {
        self.end_line - self.start_line + 1
    }
}

/// The functions of `text` over [`MAX_FN_LINES`] without the exemption.
pub fn long_functions(text: &str) -> Vec<FnSpan> {
    functions(text).into_iter().filter(|f| f.lines() > MAX_FN_LINES && !f.one_piece).collect()
}

/// Every function with a body in Rust source `text` (nested ones too), found
/// by brace matching on the code with comments and literals blanked out. A
/// declaration without a body (`fn f();`) and `fn(...)` pointer types are not
/// functions here.
pub fn functions(text: &str) -> Vec<FnSpan> {
    let code = code_only(text);
    let lines: Vec<&str> = text.lines().collect();
    let mut line_of = Vec::with_capacity(code.len());
    let mut line = 1;
    for &ch in &code {
        line_of.push(line);
        if ch == '\n' {
            line += 1;
        }
    }
    let is_ident = |ch: char| ch.is_alphanumeric() || ch == '_';
    let mut out = Vec::new();
    for i in 0..code.len() {
        let keyword = code[i] == 'f' && code.get(i + 1) == Some(&'n') && (i == 0 || !is_ident(code[i - 1]));
        if !keyword || !code.get(i + 2).is_some_and(|c| c.is_whitespace()) {
            continue;
        }
        let mut j = i + 2;
        while j < code.len() && code[j].is_whitespace() {
            j += 1;
        }
        let name_start = j;
        while j < code.len() && is_ident(code[j]) {
            j += 1;
        }
        if j == name_start || code[name_start].is_ascii_digit() {
            continue;
        }
        let name: String = code[name_start..j].iter().collect();
        let Some((open, close)) = body(&code, j) else { continue };
        let (start_line, open_line) = (line_of[i], line_of[open]);
        out.push(FnSpan { name, start_line, end_line: line_of[close], one_piece: one_piece(&lines, start_line, open_line) });
    }
    out
}

/// The indices of the body's braces of a function whose signature continues at
/// `from`: the first `{` outside parentheses and brackets (a `;` there first
/// means no body; `[u8; 4]` holds one inside brackets) and its match.
fn body(code: &[char], from: usize) -> Option<(usize, usize)> {
    let mut depth = 0i32;
    let mut k = from;
    let open = loop {
        match *code.get(k)? {
            '(' | '[' => depth += 1,
            ')' | ']' => depth -= 1,
            ';' if depth == 0 => return None,
            '{' if depth == 0 => break k,
            _ => {}
        }
        k += 1;
    };
    let mut braces = 0usize;
    for (k, &ch) in code.iter().enumerate().skip(open) {
        if ch == '{' {
            braces += 1;
        } else if ch == '}' {
            braces -= 1;
            if braces == 0 {
                return Some((open, k));
            }
        }
    }
    None
}

/// Whether the function at 1-based `fn_line`, whose body opens on `open_line`,
/// carries the exemption: on the first non-blank line after the opening brace,
/// or among the comment and attribute lines right above the signature.
fn one_piece(lines: &[&str], fn_line: usize, open_line: usize) -> bool {
    let marked = |l: &str| l.trim_start().strip_prefix(ONE_PIECE).is_some_and(|why| !why.trim().is_empty());
    let first_in_body = lines.iter().skip(open_line).find(|l| !l.trim().is_empty());
    if first_in_body.is_some_and(|l| marked(l)) {
        return true;
    }
    lines[..fn_line - 1].iter().rev().take_while(|l| {
        let t = l.trim_start();
        t.starts_with("//") || t.starts_with("#[")
    }).any(|l| marked(l))
}

/// `text` with every comment and string, byte-string, raw-string and char
/// literal replaced by spaces (newlines kept), so braces and `fn` are only seen
/// in code.
fn code_only(text: &str) -> Vec<char> {
    let chars: Vec<char> = text.chars().collect();
    let mut out = chars.clone();
    let mut i = 0;
    while i < chars.len() {
        match literal_end(&chars, i) {
            Some(end) => {
                for ch in &mut out[i..end] {
                    if *ch != '\n' {
                        *ch = ' ';
                    }
                }
                i = end;
            }
            None => i += 1,
        }
    }
    out
}

/// The end (exclusive) of the comment or literal that starts at `i`, if one does.
fn literal_end(c: &[char], i: usize) -> Option<usize> {
    let at = |k: usize| c.get(k).copied();
    let after_ident = i > 0 && (c[i - 1].is_alphanumeric() || c[i - 1] == '_');
    match c[i] {
        '/' if at(i + 1) == Some('/') => Some((i..c.len()).find(|&k| c[k] == '\n').unwrap_or(c.len())),
        '/' if at(i + 1) == Some('*') => {
            // Block comments nest in Rust.
            let (mut depth, mut k) = (0usize, i);
            while k < c.len() {
                if c[k] == '/' && at(k + 1) == Some('*') {
                    depth += 1;
                    k += 2;
                } else if c[k] == '*' && at(k + 1) == Some('/') {
                    depth -= 1;
                    k += 2;
                    if depth == 0 {
                        return Some(k);
                    }
                } else {
                    k += 1;
                }
            }
            Some(c.len())
        }
        '"' => Some(string_end(c, i + 1)),
        'b' if !after_ident && at(i + 1) == Some('"') => Some(string_end(c, i + 2)),
        'r' | 'b' if !after_ident => {
            // r"..", r#".."#, br"..", br#".."#: no escapes, ends at a quote and as many hashes.
            let mut k = if c[i] == 'b' { i + 1 } else { i };
            if at(k) != Some('r') {
                return None;
            }
            k += 1;
            let hashes = (k..c.len()).take_while(|&h| c[h] == '#').count();
            k += hashes;
            if at(k) != Some('"') {
                return None;
            }
            k += 1;
            while k < c.len() {
                if c[k] == '"' && (1..=hashes).all(|h| at(k + h) == Some('#')) {
                    return Some(k + 1 + hashes);
                }
                k += 1;
            }
            Some(c.len())
        }
        // A char literal ('x', '\n', '\u{..}'); a lifetime or label ('a) is code.
        '\'' if at(i + 1) == Some('\\') => Some((i + 3..c.len()).find(|&k| c[k] == '\'').map_or(c.len(), |k| k + 1)),
        '\'' if at(i + 2) == Some('\'') => Some(i + 3),
        _ => None,
    }
}

/// The end (exclusive) of a string whose body starts at `k` (escapes skipped).
fn string_end(c: &[char], mut k: usize) -> usize {
    while k < c.len() {
        match c[k] {
            '\\' => k += 2,
            '"' => return k + 1,
            _ => k += 1,
        }
    }
    c.len()
}
