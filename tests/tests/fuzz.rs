//! Issue 19 item 9: a mutation fuzz test of the loader, `check` and a short
//! `run`. Each case mutates a bundled graph (byte flips, token swaps, numbers
//! replaced by extreme values, deleted or duplicated lines, misspelled field
//! names; one to three of them) and runs the `phonate` binary on it as a
//! separate process with a time limit. Every case must exit 0, 1 or 2 (a
//! panic exits 101, an abort has no code), finish within the limit, and
//! write nothing outside `--out` (the case directory's tree is compared
//! before and after; a partial directory left beside `--out` counts, the
//! documented lock file `.out.lock` does not).
//!
//! CI runs [`DEFAULT_CASES`]; `PHONATE_FUZZ_CASES=2000` runs a longer sweep
//! and `PHONATE_FUZZ_SEED` another stream. The counts are printed (run with
//! `--nocapture` to see them).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use phonate_rng::{stream_seed, Xoshiro256};
use phonate_tests::*;

/// Cases in a CI run, two processes each: 6 s alone, 8 s inside the full
/// suite on the 2-core development machine (2000 cases: 70 s).
const DEFAULT_CASES: u64 = 300;

/// A process that takes longer hangs. A check is milliseconds and the run
/// simulates 2 ms, but a mutated sample rate makes those 2 ms long: the
/// largest extreme that still loads, 2³² Hz, is 8.6 million steps, which took
/// 35-55 s on this 2-core machine under load (seed 0's case 294, once the
/// graphs of issue 20 were in the corpus). The limit leaves that twice over.
const TIME_LIMIT: Duration = Duration::from_secs(120);

/// Simulated time of each run: a few hundred steps.
const RUN_DURATION_S: &str = "0.002";

/// Numbers that stress parsing and ranges: zero, signed zero, the extremes
/// and subnormals of f64, overflow to infinity, NaN, integer limits.
const EXTREMES: &[&str] = &["0", "-0.0", "1e308", "-1e308", "1e-308", "5e-324", "1e309", "NaN", "inf", "-1", "18446744073709551616", "4294967296", "1e15", "0.0", "-5"];

fn corpus() -> Vec<(String, Vec<u8>)> {
    let data = format!("{}/data/", repo_root().display());
    let mut v: Vec<(String, Vec<u8>)> = std::fs::read_dir(repo_root().join("graphs"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "ron"))
        .map(|p| {
            // The data files by absolute path, since the mutant lives elsewhere.
            let text = std::fs::read_to_string(&p).unwrap().replace("../data/", &data);
            (p.file_name().unwrap().to_string_lossy().into_owned(), text.into_bytes())
        })
        .collect();
    v.sort();
    v
}

fn pick(rng: &mut Xoshiro256, n: usize) -> usize {
    (rng.next_u64() % n.max(1) as u64) as usize
}

/// Byte ranges of the tokens: identifiers, numbers, strings, single punctuation.
fn tokens(t: &[u8]) -> Vec<(usize, usize)> {
    let mut v = Vec::new();
    let mut i = 0;
    while i < t.len() {
        let c = t[i];
        let start = i;
        if c.is_ascii_alphabetic() || c == b'_' {
            while i < t.len() && (t[i].is_ascii_alphanumeric() || t[i] == b'_') {
                i += 1;
            }
        } else if c.is_ascii_digit() || (c == b'-' && t.get(i + 1).is_some_and(u8::is_ascii_digit)) {
            i += 1;
            while i < t.len() && (t[i].is_ascii_alphanumeric() || t[i] == b'.' || t[i] == b'-' || t[i] == b'+') {
                i += 1;
            }
        } else if c == b'"' {
            i += 1;
            while i < t.len() && t[i] != b'"' {
                i += 1;
            }
            i = (i + 1).min(t.len());
        } else if c.is_ascii_whitespace() {
            i += 1;
            continue;
        } else {
            i += 1;
        }
        v.push((start, i));
    }
    v
}

fn splice(t: &[u8], (a, b): (usize, usize), with: &[u8]) -> Vec<u8> {
    [&t[..a], with, &t[b..]].concat()
}

/// One mutation of `t`, and its name for the histogram.
fn mutate(t: &[u8], rng: &mut Xoshiro256) -> (Vec<u8>, &'static str) {
    let toks = tokens(t);
    let numbers: Vec<(usize, usize)> = toks.iter().copied().filter(|&(a, _)| t[a].is_ascii_digit() || t[a] == b'-').collect();
    let fields: Vec<(usize, usize)> = toks.windows(2).filter(|w| t[w[0].0].is_ascii_alphabetic() && &t[w[1].0..w[1].1] == b":").map(|w| w[0]).collect();
    let lines: Vec<(usize, usize)> = {
        let mut v = Vec::new();
        let mut s = 0;
        for (i, &c) in t.iter().enumerate() {
            if c == b'\n' {
                v.push((s, i + 1));
                s = i + 1;
            }
        }
        v
    };
    match pick(rng, 6) {
        0 if !t.is_empty() => {
            let i = pick(rng, t.len());
            let set = b"()[]{}:,\"#.-0123456789eE \n\x00\xff";
            let c = if rng.next_f64() < 0.5 { set[pick(rng, set.len())] } else { rng.next_u64() as u8 };
            (splice(t, (i, i + 1), &[c]), "byte")
        }
        1 if toks.len() > 1 => {
            let (x, y) = (pick(rng, toks.len()), pick(rng, toks.len()));
            let (a, b) = (toks[x.min(y)], toks[x.max(y)]);
            if a == b {
                return (t.to_vec(), "swap");
            }
            let out = [&t[..a.0], &t[b.0..b.1], &t[a.1..b.0], &t[a.0..a.1], &t[b.1..]].concat();
            (out, "swap")
        }
        2 if !numbers.is_empty() => {
            let n = numbers[pick(rng, numbers.len())];
            (splice(t, n, EXTREMES[pick(rng, EXTREMES.len())].as_bytes()), "number")
        }
        3 if !lines.is_empty() => (splice(t, lines[pick(rng, lines.len())], b""), "delete_line"),
        4 if !lines.is_empty() => {
            let l = lines[pick(rng, lines.len())];
            (splice(t, (l.0, l.0), &t[l.0..l.1]), "duplicate_line")
        }
        5 if !fields.is_empty() => {
            let (a, b) = fields[pick(rng, fields.len())];
            let mut name = t[a..b].to_vec();
            let i = pick(rng, name.len());
            match pick(rng, 3) {
                0 => name[i] = b'a' + pick(rng, 26) as u8,
                1 => {
                    name.remove(i);
                }
                _ => name.insert(i, b'_'),
            }
            (splice(t, (a, b), &name), "field_typo")
        }
        _ => (t.to_vec(), "none"),
    }
}

/// Every path under `dir` with its size, sorted.
fn tree(dir: &Path) -> Vec<(String, u64)> {
    fn walk(base: &Path, d: &Path, out: &mut Vec<(String, u64)>) {
        for e in std::fs::read_dir(d).into_iter().flatten().flatten() {
            let p = e.path();
            let rel = p.strip_prefix(base).unwrap().display().to_string();
            if p.is_dir() {
                out.push((rel + "/", 0));
                walk(base, &p, out);
            } else {
                out.push((rel, e.metadata().map_or(0, |m| m.len())));
            }
        }
    }
    let mut v = Vec::new();
    walk(dir, dir, &mut v);
    v.sort();
    v
}

enum Outcome {
    Exit(i32),
    Panic,
    Hang,
    Crash,
}

fn run_case(exe: &Path, args: &[&str]) -> (Outcome, String) {
    let mut child = Command::new(exe).args(args).stdin(Stdio::null()).stdout(Stdio::null()).stderr(Stdio::piped()).spawn().expect("spawn phonate");
    let mut stderr = child.stderr.take().unwrap();
    let reader = std::thread::spawn(move || {
        let mut s = String::new();
        let _ = std::io::Read::read_to_string(&mut stderr, &mut s);
        s
    });
    let start = Instant::now();
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break Some(s);
        }
        if start.elapsed() > TIME_LIMIT {
            let _ = child.kill();
            let _ = child.wait();
            break None;
        }
        std::thread::sleep(Duration::from_millis(2));
    };
    let err = reader.join().unwrap_or_default();
    let outcome = match status {
        None => Outcome::Hang,
        Some(s) if err.contains("panicked at") || s.code() == Some(101) => Outcome::Panic,
        Some(s) => s.code().map_or(Outcome::Crash, Outcome::Exit),
    };
    (outcome, err)
}

#[derive(Default)]
struct Counts {
    cases: u64,
    exits: BTreeMap<String, u64>,
    mutations: BTreeMap<&'static str, u64>,
    failures: Vec<String>,
}

impl Counts {
    fn record(&mut self, what: &str, case: &str, outcome: Outcome, err: &str) {
        let key = match outcome {
            Outcome::Exit(c @ 0..=2) => format!("{what} exit {c}"),
            Outcome::Exit(c) => format!("{what} exit {c} (not in the contract)"),
            Outcome::Panic => format!("{what} panic"),
            Outcome::Hang => format!("{what} hang"),
            Outcome::Crash => format!("{what} crash (signal)"),
        };
        if !key.ends_with("exit 0") && !key.ends_with("exit 1") && !key.ends_with("exit 2") {
            self.failures.push(format!("{case}: {key}: {}", err.lines().take(5).collect::<Vec<_>>().join(" | ")));
        }
        *self.exits.entry(key).or_default() += 1;
    }
}

#[test]
fn when_bundled_graphs_are_mutated_expect_exit_0_1_or_2_no_hang_and_nothing_outside_out() {
    let exe = PathBuf::from(env!("CARGO_BIN_EXE_phonate-fuzz-child"));
    let cases: u64 = std::env::var("PHONATE_FUZZ_CASES").ok().and_then(|v| v.parse().ok()).unwrap_or(DEFAULT_CASES);
    let seed: u64 = std::env::var("PHONATE_FUZZ_SEED").ok().and_then(|v| v.parse().ok()).unwrap_or(19);
    let corpus = corpus();
    let root = scratch("fuzz");
    let mut counts = Counts::default();
    let mut escapes = 0u64;
    for case in 0..cases {
        let mut rng = Xoshiro256::seed_from_u64(stream_seed(seed, case));
        let (name, base) = &corpus[pick(&mut rng, corpus.len())];
        let mut text = base.clone();
        let mut kinds = Vec::new();
        for _ in 0..1 + pick(&mut rng, 3) {
            let (t, k) = mutate(&text, &mut rng);
            text = t;
            kinds.push(k);
            *counts.mutations.entry(k).or_default() += 1;
        }
        let dir = root.join(format!("case{case}"));
        std::fs::create_dir_all(&dir).unwrap();
        let g = dir.join("g.ron");
        std::fs::write(&g, &text).unwrap();
        let label = format!("case {case} ({name}: {})", kinds.join("+"));
        let before = tree(&dir);
        let (o, err) = run_case(&exe, &["check", g.to_str().unwrap()]);
        counts.record("check", &label, o, &err);
        let out = dir.join("out");
        let (o, err) = run_case(&exe, &["run", g.to_str().unwrap(), "--out", out.to_str().unwrap(), "--duration-s", RUN_DURATION_S]);
        counts.record("run", &label, o, &err);
        // Outside --out nothing changed: the tree less `out/…` is as before,
        // but for the lock file that README documents beside --out (`.out.lock`).
        let after: Vec<(String, u64)> = tree(&dir).into_iter().filter(|(p, _)| p != "out/" && !p.starts_with("out/") && p != ".out.lock").collect();
        if after != before {
            escapes += 1;
            counts.failures.push(format!("{label}: wrote outside --out: {after:?} (before {before:?})"));
        }
        counts.cases += 1;
        // Keep the failing cases to reproduce; drop the rest.
        if counts.failures.is_empty() {
            let _ = std::fs::remove_dir_all(&dir);
        }
    }
    eprintln!("fuzz: {} cases (seed {seed}), escapes {escapes}", counts.cases);
    eprintln!("fuzz: outcomes {:?}", counts.exits);
    eprintln!("fuzz: mutations {:?}", counts.mutations);
    assert!(counts.failures.is_empty(), "{} failures:\n{}", counts.failures.len(), counts.failures.join("\n"));
    // The sweep reached every stage: some mutants load and run (exit 0), and
    // most are refused as bad input (exit 2); a sweep that only ever hits
    // one outcome is not exercising the loader.
    assert!(counts.exits.get("run exit 0").copied().unwrap_or(0) > 0, "{:?}", counts.exits);
    assert!(counts.exits.get("check exit 2").copied().unwrap_or(0) > 0, "{:?}", counts.exits);
}
