//! A run in time: build the circuit, step it to the end, hand each step's
//! probe values to a sink (in-memory buffers here; the CLI's streamed
//! signals.csv and WAV writers are another sink), and keep the streamed
//! min/max/RMS of every probe.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use phonate_core::circuit::{Circuit, Probe};
use phonate_core::transient::Transient;
use phonate_core::Graph;

use crate::Error;

/// The sampled probes of one run.
pub struct RunOutput {
    pub graph_file: String,
    pub sample_rate_hz: f64,
    pub duration_s: f64,
    pub steps: u64,
    pub wall_time_s: f64,
    pub newton_iterations: u64,
    /// Refreshes of the low-rank fast path's reference factorization.
    pub low_rank_refreshes: u64,
    /// (probe name, unit, audio, samples). A streamed run keeps only the
    /// voice window of the probes [`crate::summary::voice_summary`] reads,
    /// and no samples of the others.
    pub probes: Vec<(String, String, bool, Vec<f64>)>,
    /// The step of each probe's first kept sample (0 unless streamed and longer than the window).
    pub first_kept_step: u64,
    /// Streamed min, max and RMS of every probe over the whole run, in probe order.
    pub stats: Vec<Stats>,
    /// node → metadata
    pub metadata: Vec<(String, Vec<(&'static str, String)>)>,
}

impl RunOutput {
    pub fn probe(&self, name: &str) -> Option<&[f64]> {
        self.probes.iter().find(|p| p.0 == name).map(|p| p.3.as_slice())
    }
}

/// min, max and the sum of squares of a signal, taken one sample at a time.
#[derive(Clone, Copy, Debug)]
pub struct Stats {
    pub min: f64,
    pub max: f64,
    pub sum_sq: f64,
    pub n: u64,
}

impl Default for Stats {
    fn default() -> Self {
        Stats { min: f64::INFINITY, max: f64::NEG_INFINITY, sum_sq: 0.0, n: 0 }
    }
}

impl Stats {
    pub fn push(&mut self, v: f64) {
        self.min = self.min.min(v);
        self.max = self.max.max(v);
        self.sum_sq += v * v;
        self.n += 1;
    }
    pub fn min_max_rms(&self) -> (f64, f64, f64) {
        let rms = if self.n == 0 { 0.0 } else { (self.sum_sq / self.n as f64).sqrt() };
        (self.min, self.max, rms)
    }
}

/// How a caller watches and stops a run: `progress(done, total)` every
/// [`CHECK_EVERY_STEPS`] steps, and a `cancel` flag checked as often (a
/// set flag ends the run with [`Error::Interrupted`]).
#[derive(Clone, Copy, Default)]
pub struct RunControl<'a> {
    pub cancel: Option<&'a AtomicBool>,
    pub progress: Option<&'a (dyn Fn(u64, u64) + Sync)>,
}

/// Steps between two looks at the cancel flag and the progress callback:
/// 4096 steps are about 10 to 100 ms of a run at 44.1 kHz, so a Ctrl-C
/// stops a run well within a second, and a check costs nothing per step.
pub const CHECK_EVERY_STEPS: u64 = 4096;

/// The number of steps of a loaded graph's run.
pub fn steps_of(g: &Graph) -> u64 {
    (g.solver.duration_s * g.solver.sample_rate_hz).round() as u64
}

/// Builds and runs a loaded graph, keeping every sample in memory (Python,
/// plot, compare, sweep and the tests).
pub fn simulate(g: &Graph, ctl: RunControl) -> Result<RunOutput, Error> {
    let mut cols = probe_columns(g)?;
    let mut r = step_all(g, ctl, |_, values, _| {
        for (c, v) in cols.iter_mut().zip(values) {
            c.push(*v);
        }
        Ok::<(), Error>(())
    })?;
    for (p, c) in r.probes.iter_mut().zip(cols) {
        p.3 = c;
    }
    Ok(r)
}

/// One sample buffer per probe with room for the whole run of `g`, taken
/// before it starts: a run too long for this machine's memory is bad input
/// (exit 2), not a failure after minutes of stepping.
pub(crate) fn probe_columns(g: &Graph) -> Result<Vec<Vec<f64>>, Error> {
    let steps = steps_of(g);
    let n_probes = g.probes.len();
    let mut cols: Vec<Vec<f64>> = Vec::with_capacity(n_probes);
    for _ in 0..n_probes {
        let mut c = Vec::new();
        c.try_reserve_exact(steps as usize).map_err(|_| {
            Error::BadInput(format!(
                "{}: solver: duration_s: {} steps of {n_probes} probes need {:.1} GB of memory, which is not available; shorten duration_s or lower sample_rate_hz",
                g.file,
                steps,
                steps as f64 * n_probes as f64 * 8.0 / 1e9
            ))
        })?;
        cols.push(c);
    }
    Ok(cols)
}

/// The metadata of the circuit's nodes that have any (summary.json's `nodes`).
pub(crate) fn node_metadata(c: &Circuit) -> Vec<(String, Vec<(&'static str, String)>)> {
    (0..c.element_names().len()).map(|i| (c.element_names()[i].clone(), c.element(i).metadata())).filter(|m| !m.1.is_empty()).collect()
}

/// What a finished run of `g` on `tr` gives: `samples` per probe (empty
/// when not kept), the streamed `stats`, the nodes' metadata.
pub(crate) fn run_output(g: &Graph, tr: &Transient, wall_time_s: f64, samples: Vec<Vec<f64>>, stats: Vec<Stats>, metadata: Vec<(String, Vec<(&'static str, String)>)>) -> RunOutput {
    let (fs, steps) = (g.solver.sample_rate_hz, steps_of(g));
    let probes = tr.circuit.probes.iter().zip(samples).map(|(p, c)| (p.name.clone(), p.info.unit.to_string(), p.info.audio, c)).collect();
    RunOutput {
        graph_file: g.file.clone(),
        sample_rate_hz: fs,
        duration_s: steps as f64 / fs,
        steps,
        wall_time_s,
        newton_iterations: tr.newton_iterations,
        low_rank_refreshes: tr.low_rank_refreshes,
        probes,
        first_kept_step: 0,
        stats,
        metadata,
    }
}

/// Steps the graph to the end, handing each step's probe values (all finite)
/// to `sink` with the step's index; the probes of the result hold no samples.
/// The sink's error type is the caller's, so a file writer keeps its messages.
pub fn step_all<E: From<Error>>(g: &Graph, ctl: RunControl, mut sink: impl FnMut(u64, &[f64], &[Probe]) -> Result<(), E>) -> Result<RunOutput, E> {
    let circuit = Circuit::build(g).map_err(Error::from)?;
    let metadata = node_metadata(&circuit);
    let mut tr = Transient::new(circuit).map_err(Error::from)?;
    let fs = g.solver.sample_rate_hz;
    let steps = steps_of(g);
    let mut stats = vec![Stats::default(); tr.circuit.probes.len()];
    let start = Instant::now();
    for k in 0..steps {
        if k % CHECK_EVERY_STEPS == 0 {
            if ctl.cancel.is_some_and(|c| c.load(Ordering::Relaxed)) {
                return Err(Error::Interrupted.into());
            }
            if let Some(p) = ctl.progress {
                p(k, steps);
            }
        }
        tr.step().map_err(Error::from)?;
        let values = tr.probe_values();
        if let Some(i) = values.iter().position(|v| !v.is_finite()) {
            return Err(non_finite_probe(&tr.circuit.probes[i].name, k + 1, fs, values[i]).into());
        }
        for (s, v) in stats.iter_mut().zip(values) {
            s.push(*v);
        }
        sink(k, values, &tr.circuit.probes)?;
    }
    let wall = start.elapsed().as_secs_f64();
    let empty = tr.circuit.probes.iter().map(|_| Vec::new()).collect();
    Ok(run_output(g, &tr, wall, empty, stats, metadata))
}

/// A probe that left the finite numbers: the run has failed (exit 1), whether
/// or not the solver's unknowns stayed finite (a probe may divide by a tiny
/// parameter, as the radiated pressure does by the microphone distance).
pub fn non_finite_probe(name: &str, step: u64, fs: f64, value: f64) -> Error {
    Error::Failure(format!(
        "probe `{name}` is {value} at t = {} s (step {step}); the run stopped and wrote nothing. Check the parameters of the probe's node",
        phonate_core::error::fmt_value(step as f64 / fs)
    ))
}
