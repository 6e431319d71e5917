//! `phonate plot GRAPH --out DIR`: runs a voiced graph and draws Childers
//! Fig. A10.29 (glottal area, glottal flow, speech waveform, wideband
//! spectrogram, and the speech's long-term spectrum to f_s/2) into `DIR/voice.png` (or `voice.svg`), next to the run's
//! signals and summary, with the run's F0 contour (summary.json's
//! `voice.f0_track`) and, when a contour moves a linear part of the circuit
//! between the glottis and the lips, formant tracks over the spectrogram.

use std::io::Write;
use std::path::PathBuf;

use clap::Args;

use super::{load_graph, run, GraphArgs};
use crate::outdir::OutDir;
use crate::CliError;

/// The file format and resolution of a figure (`plot`, `compare`, `animate`).
#[derive(Args, Debug, Clone)]
pub struct FigureArgs {
    /// Figure format: png, or svg for vector output.
    #[arg(long, default_value = "png")]
    pub format: String,
    /// Resolution, dots per inch: sizes and text are given at 100 dpi and
    /// scale with it (300 for print).
    #[arg(long, default_value_t = phonate_plot::BASE_DPI)]
    pub dpi: f64,
}

impl FigureArgs {
    /// The canvas of `stem` in `dir` (`stem.png` or `stem.svg`), or the bad argument.
    pub fn canvas(&self, dir: &std::path::Path, stem: &str) -> Result<phonate_plot::Canvas, CliError> {
        let format = phonate_plot::Format::parse(&self.format).ok_or_else(|| CliError::BadInput(format!("--format must be png or svg, got `{}`", self.format)))?;
        phonate_plot::check_dpi(self.dpi).map_err(CliError::BadInput)?;
        Ok(phonate_plot::Canvas { path: dir.join(format!("{stem}.{}", format.extension())), format, dpi: self.dpi })
    }
}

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
    #[command(flatten)]
    pub figure: FigureArgs,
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
    // Checked before the run, against a scratch directory.
    a.figure.canvas(std::path::Path::new("."), "voice")?;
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
    // The F0 contour of the whole run, from the same track as summary.json.
    let track_signal = probe(&g, &r, glottis, "min_area").or(probe(&g, &r, glottis, "ag1")).unwrap_or(flow);
    let f0_track: Vec<(f64, f64)> = phonate_analysis::f0_track::f0_track(track_signal, fs).into_iter().map(|(t, f)| (t * 1e3, f)).collect();
    let formants = formant_tracks(&g, FORMANT_FRAME_S)?;
    let spectrum = long_term_spectrum(&speech[n / 2..], fs);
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
        f0_track: &f0_track,
        formants: &formants,
        spectrum: &spectrum,
    };
    let canvas = a.figure.canvas(od.path(), "voice")?;
    let name = format!("voice.{}", canvas.format.extension());
    phonate_plot::voice_figure::voice_figure(&canvas, &fig, 1000, 1550).map_err(|e| od.failed(&format!("cannot write {name}: {e}")))?;
    let file = od.final_path(&name);
    od.commit()?;
    let _ = writeln!(out, "{}: {} steps -> {}", g.file, r.steps, file.display());
    Ok(())
}

/// The Welch power spectrum of `x` (2048-sample Hann frames, the one
/// `voice.spectral_centroid_hz` is taken of), (f_hz, dB re its maximum) to f_s/2.
fn long_term_spectrum(x: &[f64], fs: f64) -> Vec<(f64, f64)> {
    let p = phonate_analysis::spectrum::welch_power(x, 2048);
    let max = p.iter().copied().fold(0.0f64, f64::max);
    if !(max > 0.0) {
        return Vec::new();
    }
    p.iter().enumerate().map(|(k, v)| (k as f64 * fs / 2048.0, 10.0 * (v / max).max(1e-30).log10())).collect()
}

/// Frame spacing of the formant tracks, s.
pub const FORMANT_FRAME_S: f64 = 0.01;

/// Whether a contour moves the transfer function from the glottis to the
/// lips: a control on a linear element with two or more ports (a tract, a
/// wall, a lumped element between them). A glottis (nonlinear), a source or a
/// radiation load (one port; it follows the mouth area by itself) does not count.
fn tract_moves(g: &phonate_core::Graph, c: &phonate_core::circuit::Circuit) -> bool {
    g.controls.iter().any(|ctl| {
        let n = &g.nodes[ctl.node];
        n.info.ports.len() >= 2 && c.element_index(&n.name).is_some_and(|e| !c.element(e).is_nonlinear())
    })
}

/// Formant tracks of a graph whose tract moves (else none): every `frame_s`
/// over the run, the frozen-instant resonances below 5 kHz ([`frozen_resonances`]); (t_ms, Hz).
pub fn formant_tracks(g: &phonate_core::Graph, frame_s: f64) -> Result<Vec<(f64, Vec<f64>)>, CliError> {
    if g.controls.is_empty() || !tract_moves(g, &phonate_core::circuit::Circuit::build(g)?) {
        return Ok(Vec::new());
    }
    let times: Vec<f64> = (0..=(g.solver.duration_s / frame_s).floor() as usize).map(|k| k as f64 * frame_s).collect();
    Ok(frozen_resonances(g, &times, FORMANT_F_MAX_HZ, FORMANT_DF_HZ)?.into_iter().map(|(t, f)| (t * 1e3, f)).collect())
}

/// The frequency grid of the formant tracks, Hz: to 5 kHz (the
/// spectrogram's range) in 5 Hz steps, which the parabolic peak picking
/// resolves to well under 1 Hz.
const FORMANT_F_MAX_HZ: f64 = 5000.0;
const FORMANT_DF_HZ: f64 = 5.0;

/// The resonances of `g` frozen at each of `times_s` (`ac --at`: every
/// contour at that time, then the AC transfer function from the glottis to
/// the lip flow, resonances by peak picking on df..=f_max): (t_s, Hz).
pub fn frozen_resonances(g: &phonate_core::Graph, times_s: &[f64], f_max_hz: f64, df_hz: f64) -> Result<Vec<(f64, Vec<f64>)>, CliError> {
    let mut c = phonate_core::circuit::Circuit::build(g)?;
    let ports = super::ac::resolve_ports(&c, None, None)?;
    let mut out = Vec::with_capacity(times_s.len());
    for &t in times_s {
        c.freeze_controls_at(t)?;
        let r = super::ac::analyse(&c, &ports, f_max_hz, df_hz)?;
        out.push((t, r.resonances.iter().map(|x| x.f_hz).collect()));
    }
    Ok(out)
}
