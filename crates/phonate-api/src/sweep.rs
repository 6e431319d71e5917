//! Sweeps: a graph run for every combination of swept field values (the
//! Cartesian product of the axes, the first axis slowest), in parallel on
//! rayon, each run reduced to the numeric metrics of its summary.json
//! (dotted keys such as `voice.f0_hz`). A sweep can be cut into shards,
//! disjoint contiguous slices of the grid in grid order, so that a cluster's
//! scheduler runs them and their rows join into those of one sweep.

use std::ops::Range;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};

use phonate_core::graph::ControlInput;
use rayon::prelude::*;
use serde_json::Value;

use crate::batch::{simulate_batch, Lanes};
use crate::run::{simulate, RunControl, RunOutput};
use crate::summary::{summary_extra, summary_json};
use crate::Error;

/// A swept field and its values.
#[derive(Clone, Debug, PartialEq)]
pub struct Axis {
    pub path: String,
    pub values: Vec<f64>,
}

/// Numeric summary metrics of one run: (dotted key, value or null).
pub type Metrics = Vec<(String, Option<f64>)>;

/// Parses `START:STOP:STEP` (STOP included when it lies on the grid, to 1e-9
/// of a step); `None` when the text is not a range (a fixed RON value).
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

/// The numbers of a summary.json object under dotted keys (objects nest,
/// arrays and strings are left out, null stays null).
pub fn flatten(prefix: &str, v: &Value, out: &mut Metrics) {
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

/// One of `count` disjoint slices of a sweep's grid, counted from 0
/// (`--shard 0/4` … `--shard 3/4`, `shard=(0, 4)` …).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shard {
    pub index: usize,
    pub count: usize,
}

impl Shard {
    /// Checks 0 <= index < count.
    pub fn new(index: usize, count: usize) -> Result<Shard, Error> {
        if count == 0 || index >= count {
            return Err(Error::BadInput(format!("shard {index}/{count}: need 0 <= I < N (shards count from 0: 0/{count} … {}/{count})", count.max(1) - 1)));
        }
        Ok(Shard { index, count })
    }

    /// Parses `I/N`.
    pub fn parse(text: &str) -> Result<Shard, Error> {
        let bad = || Error::BadInput(format!("--shard `{text}`: expected I/N, two whole numbers with 0 <= I < N (shards count from 0)"));
        let (i, n) = text.split_once('/').ok_or_else(bad)?;
        let (i, n) = (i.trim().parse::<usize>().map_err(|_| bad())?, n.trim().parse::<usize>().map_err(|_| bad())?);
        Shard::new(i, n).map_err(|_| bad())
    }

    /// The grid rows of this shard among `n_rows`: the contiguous block
    /// `⌊i·M/N⌋..⌊(i+1)·M/N⌋`, so the shards in order are the grid in order
    /// and their sizes differ by at most one.
    pub fn rows(&self, n_rows: usize) -> Range<usize> {
        let edge = |i: usize| (i as u128 * n_rows as u128 / self.count as u128) as usize;
        edge(self.index)..edge(self.index + 1)
    }
}

/// How a sweep's runs share the machine: `jobs` threads (None: one per
/// core), each stepping `lanes` runs together.
#[derive(Clone, Copy, Debug)]
pub struct Parallel {
    pub jobs: Option<usize>,
    pub lanes: Lanes,
}

/// What a sweep runs: one graph file, fixed `--set` assignments, the swept
/// axes, controls, and the time options.
#[derive(Clone, Debug)]
pub struct SweepPlan {
    pub graph: PathBuf,
    pub fixed: Vec<(String, String)>,
    pub axes: Vec<Axis>,
    pub controls: Vec<ControlInput>,
    pub sample_rate_hz: Option<f64>,
    pub duration_s: Option<f64>,
}

impl SweepPlan {
    fn options(&self, sets: Vec<(String, String)>) -> phonate_core::LoadOptions {
        phonate_core::LoadOptions { controls: self.controls.clone(), ..crate::load::options(sets, self.sample_rate_hz, self.duration_s) }
    }

    /// The assignments of the run at `values` (one per axis): the fixed ones, then the swept ones.
    fn sets(&self, values: &[f64]) -> Vec<(String, String)> {
        let mut sets = self.fixed.clone();
        sets.extend(self.axes.iter().zip(values).map(|(ax, v)| (ax.path.clone(), format!("{v:?}"))));
        sets
    }

    /// Loads the graph at the first value of every axis: the graph and every
    /// swept path are checked once, before any run (bad input is exit 2).
    pub fn check(&self) -> Result<(), Error> {
        if self.axes.iter().any(|a| a.values.is_empty()) {
            return Err(Error::BadInput("sweep: every swept field needs at least one value".into()));
        }
        let first: Vec<f64> = self.axes.iter().map(|a| a.values[0]).collect();
        crate::load::load(&crate::Source::File(self.graph.clone()), &self.options(self.sets(&first)))?;
        Ok(())
    }

    /// Every combination of the axes' values, in grid order.
    pub fn combinations(&self) -> Vec<Vec<f64>> {
        combinations(&self.axes)
    }

    /// One run at `values`: its metrics, or the message of its failure.
    pub fn run_one(&self, values: &[f64], cancel: Option<&AtomicBool>) -> Result<Metrics, String> {
        let g = self.load_run(values)?;
        let r = simulate(&g, RunControl { cancel, progress: None }).map_err(|e| e.to_string())?;
        Ok(metrics(&g, &r))
    }

    fn load_run(&self, values: &[f64]) -> Result<phonate_core::Graph, String> {
        crate::load::load(&crate::Source::File(self.graph.clone()), &self.options(self.sets(values))).map_err(|e| e.to_string())
    }

    /// The runs at `rows` (at most `lanes`' width) stepped together in one
    /// batch (`crate::batch`): each run's metrics, or the message of its
    /// failure, exactly as `run_one` gives them (but the wall time, shared).
    pub fn run_batch(&self, rows: &[&[f64]], lanes: Lanes, cancel: Option<&AtomicBool>) -> Vec<Result<Metrics, String>> {
        let loaded: Vec<Result<phonate_core::Graph, String>> = rows.iter().map(|v| self.load_run(v)).collect();
        let graphs: Vec<&phonate_core::Graph> = loaded.iter().filter_map(|g| g.as_ref().ok()).collect();
        let mut runs = match lanes.resolve(rows.len(), 1) {
            Lanes::One | Lanes::Auto => graphs.iter().map(|g| simulate(g, RunControl { cancel, progress: None })).collect(),
            Lanes::Four => simulate_batch::<4>(&graphs, cancel),
            Lanes::Eight => simulate_batch::<8>(&graphs, cancel),
        }
        .into_iter();
        let mut ok = graphs.into_iter();
        loaded
            .iter()
            .map(|g| match g {
                Err(e) => Err(e.clone()),
                Ok(_) => {
                    let g = ok.next().expect("one graph per loaded run");
                    runs.next().expect("one result per graph").map(|r| metrics(g, &r)).map_err(|e| e.to_string())
                }
            })
            .collect()
    }

    /// Runs the grid rows `todo` (indices into `combos`) on `par.jobs` threads
    /// (`None`: rayon's global pool, one per core), handing each finished row
    /// to `on_row` as it finishes. No new run starts once `stop` is set (the
    /// runs in flight finish); `abort` is handed to every run, so setting it
    /// ends the runs in flight too (their rows read "interrupted").
    /// With lanes wider than one, consecutive rows of `todo` run in
    /// batches of that width (`run_batch`), one batch per job at a time.
    pub fn run_rows(&self, combos: &[Vec<f64>], todo: &[usize], par: Parallel, stop: &AtomicBool, abort: Option<&AtomicBool>, on_row: impl Fn(usize, Result<Metrics, String>) + Sync) -> Result<(), Error> {
        let Parallel { jobs, lanes } = par;
        if jobs == Some(0) {
            return Err(Error::BadInput("--jobs must be at least 1".into()));
        }
        let lanes = lanes.resolve(todo.len(), jobs.unwrap_or_else(rayon::current_num_threads));
        let work = || {
            todo.par_chunks(lanes.width()).for_each(|chunk| {
                if stop.load(Ordering::SeqCst) {
                    return;
                }
                if lanes == Lanes::One {
                    return on_row(chunk[0], self.run_one(&combos[chunk[0]], abort));
                }
                let rows: Vec<&[f64]> = chunk.iter().map(|&i| combos[i].as_slice()).collect();
                for (&i, r) in chunk.iter().zip(self.run_batch(&rows, lanes, abort)) {
                    on_row(i, r);
                }
            })
        };
        match jobs {
            Some(n) => rayon::ThreadPoolBuilder::new().num_threads(n).build().map_err(|e| Error::Failure(format!("thread pool: {e}")))?.install(work),
            None => work(),
        }
        Ok(())
    }
}

/// The numeric metrics of a run's summary.json.
fn metrics(g: &phonate_core::Graph, r: &RunOutput) -> Metrics {
    let s = summary_json(r, summary_extra(g, r));
    let mut m = Vec::new();
    flatten("", &s, &mut m);
    m
}

/// The text of a swept value in sweep.csv: its shortest round-trip decimal.
pub fn value_text(v: f64) -> String {
    format!("{v}")
}

/// The header of sweep.csv: the swept paths, the metric keys, `error`.
pub fn header(axes: &[Axis], metrics: Option<&Metrics>) -> Vec<String> {
    axes.iter().map(|a| a.path.clone()).chain(metrics.into_iter().flatten().map(|(k, _)| k.clone())).chain(["error".to_string()]).collect()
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

    #[test]
    fn when_shards_cover_a_grid_expect_disjoint_blocks_in_order() {
        // 10 rows in 3 shards: ⌊10i/3⌋ = 0, 3, 6, 10, so sizes 3, 3, 4 (differing by at most one).
        let blocks: Vec<Range<usize>> = (0..3).map(|i| Shard::new(i, 3).unwrap().rows(10)).collect();
        assert_eq!(blocks, vec![0..3, 3..6, 6..10]);
        // More shards than rows: some are empty, and together they are still the grid.
        let sizes: Vec<usize> = (0..7).map(|i| Shard::new(i, 7).unwrap().rows(3).len()).collect();
        assert_eq!(sizes.iter().sum::<usize>(), 3);
        assert_eq!(Shard::parse("2/7").unwrap(), Shard { index: 2, count: 7 });
        for bad in ["7/7", "1/0", "-1/3", "1", "a/b", "1/2/3"] {
            assert!(Shard::parse(bad).is_err(), "{bad}");
        }
    }
}
