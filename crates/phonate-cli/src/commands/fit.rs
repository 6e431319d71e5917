//! `phonate fit --area AREA.csv [--egg EGG.csv] --out DIR`: fits the
//! Childers–Wu ribbon model to a measured glottal area (and EGG) by simulated
//! annealing (Childers A10.8, Fig. A10.31; Wu 1996). The optimizer, the
//! objective and the error distance are documented in `phonate_glottogram::fit`.
//!
//! Inputs: CSV files with a time column (s) and a value column (area in cm²;
//! EGG in arbitrary units proportional to the tissue impedance, i.e. higher
//! with less contact); a first line that does not start with a number is a
//! header; `#` lines are comments. Or WAV files (16/24/32-bit PCM or 32-bit
//! float; `FILE.wav#N` picks channel N, from 1): float samples as written,
//! integer PCM as a fraction of full scale, so an area WAV in PCM is read in
//! cm² of its full scale. The two files may
//! have different sample rates: both are resampled to 128 samples per cycle of
//! the area's F0 over their common whole cycles.
//!
//! Writes `DIR/fit.json` (`parameters`: the `ribbon_glottis` fields and their
//! fitted values; `error_distance`; `iterations`; `seed`; and more),
//! `DIR/fit.png` (measured and model waveforms overlaid, as Fig. A10.31) and
//! `DIR/fitted.ron` (graphs/ribbon_a.ron with the fitted glottis; its tract
//! area file is copied next to it, so `phonate run DIR/fitted.ron` works from
//! anywhere).

use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::time::Instant;

use clap::{Args, ValueEnum};
use phonate_glottogram::fit::{fit_ribbon, progress_total, AreaMeasure, FitConfig, FitError, FitResult, Waveform};
use phonate_plot::lines::{stacked_png, Panel, Series};
use serde_json::{json, Map, Value};

use crate::outdir::OutDir;
use crate::CliError;

/// The graph the fitted glottis is written into, and the tract area file it reads.
const TEMPLATE_GRAPH: &str = include_str!("../../../../graphs/ribbon_a.ron");
const TEMPLATE_AREAS_FILE: &str = "../data/story1996_letalker_44sections.csv";
const AREAS_CSV: &str = include_str!("../../../../data/story1996_letalker_44sections.csv");
const AREAS_COPY: &str = "story1996_letalker_44sections.csv";

#[derive(Clone, Copy, Debug, ValueEnum)]
pub enum AreaKind {
    /// Projected area (A10.7.1.3), as seen by a camera above the glottis.
    Projected,
    /// Minimum area (A10.7.1.4), the one that sets the airflow.
    Minimum,
}

#[derive(Args, Debug)]
pub struct FitArgs {
    /// Measured glottal area: CSV of time (s) and area (cm²), or a WAV of
    /// area in cm² (`FILE.wav#N` picks channel N, from 1).
    #[arg(long)]
    pub area: PathBuf,
    /// Measured EGG: CSV of time (s) and EGG (arbitrary units, higher = less
    /// contact), or a WAV (`FILE.wav#N` picks channel N, from 1).
    #[arg(long)]
    pub egg: Option<PathBuf>,
    /// Output directory.
    #[arg(long)]
    pub out: PathBuf,
    /// Master seed; each restart derives its own.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Annealing moves per restart.
    #[arg(long, default_value_t = 20_000)]
    pub iterations: usize,
    /// Independent annealing restarts.
    #[arg(long, default_value_t = 8)]
    pub restarts: usize,
    /// Threads (0 = one per core); the result does not depend on it.
    #[arg(long, default_value_t = 0)]
    pub jobs: usize,
    /// Weight w of the EGG error in the objective e_area² + w e_egg² (needs --egg).
    #[arg(long, default_value_t = 1.0, requires = "egg")]
    pub egg_weight: f64,
    /// Which model area the measured area is compared with.
    #[arg(long, value_enum, default_value_t = AreaKind::Projected)]
    pub area_measure: AreaKind,
    /// Glottal length L, cm (held fixed: the area scales as ξm·L).
    #[arg(long, default_value_t = 1.4)]
    pub length_cm: f64,
    /// Fold thickness T, cm (held fixed).
    #[arg(long, default_value_t = 0.3)]
    pub thickness_cm: f64,
}

/// Reads a measured waveform: a WAV (told by its RIFF header; `FILE.wav#N`
/// picks channel N from 1, a mono file needs no `#N`; sample i at t = i / rate;
/// float samples as written, integer PCM as a fraction of full scale) or a
/// two-column CSV. Errors name the file and the line, or what is wrong with the WAV.
pub fn read_waveform(arg: &Path) -> Result<Waveform, CliError> {
    let given = arg.to_string_lossy();
    let (name, channel) = phonate_glottogram::wav::split_channel(&given);
    let path = Path::new(name);
    let f = path.display();
    let bytes = phonate_core::graph::read_input_bytes(path).map_err(|e| CliError::BadInput(format!("{f}: {e}")))?;
    if phonate_glottogram::wav::is_wav(&bytes) {
        let w = phonate_glottogram::wav::read_wav_channel(&bytes, channel).map_err(|m| CliError::BadInput(format!("{f}: {m}")))?;
        let t_s = (0..w.samples.len()).map(|i| i as f64 / w.sample_rate_hz).collect();
        return Ok(Waveform { t_s, values: w.samples });
    }
    if let Some(n) = channel {
        return Err(CliError::BadInput(format!("{f}: `#{n}` picks a WAV channel, but this file is not a WAV (no RIFF/WAVE header)")));
    }
    read_waveform_csv(path, bytes)
}

/// Reads a two-column CSV; errors name the file and the line.
fn read_waveform_csv(path: &Path, bytes: Vec<u8>) -> Result<Waveform, CliError> {
    let f = path.display();
    let text = phonate_core::graph::input_text(path, bytes).map_err(|e| CliError::BadInput(format!("{f}: {e}")))?;
    let mut w = Waveform::default();
    let mut first_data = true;
    for (idx, line) in text.lines().enumerate() {
        let line_no = idx + 1;
        let l = line.trim();
        if l.is_empty() || l.starts_with('#') {
            continue;
        }
        let cols: Vec<&str> = l.split(',').map(str::trim).collect();
        if first_data && cols[0].parse::<f64>().is_err() {
            first_data = false; // a header
            continue;
        }
        first_data = false;
        if cols.len() != 2 {
            return Err(CliError::BadInput(format!("{f}:{line_no}: expected two columns `time_s,value`, got {} in `{l}`", cols.len())));
        }
        let num = |s: &str, what: &str| -> Result<f64, CliError> {
            let v: f64 = s.parse().map_err(|_| CliError::BadInput(format!("{f}:{line_no}: {what} `{s}` is not a number")))?;
            if v.is_finite() {
                Ok(v)
            } else {
                Err(CliError::BadInput(format!("{f}:{line_no}: {what} `{s}` is not a finite number")))
            }
        };
        let t = num(cols[0], "time")?;
        let v = num(cols[1], "value")?;
        if let Some(&prev) = w.t_s.last() {
            if t <= prev {
                return Err(CliError::BadInput(format!("{f}:{line_no}: time {t} s does not increase (previous line has {prev} s)")));
            }
        }
        w.t_s.push(t);
        w.values.push(v);
    }
    if w.t_s.is_empty() {
        return Err(CliError::BadInput(format!("{f}: no data lines (expected `time_s,value` rows)")));
    }
    Ok(w)
}

fn fit_error(e: FitError, area: &Path, egg: Option<&Path>) -> CliError {
    let name = |signal: &str| match (signal, egg) {
        ("egg", Some(p)) => p.display().to_string(),
        ("area and egg", Some(p)) => format!("{} and {}", area.display(), p.display()),
        _ => area.display().to_string(),
    };
    match e {
        FitError::BadWaveform { signal, message } => CliError::BadInput(format!("{}: {message}", name(signal))),
        FitError::NoPeriod { signal, .. } | FitError::TooFewCycles { signal, .. } => {
            let msg = e.to_string();
            let msg = msg.split_once(": ").map_or(msg.clone(), |(_, m)| m.to_string());
            CliError::BadInput(format!("{}: {msg}", name(signal)))
        }
        FitError::BadConfig(m) => CliError::BadInput(m),
    }
}

/// The `ribbon_glottis` fields of a fit, in the node's names.
pub fn parameter_fields(r: &FitResult) -> Vec<(&'static str, f64)> {
    let p = &r.params;
    let mut v = vec![
        ("f0_hz", p.f0_hz),
        ("xi_m_cm", p.xi_m_cm),
        ("qa", p.qa),
        ("qs", p.qs),
        ("phi_v_rad", p.phi_v_rad),
        ("phi_h_rad", p.phi_h_rad),
        ("phi_m_rad", p.phi_m_rad),
        ("length_cm", p.length_cm),
        ("thickness_cm", p.thickness_cm),
    ];
    if let Some(e) = &r.egg {
        v.push(("egg_k1_cm2", e.k1_cm2));
        v.push(("egg_k2_cm2", e.k2_cm2));
    }
    v
}

/// graphs/ribbon_a.ron with the fitted glottis fields; the tract's area file is
/// referred to by a name next to the graph.
pub fn fitted_graph_text(r: &FitResult) -> Result<String, CliError> {
    let start = TEMPLATE_GRAPH.find("{\"ribbon_glottis\":").ok_or_else(|| CliError::Failure("internal: template graph has no ribbon_glottis".into()))?;
    let mut depth = 0i32;
    let mut end = start;
    for (i, c) in TEMPLATE_GRAPH[start..].char_indices() {
        match c {
            '{' | '(' | '[' => depth += 1,
            '}' | ')' | ']' => {
                depth -= 1;
                if depth == 0 {
                    end = start + i + 1;
                    break;
                }
            }
            _ => {}
        }
    }
    let mut kind = TEMPLATE_GRAPH[start..end].to_string();
    for (field, value) in parameter_fields(r) {
        // `{:?}` prints the shortest text that parses back to the same f64.
        kind = phonate_core::graph::set_field(&kind, field, &format!("{value:?}"), &[]).map_err(|e| CliError::Failure(format!("internal: {e}")))?;
    }
    let text = format!("{}{}{}", &TEMPLATE_GRAPH[..start], kind, &TEMPLATE_GRAPH[end..]);
    let header = format!(
        "// Written by `phonate fit`: graphs/ribbon_a.ron with the glottis fitted to a measured\n// glottal area (error distance {:.4}). Everything but the glottis is ribbon_a's.\n",
        r.error_distance
    );
    Ok(header + &text.replace(TEMPLATE_AREAS_FILE, AREAS_COPY))
}

fn plot(path: &Path, r: &FitResult) -> Result<(), CliError> {
    // The first four fitted cycles (128 samples each), as legible as Fig. A10.31.
    let full = &r.curves;
    let n = full.t_s.len().min(4 * phonate_glottogram::fit::WORK_SAMPLES_PER_CYCLE);
    let c = phonate_glottogram::fit::FitCurves {
        t_s: full.t_s[..n].to_vec(),
        measured_area_cm2: full.measured_area_cm2[..n].to_vec(),
        model_area_cm2: full.model_area_cm2[..n].to_vec(),
        measured_egg: full.measured_egg.as_ref().map(|v| v[..n].to_vec()),
        model_egg: full.model_egg.as_ref().map(|v| v[..n].to_vec()),
    };
    let t_ms: Vec<f64> = c.t_s.iter().map(|t| (t - c.t_s[0]) * 1e3).collect();
    let mut panels = vec![Panel {
        y_label: "glottal area (cm2)",
        series: vec![Series { label: "measured", x: &t_ms, y: &c.measured_area_cm2 }, Series { label: "ribbon model", x: &t_ms, y: &c.model_area_cm2 }],
    }];
    if let (Some(m), Some(e)) = (&c.measured_egg, &c.model_egg) {
        panels.push(Panel { y_label: "EGG", series: vec![Series { label: "measured", x: &t_ms, y: m }, Series { label: "ribbon model", x: &t_ms, y: e }] });
    }
    let title = format!("Ribbon-model fit: error distance {:.3} over {} cycles (first 4 shown)", r.error_distance, r.cycles);
    stacked_png(path, &title, "time from the first fitted cycle (ms)", &panels, 900, 300 * panels.len() as u32 + 60).map_err(|e| CliError::Failure(e.to_string()))
}

pub fn run(a: &FitArgs, out: &mut dyn Write) -> Result<(), CliError> {
    let area = read_waveform(&a.area)?;
    let egg = a.egg.as_deref().map(read_waveform).transpose()?;
    let cfg = FitConfig {
        length_cm: a.length_cm,
        thickness_cm: a.thickness_cm,
        area_measure: match a.area_measure {
            AreaKind::Projected => AreaMeasure::Projected,
            AreaKind::Minimum => AreaMeasure::Minimum,
        },
        restarts: a.restarts,
        iterations: a.iterations,
        seed: a.seed,
        jobs: a.jobs,
        egg_weight: a.egg_weight,
        ..FitConfig::default()
    };
    // Before the fit, so a bad --out does not cost the annealing.
    let od = OutDir::begin(&a.out)?;
    let bar = if std::io::stderr().is_terminal() {
        let b = indicatif::ProgressBar::new(progress_total(&cfg));
        b.set_style(indicatif::ProgressStyle::with_template("fit {bar:40} {percent}% {eta}").unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()));
        Some(b)
    } else {
        None
    };
    let start = Instant::now();
    let progress = |n: u64| {
        if let Some(b) = &bar {
            b.inc(n);
        }
    };
    let r = fit_ribbon(&area, egg.as_ref(), &cfg, &progress).map_err(|e| fit_error(e, &a.area, a.egg.as_deref()))?;
    let wall = start.elapsed().as_secs_f64();
    if let Some(b) = bar {
        b.finish_and_clear();
    }

    let mut params = Map::new();
    for (k, v) in parameter_fields(&r) {
        params.insert(k.to_string(), json!(v));
    }
    let summary = json!({
        "parameters": Value::Object(params),
        "error_distance": r.error_distance,
        "egg_error_distance": r.egg_error_distance,
        "objective": r.objective,
        "egg_weight": if egg.is_some() { json!(a.egg_weight) } else { Value::Null },
        "area_measure": format!("{:?}", cfg.area_measure).to_lowercase(),
        "iterations": a.iterations,
        "restarts": a.restarts,
        "seed": a.seed,
        "best_restart": r.best_restart,
        "restart_objectives": r.restart_objectives,
        "evaluations": r.evaluations,
        "f0_estimate_hz": r.f0_estimate_hz,
        "cycles": r.cycles,
        "area_file": a.area.display().to_string(),
        "egg_file": a.egg.as_ref().map(|p| p.display().to_string()),
        "wall_time_s": wall,
    });
    let write = |name: &str, text: &str| od.write(name, text.as_bytes());
    write("fit.json", &serde_json::to_string_pretty(&summary).map_err(|e| CliError::Failure(e.to_string()))?)?;
    write("fitted.ron", &fitted_graph_text(&r)?)?;
    write(AREAS_COPY, AREAS_CSV)?;
    plot(&od.path().join("fit.png"), &r).map_err(|e| od.failed(e.message()))?;
    od.commit()?;
    let _ = writeln!(
        out,
        "{}: error distance {:.4} over {} cycles (f0 {:.2} Hz), {} evaluations in {:.2} s -> {}",
        a.area.display(),
        r.error_distance,
        r.cycles,
        r.params.f0_hz,
        r.evaluations,
        wall,
        a.out.display()
    );
    Ok(())
}
