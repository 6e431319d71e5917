//! `phonate plot GRAPH --out DIR`: runs a voiced graph and draws Childers
//! Fig. A10.29 (glottal area, glottal flow, speech waveform, wideband
//! spectrogram) into `DIR/voice.png`, next to the run's signals and summary.

use std::io::Write;
use std::path::PathBuf;

use clap::Args;

use super::{load_graph, run, GraphArgs};
use crate::outdir::OutDir;
use crate::CliError;

#[derive(Args, Debug)]
pub struct PlotArgs {
    #[command(flatten)]
    pub graph: GraphArgs,
    /// Output directory (voice.png, signals.csv, summary.json).
    #[arg(long)]
    pub out: PathBuf,
    /// Length of the waveform panels, ms, ending at the end of the run.
    #[arg(long, default_value_t = 50.0)]
    pub window_ms: f64,
    /// WAV format, as for `run`: pcm16 (normalized) or float (32-bit, pressure in Pa).
    #[arg(long, value_enum, default_value_t = crate::output::WavFormat::Pcm16)]
    pub wav: crate::output::WavFormat,
}

/// The probe of `output` on the glottis node, or on any node for `speech`.
fn probe<'a>(g: &phonate_core::Graph, r: &'a run::RunOutput, node: Option<&str>, output: &str) -> Option<&'a [f64]> {
    g.probes.iter().find(|p| node.is_none_or(|n| p.node == n) && p.output == output).and_then(|p| r.probe(&p.name))
}

pub fn run(a: &PlotArgs, out: &mut dyn Write, _err: &mut dyn Write) -> Result<(), CliError> {
    if !(a.window_ms.is_finite() && a.window_ms > 0.0) {
        return Err(CliError::BadInput(format!("--window-ms must be > 0, got {}", a.window_ms)));
    }
    let g = load_graph(&a.graph)?;
    // The panels end at the end of the run: a window longer than the run (or
    // shorter than two samples) has nothing to show and is not shortened.
    let window_samples = (a.window_ms * 1e-3 * g.solver.sample_rate_hz).round();
    let run_samples = (g.solver.duration_s * g.solver.sample_rate_hz).round();
    if window_samples < 2.0 || window_samples > run_samples {
        return Err(CliError::BadInput(format!(
            "--window-ms {} is {window_samples} samples; it must be 2 to {run_samples} (the run is {} ms at {} Hz)",
            a.window_ms,
            g.solver.duration_s * 1e3,
            g.solver.sample_rate_hz
        )));
    }
    let missing = |what: &str| CliError::BadInput(format!("{}: plot needs a probe of {what}", g.file));
    let glottis = Some(run::GLOTTIS_NODE);
    // Check the probes before the (long) run.
    let has = |node: Option<&str>, output: &str| g.probes.iter().any(|p| node.is_none_or(|n| p.node == n) && p.output == output);
    if !has(glottis, "flow") {
        return Err(missing("`glottis.flow`"));
    }
    if !has(None, "radiated_pressure") {
        return Err(missing("a `radiated_pressure` output (e.g. `lips.radiated_pressure`)"));
    }
    let od = OutDir::begin(&a.out)?;
    let r = run::simulate(&g, true)?;
    run::write_outputs(&r, &od, run::summary_extra(&g, &r), a.wav)?;
    let fs = r.sample_rate_hz;
    let flow = probe(&g, &r, glottis, "flow").ok_or_else(|| missing("`glottis.flow`"))?;
    let speech = probe(&g, &r, None, "radiated_pressure").ok_or_else(|| missing("`radiated_pressure`"))?;
    let n = flow.len();
    let n_win = window_samples as usize;
    let start = n - n_win;
    let t_ms: Vec<f64> = (start..n).map(|i| i as f64 / fs * 1e3).collect();
    let mut areas = Vec::new();
    for out_name in ["ag1", "ag2"] {
        if let Some(x) = probe(&g, &r, glottis, out_name) {
            areas.push(&x[start..]);
        }
    }
    if areas.is_empty() {
        if let Some(x) = probe(&g, &r, glottis, "min_area") {
            areas.push(&x[start..]);
        }
    }
    let labels = ["A_g1 (lower)", "A_g2 (upper)"];
    let traces: Vec<phonate_plot::voice_figure::Trace> =
        areas.iter().enumerate().map(|(k, y)| phonate_plot::voice_figure::Trace { label: if areas.len() == 1 { "A_g" } else { labels[k] }, y }).collect();
    // Wideband: a 4 ms Hann window (shorter than a glottal period) every 1 ms, to 5 kHz.
    let sg = phonate_analysis::spectrogram::spectrogram(speech, fs, 0.004, 0.001, 5000.0);
    let spec_t_ms: Vec<f64> = sg.times_s.iter().map(|t| t * 1e3).collect();
    let title = format!("{} (Childers Fig. A10.29)", std::path::Path::new(&g.file).file_name().map_or(g.file.clone(), |f| f.to_string_lossy().to_string()));
    let fig = phonate_plot::voice_figure::VoiceFigure {
        title: &title,
        t_ms: &t_ms,
        area_cm2: traces,
        flow_cm3_s: &flow[start..],
        speech: &speech[start..],
        speech_label: "radiated pressure (dyn/cm²)",
        spec_times_ms: &spec_t_ms,
        spec_freqs_hz: &sg.freqs_hz,
        spec_db: &sg.db,
        spec_range_db: 60.0,
    };
    let png = od.path().join("voice.png");
    phonate_plot::voice_figure::voice_figure_png(&png, &fig, 1000, 1100).map_err(|e| od.failed(&format!("cannot write voice.png: {e}")))?;
    let png = od.final_path("voice.png");
    od.commit()?;
    let _ = writeln!(out, "{}: {} steps -> {}", g.file, r.steps, png.display());
    Ok(())
}
