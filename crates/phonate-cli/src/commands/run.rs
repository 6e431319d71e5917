//! `phonate run GRAPH --out DIR`: a transient simulation.

use std::io::{IsTerminal, Write};
use std::path::PathBuf;
use std::time::Instant;

use clap::Args;
use serde_json::{json, Map, Value};

use super::{load_graph, GraphArgs};
use crate::outdir::OutDir;
use phonate_core::circuit::Probe;
use crate::output;
use crate::stream::Streams;
use crate::CliError;

#[derive(Args, Debug)]
pub struct RunArgs {
    #[command(flatten)]
    pub graph: GraphArgs,
    /// Output directory.
    #[arg(long)]
    pub out: PathBuf,
    /// WAV format: pcm16 (normalized, for listening) or float (32-bit, pressure in Pa).
    #[arg(long, value_enum, default_value_t = output::WavFormat::Pcm16)]
    pub wav: output::WavFormat,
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
    /// (probe name, unit, audio, samples). A streamed run ([`simulate_streamed`])
    /// keeps only the voice window of the probes [`voice_summary`] reads, and
    /// no samples of the others.
    pub probes: Vec<(String, String, bool, Vec<f64>)>,
    /// The step of each probe's first kept sample (0 unless streamed and longer than the window).
    pub first_kept_step: u64,
    /// Streamed min, max and RMS of every probe over the whole run, in probe order.
    pub stats: Vec<output::Stats>,
    /// node → metadata
    pub metadata: Vec<(String, Vec<(&'static str, String)>)>,
}

impl RunOutput {
    pub fn probe(&self, name: &str) -> Option<&[f64]> {
        self.probes.iter().find(|p| p.0 == name).map(|p| p.3.as_slice())
    }
}

/// The most steps of the glottis probes a streamed run keeps for the voice
/// summary: 2¹⁷ (2.97 s at 44.1 kHz, 1 MB a probe). A longer run measures the
/// voice on the last half of this window, the steady part of a long run, and
/// its `f0_track` covers the window. Small because the band-limited measures
/// resample to at least 192 kHz (docs/voice-measures.md): a 2²⁰ window made
/// a minute of vowel_a_tract peak at 598 MB, this one at a tenth of that.
pub const VOICE_WINDOW_STEPS: u64 = 1 << 17;

/// The glottis outputs [`voice_summary`] reads; a streamed run keeps their window.
pub const VOICE_OUTPUTS: &[&str] = &["flow", "ag1", "ag2", "min_area"];

/// Builds and runs a loaded graph, keeping every sample in memory (plot,
/// compare, sweep and the tests); `progress` shows a bar on a terminal.
pub fn simulate(g: &phonate_core::Graph, progress: bool) -> Result<RunOutput, CliError> {
    let steps = (g.solver.duration_s * g.solver.sample_rate_hz).round() as u64;
    let n_probes = g.probes.len();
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
    let mut r = step_all(g, progress, |_, values, _| {
        for (c, v) in cols.iter_mut().zip(values) {
            c.push(*v);
        }
        Ok(())
    })?;
    for (p, c) in r.probes.iter_mut().zip(cols) {
        p.3 = c;
    }
    Ok(r)
}

/// Builds and runs a loaded graph, writing signals.csv and the WAVs into `od`
/// as it goes; memory is bounded by [`VOICE_WINDOW_STEPS`] whatever the duration.
pub fn simulate_streamed(g: &phonate_core::Graph, progress: bool, od: &OutDir, wav: output::WavFormat) -> Result<(RunOutput, Map<String, Value>), CliError> {
    let steps = (g.solver.duration_s * g.solver.sample_rate_hz).round() as u64;
    let first_kept = steps.saturating_sub(VOICE_WINDOW_STEPS);
    let keep: Vec<bool> = g.probes.iter().map(|p| p.node == GLOTTIS_NODE && VOICE_OUTPUTS.contains(&p.output.as_str())).collect();
    let mut windows: Vec<Vec<f64>> = keep.iter().map(|k| if *k { Vec::with_capacity((steps - first_kept) as usize) } else { Vec::new() }).collect();
    let mut streams: Option<Streams> = None;
    let mut r = step_all(g, progress, |k, values, probes| {
        let streams = match &mut streams {
            Some(s) => s,
            None => streams.insert(Streams::open(od, &probe_columns(probes), g.solver.sample_rate_hz, wav)?),
        };
        streams.push(k, values).map_err(|e| od.failed(&format!("cannot write signals.csv or a WAV: {e}")))?;
        if k >= first_kept {
            for ((w, v), keep) in windows.iter_mut().zip(values).zip(&keep) {
                if *keep {
                    w.push(*v);
                }
            }
        }
        Ok(())
    })?;
    let wavs = streams.expect("a run has at least one step (validated)").finish(od)?;
    for (p, w) in r.probes.iter_mut().zip(windows) {
        p.3 = w;
    }
    r.first_kept_step = first_kept;
    Ok((r, wavs))
}

/// (name, unit, audio) of each probe, in probe order.
fn probe_columns(probes: &[Probe]) -> Vec<(String, String, bool)> {
    probes.iter().map(|p| (p.name.clone(), p.info.unit.to_string(), p.info.audio)).collect()
}

/// Steps the graph to the end, handing each step's probe values (all finite)
/// to `sink` with the step's index; the probes of the result hold no samples.
fn step_all(g: &phonate_core::Graph, progress: bool, mut sink: impl FnMut(u64, &[f64], &[Probe]) -> Result<(), CliError>) -> Result<RunOutput, CliError> {
    let circuit = phonate_core::circuit::Circuit::build(g)?;
    let metadata: Vec<(String, Vec<(&'static str, String)>)> =
        (0..circuit.element_names().len()).map(|i| (circuit.element_names()[i].clone(), circuit.element(i).metadata())).filter(|m| !m.1.is_empty()).collect();
    let mut tr = phonate_core::transient::Transient::new(circuit)?;
    let fs = g.solver.sample_rate_hz;
    let steps = (g.solver.duration_s * fs).round() as u64;
    let mut stats = vec![output::Stats::default(); tr.circuit.probes.len()];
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
        let values = tr.probe_values();
        if let Some(i) = values.iter().position(|v| !v.is_finite()) {
            return Err(non_finite_probe(&tr.circuit.probes[i].name, k + 1, fs, values[i]));
        }
        for (s, v) in stats.iter_mut().zip(values) {
            s.push(*v);
        }
        sink(k, values, &tr.circuit.probes)?;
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
    let probes = tr.circuit.probes.iter().map(|p| (p.name.clone(), p.info.unit.to_string(), p.info.audio, Vec::new())).collect();
    Ok(RunOutput {
        graph_file: g.file.clone(),
        sample_rate_hz: fs,
        duration_s: steps as f64 / fs,
        steps,
        wall_time_s: wall,
        newton_iterations: tr.newton_iterations,
        low_rank_refreshes: tr.low_rank_refreshes,
        probes,
        first_kept_step: 0,
        stats,
        metadata,
    })
}

/// A probe that left the finite numbers: the run has failed (exit 1), whether
/// or not the solver's unknowns stayed finite (a probe may divide by a tiny
/// parameter, as the radiated pressure does by the microphone distance).
pub fn non_finite_probe(name: &str, step: u64, fs: f64, value: f64) -> CliError {
    CliError::Failure(format!(
        "probe `{name}` is {value} at t = {} s (step {step}); the run stopped and wrote nothing. Check the parameters of the probe's node",
        phonate_core::error::fmt_value(step as f64 / fs)
    ))
}

/// A node fact as JSON: a number, boolean or list of numbers stays one
/// (`"5.0273"` → `5.0273`, `"[0.125, 0.025]"` → an array); anything else
/// (a model name, a file, "4 x 8") is a string.
pub fn typed_fact(v: &str) -> Value {
    let t = v.trim();
    if let Ok(b) = t.parse::<bool>() {
        return Value::Bool(b);
    }
    if let Ok(x) = t.parse::<f64>() {
        // Integers stay integers ("44" → 44, not 44.0); non-finite values have no JSON number.
        return match t.parse::<i64>() {
            Ok(i) => json!(i),
            Err(_) if x.is_finite() => json!(x),
            Err(_) => Value::String(v.to_string()),
        };
    }
    if let Some(inner) = t.strip_prefix('[').and_then(|r| r.strip_suffix(']')) {
        let items: Vec<Value> = inner.split(',').map(str::trim).filter(|s| !s.is_empty()).map(typed_fact).collect();
        if items.iter().all(|i| i.is_number() || i.is_boolean()) {
            return Value::Array(items);
        }
    }
    Value::String(v.to_string())
}

/// summary.json of a run (keys of the DESIGN.md contract).
pub fn summary_json(r: &RunOutput, extra: Map<String, Value>) -> Value {
    let mut probes = Map::new();
    for ((name, unit, _, _), st) in r.probes.iter().zip(&r.stats) {
        let (min, max, rms) = st.min_max_rms();
        probes.insert(name.clone(), json!({"unit": unit, "min": min, "max": max, "rms": rms}));
    }
    let mut nodes = Map::new();
    for (n, m) in &r.metadata {
        nodes.insert(n.clone(), Value::Object(m.iter().map(|(k, v)| (k.to_string(), typed_fact(v))).collect()));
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

/// Writes signals.csv, one WAV per audio probe and summary.json of an
/// in-memory run into `od`.
pub fn write_outputs(r: &RunOutput, od: &OutDir, extra: Map<String, Value>, wav: output::WavFormat) -> Result<Value, CliError> {
    let names: Vec<String> = r.probes.iter().map(|p| format!("{}_{}", p.0, p.1)).collect();
    let cols: Vec<Vec<f64>> = r.probes.iter().map(|p| p.3.clone()).collect();
    let mut csv = od.create("signals.csv")?;
    output::write_signals_csv(&mut csv, 1.0 / r.sample_rate_hz, &names, &cols).map_err(|e| od.failed(&format!("cannot write signals.csv: {e}")))?;
    let mut wavs = Map::new();
    for (name, unit, audio, x) in &r.probes {
        if *audio {
            let file = format!("{name}.wav");
            let entry = output::write_wav(od.create(&file)?, r.sample_rate_hz, x, wav, &file, unit).map_err(|e| od.failed(&format!("cannot write {file}: {e}")))?;
            wavs.insert(name.clone(), entry);
        }
    }
    write_summary(r, od, extra, wavs)
}

/// Writes summary.json with its `wav` object.
fn write_summary(r: &RunOutput, od: &OutDir, extra: Map<String, Value>, wavs: Map<String, Value>) -> Result<Value, CliError> {
    let mut extra = extra;
    extra.insert("wav".into(), Value::Object(wavs));
    let s = summary_json(r, extra);
    od.write("summary.json", serde_json::to_string_pretty(&s).expect("a JSON value serializes").as_bytes())?;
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
    let has_edges = edges.is_some();
    let signals = voice::VoiceSignals { sample_rate_hz: fs, flow_cm3_s: &flow, area_cm2: area.as_deref(), edges_cm2: edges };
    let m = voice::measure(&signals, &voice::VoiceConfig::default());
    let num = |v: Option<f64>| v.filter(|x| x.is_finite()).map_or(Value::Null, |x| json!(x));
    let mut reasons: Map<String, Value> = m.null_reasons.iter().map(|(k, why)| (k.to_string(), json!(why))).collect();
    if !has_edges {
        reasons.entry("phase_lag_deg").or_insert(json!(format!("no `ag1` and `ag2` probes of node `{GLOTTIS_NODE}`: the phase lag is that of a mass model's upper edge behind its lower one")));
    }
    // The F0 contour over the whole run (onsets and glides included), on the
    // folds' area where the glottis reports one.
    let track_signal = probe_of("min_area").or(probe_of("ag1")).unwrap_or(flow_all);
    let track = phonate_analysis::f0_track::f0_track(track_signal, fs);
    let f0_track: Vec<Value> = track.iter().map(|(t, f)| json!({"t_s": t, "f0_hz": f})).collect();
    // Each second of the run by itself, on the whole kept signals (docs/voice-measures.md).
    let whole = |o: &str| probe_of(o).map(<[f64]>::to_vec);
    let (w1, w2) = (whole("ag1"), whole("ag2"));
    let w_area = whole("min_area").or_else(|| match (&w1, &w2) { (Some(a), Some(b)) => Some(a.iter().zip(b).map(|(x, y)| x.min(*y)).collect()), (a, b) => a.clone().or(b.clone()) });
    let ws = voice::VoiceSignals { sample_rate_hz: fs, flow_cm3_s: flow_all, area_cm2: w_area.as_deref(), edges_cm2: w1.as_deref().zip(w2.as_deref()) };
    let per_second = phonate_analysis::per_second::per_second(&ws, &track, r.first_kept_step as f64 / fs, &voice::VoiceConfig::default());
    // A measure that came out non-finite (a zero-length closing phase) is null with that reason.
    let measures = [("f0_hz", m.f0_hz), ("open_quotient", m.open_quotient), ("speed_quotient", m.speed_quotient), ("peak_flow_cm3_s", m.peak_flow_cm3_s), ("min_flow_cm3_s", m.min_flow_cm3_s), ("max_flow_declination", m.max_flow_declination), ("phase_lag_deg", m.phase_lag_deg)];
    for (k, v) in measures.iter().filter(|(_, v)| num(*v).is_null()) {
        let why = v.map_or("the analysis could not define it on this run".to_string(), |x| format!("it came out non-finite ({})", phonate_core::error::fmt_value(x)));
        reasons.entry(k.to_string()).or_insert(json!(why));
    }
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
        "per_second": serde_json::to_value(per_second).expect("measures serialize"),
    }))
}

/// Extra summary.json keys of a run of `g` (the `voice` object when there is a glottis).
pub fn summary_extra(g: &phonate_core::Graph, r: &RunOutput) -> Map<String, Value> {
    let mut m = Map::new();
    if let Some(mut v) = voice_summary(g, r) {
        // The voice window of a long streamed run starts after step 0.
        if let Some(t) = v.get_mut("steady_from_s").and_then(|t| t.as_f64().map(|x| (t, x))) {
            *t.0 = json!(t.1 + r.first_kept_step as f64 / r.sample_rate_hz);
        }
        m.insert("voice".into(), v);
    }
    m
}

pub fn run(a: &RunArgs, out: &mut dyn Write, err: &mut dyn Write) -> Result<(), CliError> {
    let g = load_graph(&a.graph)?;
    super::check::print_warnings(&g, err);
    // Before the run, so a bad --out does not cost a long simulation.
    let od = OutDir::begin(&a.out)?;
    let (r, s) = od.finish(|od| {
        let (r, wavs) = simulate_streamed(&g, true, od, a.wav)?;
        let mut extra = summary_extra(&g, &r);
        extra.insert("warnings".into(), json!(g.warnings().iter().map(ToString::to_string).collect::<Vec<_>>()));
        let s = write_summary(&r, od, extra, wavs)?;
        Ok((r, s))
    })?;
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
