//! `phonate sweep GRAPH --set PATH=START:STOP:STEP [--set …] --out DIR [--jobs N]`:
//! runs the graph for every combination of the swept values (the Cartesian
//! product of the ranges; a `--set` without a range is applied to every run), in
//! parallel across cores, and writes `DIR/sweep.csv`: one row per run, the swept
//! values, then every numeric summary metric (dotted keys of summary.json, e.g.
//! `voice.f0_hz`, `probes.glottal_flow.rms`), then an `error` column. A run that
//! fails fills its row with the error message instead of stopping the sweep.

use std::collections::BTreeSet;
use std::io::{IsTerminal, Write};
use std::path::PathBuf;
use std::sync::atomic::{AtomicU64, Ordering};

use clap::Args;
use rayon::prelude::*;
use serde_json::Value;

use super::{create_dir, load_options, parse_controls, parse_sets, run};
use crate::CliError;

#[derive(Args, Debug)]
pub struct SweepArgs {
    /// The graph file (.ron).
    pub graph: PathBuf,
    /// NODE.FIELD=START:STOP:STEP (swept, STOP included) or NODE.FIELD=RON_VALUE (fixed); repeatable.
    #[arg(long = "set", value_name = "NODE.FIELD=START:STOP:STEP")]
    pub sets: Vec<String>,
    /// Let a node field follow a contour from a CSV file of `t_s,value` lines (repeatable).
    #[arg(long = "control", value_name = "NODE.FIELD=FILE.csv")]
    pub controls: Vec<String>,
    /// Output directory (sweep.csv).
    #[arg(long)]
    pub out: PathBuf,
    /// Parallel runs (default: the number of cores).
    #[arg(long)]
    pub jobs: Option<usize>,
    /// Override the graph's duration, s.
    #[arg(long)]
    pub duration_s: Option<f64>,
    /// Override the graph's sample rate, Hz.
    #[arg(long)]
    pub sample_rate_hz: Option<f64>,
}

/// A swept field and its values.
#[derive(Clone, Debug, PartialEq)]
pub struct Axis {
    pub path: String,
    pub values: Vec<f64>,
}

/// Parses `START:STOP:STEP` (STOP included when it lies on the grid, to 1e-9 of a step).
pub fn parse_range(text: &str) -> Option<Result<Vec<f64>, String>> {
    let parts: Vec<&str> = text.split(':').collect();
    if parts.len() != 3 {
        return None;
    }
    let nums: Result<Vec<f64>, _> = parts.iter().map(|p| p.trim().parse::<f64>()).collect();
    let Ok(n) = nums else {
        return Some(Err(format!("`{text}`: START:STOP:STEP must be three numbers")));
    };
    let (start, stop, step) = (n[0], n[1], n[2]);
    if !(start.is_finite() && stop.is_finite() && step.is_finite()) || step == 0.0 || (stop - start) * step < 0.0 {
        return Some(Err(format!("`{text}`: STEP must be non-zero and lead from START to STOP")));
    }
    let count = ((stop - start) / step + 1e-9).floor() as usize + 1;
    if count > 100_000 {
        return Some(Err(format!("`{text}`: {count} values is more than 100000")));
    }
    Some(Ok((0..count).map(|i| start + i as f64 * step).collect()))
}

/// Every combination of the axes' values (the first axis varies slowest).
pub fn combinations(axes: &[Axis]) -> Vec<Vec<f64>> {
    let mut out = vec![Vec::new()];
    for a in axes {
        out = out.into_iter().flat_map(|c| a.values.iter().map(move |v| [c.clone(), vec![*v]].concat())).collect();
    }
    out
}

/// Numeric summary metrics of one run: (dotted key, value or null).
type Metrics = Vec<(String, Option<f64>)>;

fn flatten(prefix: &str, v: &Value, out: &mut Metrics) {
    match v {
        Value::Object(m) => {
            for (k, x) in m {
                let key = if prefix.is_empty() { k.clone() } else { format!("{prefix}.{k}") };
                flatten(&key, x, out);
            }
        }
        Value::Number(n) => out.push((prefix.to_string(), n.as_f64())),
        Value::Null => out.push((prefix.to_string(), None)),
        _ => {}
    }
}

fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n']) {
        format!("\"{}\"", s.replace('"', "\"\"").replace('\n', " "))
    } else {
        s.to_string()
    }
}

pub fn run(a: &SweepArgs, out: &mut dyn Write, _err: &mut dyn Write) -> Result<(), CliError> {
    let mut axes = Vec::new();
    let mut fixed = Vec::new();
    for (path, value) in parse_sets(&a.sets)? {
        match parse_range(&value) {
            Some(Ok(values)) => axes.push(Axis { path, values }),
            Some(Err(m)) => return Err(CliError::BadInput(format!("--set {path}={m}"))),
            None => fixed.push((path, value)),
        }
    }
    if axes.is_empty() {
        return Err(CliError::BadInput("sweep: give at least one --set NODE.FIELD=START:STOP:STEP".into()));
    }
    // Validate the graph and every swept path once, before any run (bad input is exit 2).
    let controls = parse_controls(&a.controls)?;
    let opts = |sets: Vec<(String, String)>| phonate_core::LoadOptions { controls: controls.clone(), ..load_options(sets, a.sample_rate_hz, a.duration_s) };
    let first: Vec<(String, String)> = fixed.iter().cloned().chain(axes.iter().map(|ax| (ax.path.clone(), format!("{:?}", ax.values[0])))).collect();
    phonate_core::Graph::load(&a.graph, &opts(first))?;
    create_dir(&a.out)?;

    let combos = combinations(&axes);
    let done = AtomicU64::new(0);
    let bar = if std::io::stderr().is_terminal() {
        let b = indicatif::ProgressBar::new(combos.len() as u64);
        b.set_style(indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} runs {eta}").unwrap());
        Some(b)
    } else {
        None
    };
    let one = |values: &Vec<f64>| -> Result<Metrics, String> {
        let mut sets = fixed.clone();
        sets.extend(axes.iter().zip(values).map(|(ax, v)| (ax.path.clone(), format!("{v:?}"))));
        let g = phonate_core::Graph::load(&a.graph, &opts(sets)).map_err(|e| e.to_string())?;
        let r = run::simulate(&g, false).map_err(|e| e.message().to_string())?;
        let s = run::summary_json(&r, run::summary_extra(&g, &r));
        let mut m = Vec::new();
        flatten("", &s, &mut m);
        Ok(m)
    };
    let work = || -> Vec<Result<Metrics, String>> {
        combos
            .par_iter()
            .map(|c| {
                let r = one(c);
                let k = done.fetch_add(1, Ordering::Relaxed) + 1;
                if let Some(b) = &bar {
                    b.set_position(k);
                }
                r
            })
            .collect()
    };
    let results = match a.jobs {
        Some(0) => return Err(CliError::BadInput("--jobs must be at least 1".into())),
        Some(n) => rayon::ThreadPoolBuilder::new().num_threads(n).build().map_err(|e| CliError::Failure(format!("thread pool: {e}")))?.install(work),
        None => work(),
    };
    if let Some(b) = bar {
        b.finish_and_clear();
    }

    // Columns: the union of metric keys, in first-seen order (wall-clock keys vary
    // between runs in value only, never in presence).
    let mut keys: Vec<String> = Vec::new();
    let mut seen = BTreeSet::new();
    for r in results.iter().flatten() {
        for (k, _) in r {
            if seen.insert(k.clone()) {
                keys.push(k.clone());
            }
        }
    }
    let mut text = String::new();
    let header: Vec<String> = axes.iter().map(|ax| ax.path.clone()).chain(keys.iter().cloned()).chain(["error".to_string()]).collect();
    text.push_str(&header.iter().map(|h| csv_field(h)).collect::<Vec<_>>().join(","));
    text.push('\n');
    let mut n_failed = 0;
    for (values, r) in combos.iter().zip(&results) {
        let mut row: Vec<String> = values.iter().map(|v| format!("{v}")).collect();
        match r {
            Ok(m) => {
                for k in &keys {
                    row.push(m.iter().find(|(x, _)| x == k).and_then(|(_, v)| *v).map_or(String::new(), |v| format!("{v}")));
                }
                row.push(String::new());
            }
            Err(e) => {
                n_failed += 1;
                row.extend(keys.iter().map(|_| String::new()));
                row.push(csv_field(e));
            }
        }
        text.push_str(&row.join(","));
        text.push('\n');
    }
    let path = a.out.join("sweep.csv");
    std::fs::write(&path, text).map_err(|e| CliError::Failure(format!("cannot write {}: {e}", path.display())))?;
    let _ = writeln!(out, "{}: {} runs ({} failed) -> {}", a.graph.display(), combos.len(), n_failed, path.display());
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn when_range_with_inexact_float_step_expect_stop_included() {
        // 0.75:1.5:0.25 → 4 values; 0.1 steps accumulate rounding that the 1e-9 slack absorbs.
        assert_eq!(parse_range("0.75:1.5:0.25").unwrap().unwrap(), vec![0.75, 1.0, 1.25, 1.5]);
        assert_eq!(parse_range("0:0.3:0.1").unwrap().unwrap().len(), 4);
        assert!(parse_range("8.0").is_none());
        assert!(parse_range("1:0:1").unwrap().is_err());
    }

    #[test]
    fn when_two_axes_expect_cartesian_product() {
        let axes = vec![Axis { path: "a".into(), values: vec![1.0, 2.0] }, Axis { path: "b".into(), values: vec![3.0, 4.0, 5.0] }];
        let c = combinations(&axes);
        assert_eq!(c.len(), 6);
        assert_eq!(c[0], vec![1.0, 3.0]);
        assert_eq!(c[5], vec![2.0, 5.0]);
    }
}
