//! Runs in SIMD lanes: up to W loaded graphs (a sweep's variants) stepped
//! together on one [`Batch`], each run's samples, stats and failure exactly
//! those of [`crate::run::simulate`] on it alone (the batch's lanes are
//! whole transients; `phonate_core::transient::batch` says why they agree
//! to the bit). A run that fails (its build, a step, a non-finite probe)
//! leaves the batch with its own error; the others go on. The wall time of
//! a batch is shared equally by its runs: each run's `wall_time_s` is its
//! per-voice cost.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use phonate_core::transient::batch::{Batch, LaneState};
use phonate_core::transient::Transient;
use phonate_core::Graph;

use crate::run::{node_metadata, non_finite_probe, probe_columns, run_output, steps_of, RunOutput, Stats, CHECK_EVERY_STEPS};
use crate::Error;

/// How many voices a batch steps together: 1 (one at a time), 4 or 8, or
/// `Auto`, resolved for each sweep by [`Lanes::resolve`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Lanes {
    Auto,
    One,
    Four,
    Eight,
}

impl Lanes {
    /// The widest batch this CPU runs in one or two vector registers: 8
    /// with AVX-512 (one register) and with AVX2 (two: the halves are
    /// independent chains, so a substitution's latency is hidden twice as
    /// well: the `lanes` bench on an AVX2 machine runs 8 voices faster in
    /// one batch of 8 than in two of 4), else 1. The results do not depend on it.
    pub fn widest() -> Lanes {
        match phonate_core::kernel::lanes::native_width() {
            8 | 4 => Lanes::Eight,
            _ => Lanes::One,
        }
    }

    /// Parses `auto`, `1`, `4` or `8` (`--lanes`).
    pub fn parse(text: &str) -> Result<Lanes, Error> {
        match text.trim() {
            "auto" => Ok(Lanes::Auto),
            "1" => Ok(Lanes::One),
            "4" => Ok(Lanes::Four),
            "8" => Ok(Lanes::Eight),
            other => Err(Error::BadInput(format!("--lanes `{other}`: expected auto, 1, 4 or 8"))),
        }
    }

    /// The width for `rows` runs on `threads` threads: a given width as it
    /// is; `Auto` the widest the CPU runs ([`Lanes::widest`]) that still
    /// gives every thread a batch, so a short sweep keeps its cores.
    pub fn resolve(self, rows: usize, threads: usize) -> Lanes {
        if self != Lanes::Auto {
            return self;
        }
        let fits = |w: usize| rows >= w * threads.max(1);
        match Lanes::widest() {
            Lanes::Eight if fits(8) => Lanes::Eight,
            Lanes::Eight | Lanes::Four if fits(4) => Lanes::Four,
            _ => Lanes::One,
        }
    }

    /// The batch width (`Auto` as [`Lanes::widest`]).
    pub fn width(self) -> usize {
        match self {
            Lanes::Auto => Lanes::widest().width(),
            Lanes::One => 1,
            Lanes::Four => 4,
            Lanes::Eight => 8,
        }
    }
}

/// One run's buffers while its lane steps.
struct Recorder {
    index: usize,
    steps: u64,
    cols: Vec<Vec<f64>>,
    stats: Vec<Stats>,
    metadata: Vec<(String, Vec<(&'static str, String)>)>,
    error: Option<Error>,
}

/// The transient of `g` and its empty buffers, checked in `simulate`'s order
/// (the memory for the samples, then the build).
fn prepare(g: &Graph, index: usize) -> Result<(Transient, Recorder), Error> {
    let cols = probe_columns(g)?;
    let circuit = phonate_core::circuit::Circuit::build(g)?;
    let metadata = node_metadata(&circuit);
    let tr = Transient::new(circuit)?;
    let stats = vec![Stats::default(); tr.circuit.probes.len()];
    Ok((tr, Recorder { index, steps: steps_of(g), cols, stats, metadata, error: None }))
}

/// Runs `graphs` (at most W) in one batch of W lanes: the result of each, in order.
pub fn simulate_batch<const W: usize>(graphs: &[&Graph], cancel: Option<&AtomicBool>) -> Vec<Result<RunOutput, Error>> {
    let mut results: Vec<Option<Result<RunOutput, Error>>> = graphs.iter().map(|_| None).collect();
    let (mut transients, mut recs) = (Vec::new(), Vec::new());
    for (i, g) in graphs.iter().enumerate() {
        match prepare(g, i) {
            Ok((tr, rec)) => {
                transients.push(tr);
                recs.push(rec);
            }
            Err(e) => results[i] = Some(Err(e)),
        }
    }
    let mut batch = Batch::<W>::new(transients);
    for (j, r) in recs.iter().enumerate() {
        if r.steps == 0 {
            batch.retire(j);
        }
    }
    let start = Instant::now();
    let mut k = 0u64;
    while batch.any_running() {
        // `is_multiple_of` is newer than the workspace's MSRV (1.86).
        #[allow(clippy::manual_is_multiple_of)]
        let check = k % CHECK_EVERY_STEPS == 0;
        if check && cancel.is_some_and(|c| c.load(Ordering::Relaxed)) {
            for (j, r) in recs.iter_mut().enumerate() {
                if matches!(batch.state(j), LaneState::Running) {
                    r.error = Some(Error::Interrupted);
                    batch.retire(j);
                }
            }
            break;
        }
        batch.step();
        for (j, r) in recs.iter_mut().enumerate() {
            if !matches!(batch.state(j), LaneState::Running) {
                continue;
            }
            let tr = batch.lane(j);
            let values = tr.probe_values();
            if let Some(p) = values.iter().position(|v| !v.is_finite()) {
                r.error = Some(non_finite_probe(&tr.circuit.probes[p].name, k + 1, graphs[r.index].solver.sample_rate_hz, values[p]));
                batch.retire(j);
                continue;
            }
            for ((s, c), v) in r.stats.iter_mut().zip(r.cols.iter_mut()).zip(values) {
                s.push(*v);
                c.push(*v);
            }
            if k + 1 == r.steps {
                batch.retire(j);
            }
        }
        k += 1;
    }
    let wall = start.elapsed().as_secs_f64() / recs.len().max(1) as f64;
    let (lanes, states) = batch.into_lanes();
    for ((tr, state), r) in lanes.into_iter().zip(states).zip(recs) {
        let g = graphs[r.index];
        results[r.index] = Some(match (state, r.error) {
            (LaneState::Failed(e), _) => Err(e.into()),
            (_, Some(e)) => Err(e),
            _ => Ok(run_output(g, &tr, wall, r.cols, r.stats, r.metadata)),
        });
    }
    results.into_iter().map(|r| r.expect("every run has a result")).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn when_a_grid_is_short_expect_auto_lanes_to_keep_every_thread_busy() {
        // 8 rows on 8 threads: one batch of 8 would leave 7 threads idle.
        assert_eq!(Lanes::Auto.resolve(8, 8), Lanes::One);
        // 64 rows on 2 threads: the widest the CPU runs (8 or 1).
        assert_eq!(Lanes::Auto.resolve(64, 2), Lanes::widest());
        // 12 rows on 2 threads: at most 4 lanes (8 would give one thread nothing).
        assert!(matches!(Lanes::Auto.resolve(12, 2), Lanes::Four | Lanes::One));
        assert_ne!(Lanes::Auto.resolve(12, 2), Lanes::Eight);
        // A width the user gave is kept.
        assert_eq!(Lanes::Eight.resolve(3, 8), Lanes::Eight);
        assert_eq!(Lanes::parse("auto").unwrap(), Lanes::Auto);
        assert!(Lanes::parse("2").is_err());
    }
}
