//! `phonate run GRAPH --out DIR`: a transient simulation.

use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::time::Instant;

use clap::Args;
use serde_json::{json, Map, Value};

use super::{create_dir, load_graph, GraphArgs};
use crate::output;
use crate::CliError;

#[derive(Args, Debug)]
pub struct RunArgs {
    #[command(flatten)]
    pub graph: GraphArgs,
    /// Output directory.
    #[arg(long)]
    pub out: PathBuf,
}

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
    /// (probe name, unit, audio, samples)
    pub probes: Vec<(String, String, bool, Vec<f64>)>,
    /// node → metadata
    pub metadata: Vec<(String, Vec<(&'static str, String)>)>,
}

impl RunOutput {
    pub fn probe(&self, name: &str) -> Option<&[f64]> {
        self.probes.iter().find(|p| p.0 == name).map(|p| p.3.as_slice())
    }
}

/// Builds and runs a loaded graph; `progress` shows a bar on a terminal.
pub fn simulate(g: &phonate_core::Graph, progress: bool) -> Result<RunOutput, CliError> {
    let circuit = phonate_core::circuit::Circuit::build(g)?;
    let metadata: Vec<(String, Vec<(&'static str, String)>)> =
        (0..circuit.element_names().len()).map(|i| (circuit.element_names()[i].clone(), circuit.element(i).metadata())).filter(|m| !m.1.is_empty()).collect();
    let mut tr = phonate_core::transient::Transient::new(circuit)?;
    let fs = g.solver.sample_rate_hz;
    let steps = (g.solver.duration_s * fs).round() as u64;
    let n_probes = tr.circuit.probes.len();
    let mut cols: Vec<Vec<f64>> = Vec::with_capacity(n_probes);
    for _ in 0..n_probes {
        let mut c = Vec::new();
        c.try_reserve_exact(steps as usize).map_err(|_| {
            CliError::BadInput(format!(
                "{}: solver: duration_s: {} steps of {n_probes} probes need {:.1} GB of memory, which is not available; shorten duration_s or lower sample_rate_hz",
                g.file,
                steps,
                steps as f64 * n_probes as f64 * 8.0 / 1e9
            ))
        })?;
        cols.push(c);
    }
    let bar = if progress && steps > 20_000 && std::io::stderr().is_terminal() {
        let b = indicatif::ProgressBar::new(steps);
        b.set_style(indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} steps {eta}").unwrap());
        Some(b)
    } else {
        None
    };
    let start = Instant::now();
    for k in 0..steps {
        tr.step()?;
        for (c, v) in cols.iter_mut().zip(tr.probe_values()) {
            c.push(*v);
        }
        if let Some(b) = &bar {
            if k % 4096 == 0 {
                b.set_position(k);
            }
        }
    }
    let wall = start.elapsed().as_secs_f64();
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    let probes = tr.circuit.probes.iter().zip(cols).map(|(p, c)| (p.name.clone(), p.info.unit.to_string(), p.info.audio, c)).collect();
    Ok(RunOutput {
        graph_file: g.file.clone(),
        sample_rate_hz: fs,
        duration_s: steps as f64 / fs,
        steps,
        wall_time_s: wall,
        newton_iterations: tr.newton_iterations,
        low_rank_refreshes: tr.low_rank_refreshes,
        probes,
        metadata,
    })
}

/// summary.json of a run (keys of the DESIGN.md contract).
pub fn summary_json(r: &RunOutput, extra: Map<String, Value>) -> Value {
    let mut probes = Map::new();
    for (name, unit, _, x) in &r.probes {
        let (min, max, rms) = output::stats(x);
        probes.insert(name.clone(), json!({"unit": unit, "min": min, "max": max, "rms": rms}));
    }
    let mut nodes = Map::new();
    for (n, m) in &r.metadata {
        nodes.insert(n.clone(), Value::Object(m.iter().map(|(k, v)| (k.to_string(), Value::String(v.clone()))).collect()));
    }
    let mut s = json!({
        "graph": r.graph_file,
        "sample_rate_hz": r.sample_rate_hz,
        "duration_s": r.duration_s,
        "steps": r.steps,
        "wall_time_s": r.wall_time_s,
        "realtime_factor": if r.wall_time_s > 0.0 { r.duration_s / r.wall_time_s } else { f64::INFINITY },
        "newton_iterations_per_step": r.newton_iterations as f64 / r.steps.max(1) as f64,
        "low_rank_refreshes": r.low_rank_refreshes,
        "probes": probes,
        "nodes": nodes,
    });
    if let Value::Object(o) = &mut s {
        o.extend(extra);
    }
    s
}

/// Writes signals.csv, one WAV per audio probe and summary.json into `dir`.
pub fn write_outputs(r: &RunOutput, dir: &Path, extra: Map<String, Value>) -> Result<Value, CliError> {
    create_dir(dir)?;
    let names: Vec<String> = r.probes.iter().map(|p| format!("{}_{}", p.0, p.1)).collect();
    let cols: Vec<Vec<f64>> = r.probes.iter().map(|p| p.3.clone()).collect();
    output::write_signals_csv(&dir.join("signals.csv"), 1.0 / r.sample_rate_hz, &names, &cols)?;
    let mut wavs = Map::new();
    for (name, unit, audio, x) in &r.probes {
        if *audio {
            let fs = output::write_wav(&dir.join(format!("{name}.wav")), r.sample_rate_hz, x)?;
            wavs.insert(name.clone(), json!({"file": format!("{name}.wav"), "full_scale": fs, "unit": unit}));
        }
    }
    let mut extra = extra;
    extra.insert("wav".into(), Value::Object(wavs));
    let s = summary_json(r, extra);
    std::fs::write(dir.join("summary.json"), serde_json::to_string_pretty(&s).unwrap()).map_err(|e| CliError::Failure(format!("cannot write summary.json: {e}")))?;
    Ok(s)
}

/// The node whose probes feed the `voice` metrics of summary.json.
pub const GLOTTIS_NODE: &str = "glottis";

/// The `voice` object of summary.json (DESIGN.md; definitions in
/// docs/voice-measures.md), measured on the last half of the run, when the
/// graph has a node named [`GLOTTIS_NODE`] with a probe of its `flow` output.
/// The cycle and closure come from its `min_area` probe (else the smaller of
/// `ag1`/`ag2`, else the flow); `phase_lag_deg` needs `ag1` and `ag2` probes.
/// A measure that cannot be defined is null, and `null_reasons` says why.
pub fn voice_summary(g: &phonate_core::Graph, r: &RunOutput) -> Option<Value> {
    use phonate_analysis::voice;
    let probe_of = |output: &str| g.probes.iter().find(|p| p.node == GLOTTIS_NODE && p.output == output).and_then(|p| r.probe(&p.name));
    let flow_all = probe_of("flow")?;
    let half = |x: &[f64]| x[x.len() / 2..].to_vec();
    let flow = half(flow_all);
    let (ag1, ag2) = (probe_of("ag1").map(half), probe_of("ag2").map(half));
    let area = match (probe_of("min_area").map(half), &ag1, &ag2) {
        (Some(a), _, _) => Some(a),
        (None, Some(a), Some(b)) => Some(a.iter().zip(b).map(|(x, y)| x.min(*y)).collect()),
        (None, Some(a), None) | (None, None, Some(a)) => Some(a.clone()),
        _ => None,
    };
    let fs = r.sample_rate_hz;
    let edges = match (&ag1, &ag2) {
        (Some(a), Some(b)) => Some((a.as_slice(), b.as_slice())),
        _ => None,
    };
    let signals = voice::VoiceSignals { sample_rate_hz: fs, flow_cm3_s: &flow, area_cm2: area.as_deref(), edges_cm2: edges };
    let m = voice::measure(&signals, &voice::VoiceConfig::default());
    let num = |v: Option<f64>| v.filter(|x| x.is_finite()).map_or(Value::Null, |x| json!(x));
    let reasons: Map<String, Value> = m.null_reasons.iter().map(|(k, why)| (k.to_string(), json!(why))).collect();
    // The F0 contour over the whole run (onsets and glides included), on the
    // folds' area where the glottis reports one.
    let track_signal = probe_of("min_area").or(probe_of("ag1")).unwrap_or(flow_all);
    let f0_track: Vec<Value> = phonate_analysis::f0_track::f0_track(track_signal, fs).into_iter().map(|(t, f)| json!({"t_s": t, "f0_hz": f})).collect();
    Some(json!({
        "f0_hz": num(m.f0_hz),
        "open_quotient": num(m.open_quotient),
        "speed_quotient": num(m.speed_quotient),
        "peak_flow_cm3_s": num(m.peak_flow_cm3_s),
        "min_flow_cm3_s": num(m.min_flow_cm3_s),
        "max_flow_declination": num(m.max_flow_declination),
        "phase_lag_deg": num(m.phase_lag_deg),
        "cycles": m.n_cycles,
        "steady_from_s": (flow_all.len() / 2) as f64 / fs,
        "null_reasons": reasons,
        "f0_track": f0_track,
    }))
}

/// Extra summary.json keys of a run of `g` (the `voice` object when there is a glottis).
pub fn summary_extra(g: &phonate_core::Graph, r: &RunOutput) -> Map<String, Value> {
    let mut m = Map::new();
    if let Some(v) = voice_summary(g, r) {
        m.insert("voice".into(), v);
    }
    m
}

pub fn run(a: &RunArgs, out: &mut dyn Write, _err: &mut dyn Write) -> Result<(), CliError> {
    let g = load_graph(&a.graph)?;
    // Before the run, so a bad --out does not cost a long simulation.
    create_dir(&a.out)?;
    let r = simulate(&g, true)?;
    let s = write_outputs(&r, &a.out, summary_extra(&g, &r))?;
    let _ = writeln!(
        out,
        "{}: {} steps ({:.3} s at {} Hz) in {:.3} s wall, {:.1}x real time -> {}",
        g.file,
        r.steps,
        r.duration_s,
        phonate_core::error::fmt_value(r.sample_rate_hz),
        r.wall_time_s,
        s["realtime_factor"].as_f64().unwrap_or(0.0),
        a.out.display()
    );
    Ok(())
}
