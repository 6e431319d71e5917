//! The summary.json object of a run (keys of the DESIGN.md contract): the
//! run's facts, per-probe statistics, node facts and the `voice` measures
//! (definitions in docs/voice-measures.md).

use serde_json::{json, Map, Value};

use crate::run::RunOutput;

/// The most steps of the glottis probes a streamed run keeps for the voice
/// summary: 2¹⁷ (2.97 s at 44.1 kHz, 1 MB a probe). A longer run measures the
/// voice on the last half of this window, the steady part of a long run, and
/// its `f0_track` covers the window. Small because the band-limited measures
/// resample to at least 192 kHz (docs/voice-measures.md): a 2²⁰ window made
/// a minute of vowel_a_tract peak at 598 MB, this one at a tenth of that.
pub const VOICE_WINDOW_STEPS: u64 = 1 << 17;

/// The glottis outputs [`voice_summary`] reads; a streamed run keeps their window.
pub const VOICE_OUTPUTS: &[&str] = &["flow", "ag1", "ag2", "min_area"];

/// The node whose probes feed the `voice` metrics of summary.json.
pub const GLOTTIS_NODE: &str = "glottis";

/// The probe (of any node) whose signal gives the voice's `hnr_db` and
/// `spectral_centroid_hz`; [`voice_summary`] asks for it as output `speech`.
pub const SPEECH_PROBE: &str = "speech";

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

/// summary.json of a run (keys of the DESIGN.md contract), with `extra`
/// keys (the `voice` object, the CLI's `wav` object) added.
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

/// The `voice` object of summary.json (DESIGN.md; definitions in
/// docs/voice-measures.md), measured on the last half of the samples that
/// `probe_of(output)` gives for the glottis outputs, when the graph has a
/// node named [`GLOTTIS_NODE`] with a probe of its `flow` output. The cycle
/// and closure come from its `min_area` probe (else the smaller of
/// `ag1`/`ag2`, else the flow); `phase_lag_deg` needs `ag1` and `ag2` probes.
/// A measure that cannot be defined is null, and `null_reasons` says why.
/// `steady_from_s` counts from the first sample given; `t0_s` is that
/// sample's run time (`per_second` is in run time).
pub fn voice_summary<'a>(sample_rate_hz: f64, t0_s: f64, probe_of: impl Fn(&str) -> Option<&'a [f64]>) -> Option<Value> {
    use phonate_analysis::voice;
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
    let fs = sample_rate_hz;
    let edges = match (&ag1, &ag2) {
        (Some(a), Some(b)) => Some((a.as_slice(), b.as_slice())),
        _ => None,
    };
    let has_edges = edges.is_some();
    let signals = voice::VoiceSignals { sample_rate_hz: fs, flow_cm3_s: &flow, area_cm2: area.as_deref(), edges_cm2: edges };
    let cfg = voice::VoiceConfig::default();
    // Band-limited once for the voice measures and the perturbation measures.
    let limited = voice::LimitedSignals::of(&signals, &cfg);
    let m = voice::measure_limited(&signals, &cfg, &limited);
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
    let w_area = whole("min_area").or_else(|| match (&w1, &w2) {
        (Some(a), Some(b)) => Some(a.iter().zip(b).map(|(x, y)| x.min(*y)).collect()),
        (a, b) => a.clone().or(b.clone()),
    });
    let ws = voice::VoiceSignals { sample_rate_hz: fs, flow_cm3_s: flow_all, area_cm2: w_area.as_deref(), edges_cm2: w1.as_deref().zip(w2.as_deref()) };
    let per_second = phonate_analysis::per_second::per_second(&ws, &track, t0_s, &cfg);
    // A measure that came out non-finite (a zero-length closing phase) is null with that reason.
    let measures = [("f0_hz", m.f0_hz), ("open_quotient", m.open_quotient), ("speed_quotient", m.speed_quotient), ("peak_flow_cm3_s", m.peak_flow_cm3_s), ("min_flow_cm3_s", m.min_flow_cm3_s), ("max_flow_declination", m.max_flow_declination), ("phase_lag_deg", m.phase_lag_deg)];
    // Measures of the radiated sound, on the same steady half (docs/voice-measures.md).
    let speech = probe_of(SPEECH_PROBE).map(half);
    let hnr = speech.as_deref().and_then(|x| phonate_analysis::hnr::hnr_db(x, fs, &phonate_analysis::hnr::HnrConfig::default()));
    let centroid = speech.as_deref().and_then(|x| phonate_analysis::spectrum::spectral_centroid_hz(x, fs));
    if speech.is_none() {
        for k in ["hnr_db", "spectral_centroid_hz"] {
            reasons.insert(k.into(), json!(format!("no probe named `{SPEECH_PROBE}`: these measure the radiated sound")));
        }
    }
    let measures = [measures.as_slice(), &[("hnr_db", hnr), ("spectral_centroid_hz", centroid)]].concat();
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
        "hnr_db": num(hnr),
        "spectral_centroid_hz": num(centroid),
        "cycles": m.n_cycles,
        "steady_from_s": (flow_all.len() / 2) as f64 / fs,
        "null_reasons": reasons,
        "f0_track": f0_track,
        "per_second": serde_json::to_value(per_second).expect("measures serialize"),
        "perturbation": perturbation_json(&limited),
    }))
}

/// `voice.perturbation`: local jitter and shimmer by Praat's definitions on
/// the steady flow (docs/voice-measures.md), with its own null reasons.
fn perturbation_json(limited: &phonate_analysis::voice::LimitedSignals) -> Value {
    use phonate_analysis::perturbation::{measure_limited, PraatLimits};
    let p = measure_limited(&PraatLimits::default(), limited);
    let num = |v: Option<f64>| v.filter(|x| x.is_finite()).map_or(Value::Null, |x| json!(x));
    let reasons: Map<String, Value> = p.null_reasons.iter().map(|(k, why)| (k.to_string(), json!(why))).collect();
    json!({
        "jitter_local_percent": num(p.jitter_local_percent),
        "shimmer_local_percent": num(p.shimmer_local_percent),
        "shimmer_local_db": num(p.shimmer_local_db),
        "pulses": p.n_pulses,
        "null_reasons": reasons,
    })
}

/// summary.json's `warnings`: values outside the physiological range a
/// kind declares, a low sample rate, few steps (`Graph::warnings`).
pub fn warnings(g: &phonate_core::Graph) -> Value {
    json!(g.warnings().iter().map(ToString::to_string).collect::<Vec<_>>())
}

/// (output, probe name) of each probe of `g`'s glottis that
/// [`voice_summary`] reads ([`VOICE_OUTPUTS`]).
/// The probe named [`SPEECH_PROBE`] comes as output `speech`.
pub fn voice_probes(g: &phonate_core::Graph) -> Vec<(String, String)> {
    let mut v: Vec<(String, String)> = g.probes.iter().filter(|p| p.node == GLOTTIS_NODE && VOICE_OUTPUTS.contains(&p.output.as_str())).map(|p| (p.output.clone(), p.name.clone())).collect();
    v.extend(g.probes.iter().filter(|p| p.name == SPEECH_PROBE).map(|p| (SPEECH_PROBE.to_string(), p.name.clone())));
    v
}

/// Extra summary.json keys of a run of `g` (the `voice` object when there
/// is a glottis), measured on the samples `r` holds.
pub fn summary_extra(g: &phonate_core::Graph, r: &RunOutput) -> Map<String, Value> {
    summary_extra_of(r, &voice_probes(g))
}

/// [`summary_extra`] with the glottis probes already found
/// ([`voice_probes`]); the samples `r` holds start at `r.first_kept_step`.
pub fn summary_extra_of(r: &RunOutput, voice: &[(String, String)]) -> Map<String, Value> {
    let probe_of = |output: &str| voice.iter().find(|(o, _)| o == output).and_then(|(_, name)| r.probe(name));
    let mut m = Map::new();
    if let Some(mut v) = voice_summary(r.sample_rate_hz, r.first_kept_step as f64 / r.sample_rate_hz, probe_of) {
        // The voice window of a long streamed run starts after step 0.
        if let Some(t) = v.get_mut("steady_from_s").and_then(|t| t.as_f64().map(|x| (t, x))) {
            *t.0 = json!(t.1 + r.first_kept_step as f64 / r.sample_rate_hz);
        }
        m.insert("voice".into(), v);
    }
    m
}

/// What the streamed `phonate run` keeps of an in-memory run `r` for its
/// summary: the same facts and statistics, and of the `voice` probes only
/// the last [`VOICE_WINDOW_STEPS`] samples (copied; other probes hold none).
/// Its summary ([`summary_json`] with [`summary_extra_of`]) is the CLI's
/// summary.json of the same run.
pub fn streamed_view(r: &RunOutput, voice: &[(String, String)]) -> RunOutput {
    let first_kept = r.steps.saturating_sub(VOICE_WINDOW_STEPS);
    let probes = r
        .probes
        .iter()
        .map(|(name, unit, audio, x)| {
            let kept = if voice.iter().any(|(_, n)| n == name) { x[(first_kept as usize).min(x.len())..].to_vec() } else { Vec::new() };
            (name.clone(), unit.clone(), *audio, kept)
        })
        .collect();
    RunOutput {
        graph_file: r.graph_file.clone(),
        sample_rate_hz: r.sample_rate_hz,
        duration_s: r.duration_s,
        steps: r.steps,
        wall_time_s: r.wall_time_s,
        newton_iterations: r.newton_iterations,
        low_rank_refreshes: r.low_rank_refreshes,
        probes,
        first_kept_step: first_kept,
        stats: r.stats.clone(),
        metadata: r.metadata.clone(),
    }
}
