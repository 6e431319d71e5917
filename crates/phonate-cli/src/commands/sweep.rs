//! `phonate sweep GRAPH --set PATH=START:STOP:STEP [--set …] --out DIR [--jobs N]`:
//! runs the graph for every combination of the swept values (the Cartesian
//! product of the ranges; a `--set` without a range is applied to every run), in
//! parallel across cores, and writes `DIR/sweep.csv`: one row per run, the swept
//! values, then every numeric summary metric (dotted keys of summary.json, e.g.
//! `voice.f0_hz`, `probes.glottal_flow.rms`), then an `error` column. A run that
//! fails fills its row with the error message instead of stopping the sweep,
//! and the sweep exits 1. Each row is appended as its run finishes; Ctrl-C
//! lets the runs in flight finish and keeps every finished row (sorted into
//! grid order at the end); `--resume` runs only the rows not yet finished.

use std::collections::HashMap;
use std::io::{IsTerminal, Write};
use std::path::PathBuf;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Mutex;

use clap::Args;
use rayon::prelude::*;
use serde_json::Value;

use super::sweep_rows::{self, previous_rows, Metrics, Row, SigintGuard, SweepCsv};
use super::{load_options, parse_controls, parse_sets, run};
use crate::outdir::OutDir;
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
    /// Keep the finished rows of the sweep.csv already in --out and run only the others.
    #[arg(long)]
    pub resume: bool,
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
    // start + i·step carries binary noise in the last digit or two
    // (0.75 + 1·0.1 = 0.8500000000000001); rounded to 15 significant digits
    // (what an f64 holds exactly in decimal), each value is the decimal the
    // user meant, and `{}` prints its shortest round-trip form (`0.85`).
    Some(Ok((0..count).map(|i| round_significant(start + i as f64 * step)).collect()))
}

/// `v` rounded to 15 significant digits, through its decimal text.
fn round_significant(v: f64) -> f64 {
    format!("{v:.14e}").parse().unwrap_or(v)
}

/// Every combination of the axes' values (the first axis varies slowest).
pub fn combinations(axes: &[Axis]) -> Vec<Vec<f64>> {
    let mut out = vec![Vec::new()];
    for a in axes {
        out = out.into_iter().flat_map(|c| a.values.iter().map(move |v| [c.clone(), vec![*v]].concat())).collect();
    }
    out
}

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
    if a.jobs == Some(0) {
        return Err(CliError::BadInput("--jobs must be at least 1".into()));
    }
    // Validate the graph and every swept path once, before any run (bad input is exit 2).
    let controls = parse_controls(&a.controls)?;
    let opts = |sets: Vec<(String, String)>| phonate_core::LoadOptions { controls: controls.clone(), ..load_options(sets, a.sample_rate_hz, a.duration_s) };
    let first: Vec<(String, String)> = fixed.iter().cloned().chain(axes.iter().map(|ax| (ax.path.clone(), format!("{:?}", ax.values[0])))).collect();
    phonate_core::Graph::load(&a.graph, &opts(first))?;
    let combos = combinations(&axes);
    let key_of = |values: &[f64]| values.iter().map(|v| format!("{v}")).collect::<Vec<_>>().join(",");
    let axis_names: Vec<String> = axes.iter().map(|ax| ax.path.clone()).collect();
    let (header, kept) = resumed(a, &axis_names)?;
    let od = OutDir::begin(&a.out)?;
    let csv = Mutex::new(SweepCsv::open(&od, axis_names, combos.len(), header)?);
    let mut todo = Vec::new();
    for (i, c) in combos.iter().enumerate() {
        match kept.get(&key_of(c)) {
            Some(row) => csv.lock().expect("no panics hold it").push(i, Row::Kept(row.clone())).map_err(|e| od.failed(&format!("cannot write sweep.csv: {e}")))?,
            None => todo.push(i),
        }
    }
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
    let bar = (std::io::stderr().is_terminal()).then(|| {
        let b = indicatif::ProgressBar::new(todo.len() as u64);
        b.set_style(indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} runs {eta}").unwrap());
        b
    });
    let done = AtomicU64::new(0);
    let write_error: Mutex<Option<String>> = Mutex::new(None);
    let _sigint = SigintGuard::install();
    let work = || {
        todo.par_iter().for_each(|&i| {
            if sweep_rows::stop_requested() {
                return;
            }
            let row = Row::Run { values: combos[i].iter().map(|v| format!("{v}")).collect(), result: one(&combos[i]) };
            if let Err(e) = csv.lock().expect("no panics hold it").push(i, row) {
                *write_error.lock().expect("no panics hold it") = Some(e.to_string());
                sweep_rows::request_stop();
            }
            if let Some(b) = &bar {
                b.set_position(done.fetch_add(1, Ordering::Relaxed) + 1);
            }
        })
    };
    match a.jobs {
        Some(n) => rayon::ThreadPoolBuilder::new().num_threads(n).build().map_err(|e| CliError::Failure(format!("thread pool: {e}")))?.install(work),
        None => work(),
    }
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    if let Some(e) = write_error.into_inner().expect("no panics hold it") {
        return Err(od.failed(&format!("cannot write sweep.csv: {e}")));
    }
    let csv = csv.into_inner().expect("no panics hold it");
    let n_failed = csv.rows.iter().flatten().filter(|r| matches!(r, Row::Run { result: Err(_), .. })).count();
    let n_rows = csv.finish_sorted(&od)?;
    od.commit()?;
    let path = a.out.join("sweep.csv");
    let _ = writeln!(out, "{}: {n_rows} of {} runs in sweep.csv ({} kept from before, {n_failed} failed) -> {}", a.graph.display(), combos.len(), kept.len().min(n_rows), path.display());
    if n_rows < combos.len() {
        return Err(CliError::Failure(format!("interrupted: {n_rows} of {} runs are in {} (every finished one); run again with --resume to do the rest", combos.len(), path.display())));
    }
    if n_failed > 0 {
        return Err(CliError::Failure(format!("{n_failed} of {} runs failed; their errors are in the `error` column of {}", combos.len(), path.display())));
    }
    Ok(())
}

/// The header of an earlier sweep.csv and its finished rows, keyed by their swept values.
type Resumed = (Option<Vec<String>>, HashMap<String, String>);

/// With --resume, the header and finished rows of the sweep.csv already in --out.
fn resumed(a: &SweepArgs, axes: &[String]) -> Result<Resumed, CliError> {
    if !a.resume {
        return Ok((None, HashMap::new()));
    }
    let path = a.out.join("sweep.csv");
    if !path.exists() {
        return Ok((None, HashMap::new()));
    }
    let bad = |m: String| CliError::BadInput(format!("--resume: {}: {m}", path.display()));
    let text = phonate_core::graph::read_input_text(&path).map_err(bad)?;
    let (header, rows) = previous_rows(&text, axes.len()).map_err(|m| bad(m.to_string()))?;
    let header: Vec<String> = header.split(',').map(str::to_string).collect();
    if header.len() < axes.len() + 1 || header[..axes.len()] != *axes {
        return Err(bad(format!("its swept fields ({}) are not this sweep's ({})", header.join(","), axes.join(","))));
    }
    Ok((Some(header), rows))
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
        let printed: Vec<String> = parse_range("0.75:0.95:0.1").unwrap().unwrap().iter().map(|v| format!("{v}")).collect();
        assert_eq!(printed, ["0.75", "0.85", "0.95"]);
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
