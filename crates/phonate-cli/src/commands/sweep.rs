//! `phonate sweep GRAPH --set PATH=START:STOP:STEP [--set …] --out DIR [--jobs N] [--lanes auto|1|4|8]`:
//! runs the graph for every combination of the swept values (the Cartesian
//! product of the ranges; a `--set` without a range is applied to every run), in
//! parallel across cores, and writes `DIR/sweep.csv`: one row per run, the swept
//! values, then every numeric summary metric (dotted keys of summary.json, e.g.
//! `voice.f0_hz`, `probes.glottal_flow.rms`), then an `error` column. A run that
//! fails fills its row with the error message instead of stopping the sweep,
//! and the sweep exits 1. Each row is appended as its run finishes; Ctrl-C
//! lets the runs in flight finish and keeps every finished row (sorted into
//! grid order at the end); `--resume` runs only the rows not yet finished.
//! `--shard I/N` runs one contiguous block of the grid and records which in
//! `DIR/shard.json`, for `phonate sweep-merge`. `--lanes` steps that many
//! runs together, their sparse solves in SIMD lanes (phonate_api::batch);
//! every row is the same whatever `--lanes` and `--jobs` are, but the wall
//! time, which a batch's runs share.

use std::collections::HashMap;
use std::io::{IsTerminal, Write};
use std::path::PathBuf;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Mutex;

use clap::Args;
use phonate_api::sweep::{value_text, Parallel, SweepPlan};

use super::sweep_merge::{ShardInfo, SHARD_FILE};
use super::sweep_rows::{self, previous_rows, Row, SigintGuard, SweepCsv};
use super::{parse_controls, parse_sets};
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
    /// Runs stepped together per job, their solves in SIMD lanes: auto (8
    /// with AVX-512 or AVX2, else 1, narrower when the grid has too few
    /// rows to give every job a batch), 1, 4 or 8. Rows do not depend on it.
    #[arg(long, default_value = "auto", value_name = "auto|1|4|8")]
    pub lanes: String,
    /// Override the graph's duration, s.
    #[arg(long)]
    pub duration_s: Option<f64>,
    /// Override the graph's sample rate, Hz.
    #[arg(long)]
    pub sample_rate_hz: Option<f64>,
    /// Keep the finished rows of the sweep.csv already in --out and run only the others.
    #[arg(long)]
    pub resume: bool,
    /// Run only shard I of N (counted from 0: 0/N … N-1/N), a contiguous
    /// block of the grid; `phonate sweep-merge` joins the shards' outputs.
    #[arg(long, value_name = "I/N")]
    pub shard: Option<String>,
}

// The grid, the runs and the shards are the library's; the CLI writes sweep.csv.
pub use phonate_api::sweep::{combinations, parse_range, Axis, Shard};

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
    let lanes = phonate_api::batch::Lanes::parse(&a.lanes)?;
    let shard = a.shard.as_deref().map(Shard::parse).transpose()?;
    // Validate the graph and every swept path once, before any run (bad input is exit 2).
    let plan = SweepPlan { graph: a.graph.clone(), fixed, axes, controls: parse_controls(&a.controls)?, sample_rate_hz: a.sample_rate_hz, duration_s: a.duration_s };
    plan.check()?;
    let grid = plan.combinations();
    let block = shard.map_or(0..grid.len(), |s| s.rows(grid.len()));
    let combos = &grid[block.clone()];
    let key_of = |values: &[f64]| values.iter().map(|v| value_text(*v)).collect::<Vec<_>>().join(",");
    let axis_names: Vec<String> = plan.axes.iter().map(|ax| ax.path.clone()).collect();
    let (header, kept) = resumed(a, &axis_names)?;
    let od = OutDir::begin(&a.out)?;
    let csv = Mutex::new(SweepCsv::open(&od, axis_names.clone(), combos.len(), header)?);
    let mut todo = Vec::new();
    for (i, c) in combos.iter().enumerate() {
        match kept.get(&key_of(c)) {
            Some(row) => csv.lock().expect("no panics hold it").push(i, Row::Kept(row.clone())).map_err(|e| od.failed(&format!("cannot write sweep.csv: {e}")))?,
            None => todo.push(i),
        }
    }
    let bar = (std::io::stderr().is_terminal()).then(|| {
        let b = indicatif::ProgressBar::new(todo.len() as u64);
        b.set_style(indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} runs {eta}").unwrap());
        b
    });
    let done = AtomicU64::new(0);
    let write_error: Mutex<Option<String>> = Mutex::new(None);
    let _sigint = SigintGuard::install();
    // Ctrl-C sets the stop flag: the runs in flight finish, no new one starts.
    plan.run_rows(combos, &todo, Parallel { jobs: a.jobs, lanes }, sweep_rows::stop_flag(), None, |i, result| {
        let row = Row::Run { values: combos[i].iter().map(|v| value_text(*v)).collect(), result };
        if let Err(e) = csv.lock().expect("no panics hold it").push(i, row) {
            *write_error.lock().expect("no panics hold it") = Some(e.to_string());
            sweep_rows::request_stop();
        }
        if let Some(b) = &bar {
            b.set_position(done.fetch_add(1, Ordering::Relaxed) + 1);
        }
    })?;
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    if let Some(e) = write_error.into_inner().expect("no panics hold it") {
        return Err(od.failed(&format!("cannot write sweep.csv: {e}")));
    }
    let csv = csv.into_inner().expect("no panics hold it");
    let n_failed = csv.rows.iter().flatten().filter(|r| matches!(r, Row::Run { result: Err(_), .. })).count();
    let n_rows = csv.finish_sorted(&od)?;
    if let Some(s) = shard {
        let info = ShardInfo { shard: s, grid_rows: grid.len(), first_row: block.start, rows: combos.len(), swept: axis_names };
        od.write(SHARD_FILE, info.to_json().as_bytes())?;
    }
    od.commit()?;
    let path = a.out.join("sweep.csv");
    let of_grid = shard.map_or(String::new(), |s| format!(" of shard {}/{} (grid rows {}..{} of {})", s.index, s.count, block.start, block.end, grid.len()));
    let _ = writeln!(out, "{}: {n_rows} of {} runs{of_grid} in sweep.csv ({} kept from before, {n_failed} failed) -> {}", a.graph.display(), combos.len(), kept.len().min(n_rows), path.display());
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
