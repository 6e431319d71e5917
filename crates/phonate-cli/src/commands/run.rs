//! `phonate run GRAPH --out DIR`: a transient simulation.

use std::io::{IsTerminal, Write};
use std::path::PathBuf;

use clap::Args;
use serde_json::{Map, Value};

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

// The run loop, its buffers and the summary are the library's; the CLI adds
// the progress bar and the files.
pub use phonate_api::run::{non_finite_probe, RunOutput};
pub use phonate_api::summary::{summary_extra, summary_json, typed_fact, GLOTTIS_NODE, VOICE_OUTPUTS, VOICE_WINDOW_STEPS};

/// Builds and runs a loaded graph, keeping every sample in memory (plot,
/// compare, sweep and the tests); `progress` shows a bar on a terminal.
pub fn simulate(g: &phonate_core::Graph, progress: bool) -> Result<RunOutput, CliError> {
    let bar = progress_bar(g, progress);
    let move_bar = |k: u64, _: u64| bar.iter().for_each(|b| b.set_position(k));
    let ctl = phonate_api::RunControl { cancel: None, progress: bar.as_ref().map(|_| &move_bar as &(dyn Fn(u64, u64) + Sync)) };
    let r = phonate_api::run::simulate(g, ctl);
    bar.iter().for_each(indicatif::ProgressBar::finish_and_clear);
    Ok(r?)
}

/// A bar for a run of more than 20 000 steps, on a terminal only.
fn progress_bar(g: &phonate_core::Graph, progress: bool) -> Option<indicatif::ProgressBar> {
    let steps = phonate_api::run::steps_of(g);
    (progress && steps > 20_000 && std::io::stderr().is_terminal()).then(|| {
        let b = indicatif::ProgressBar::new(steps);
        b.set_style(indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} steps {eta}").unwrap());
        b
    })
}

/// Builds and runs a loaded graph, writing signals.csv and the WAVs into `od`
/// as it goes; memory is bounded by [`VOICE_WINDOW_STEPS`] whatever the duration.
pub fn simulate_streamed(g: &phonate_core::Graph, progress: bool, od: &OutDir, wav: output::WavFormat) -> Result<(RunOutput, Map<String, Value>), CliError> {
    let steps = phonate_api::run::steps_of(g);
    let first_kept = steps.saturating_sub(VOICE_WINDOW_STEPS);
    let voice = phonate_api::summary::voice_probes(g);
    let keep: Vec<bool> = g.probes.iter().map(|p| voice.iter().any(|(_, name)| *name == p.name)).collect();
    let mut windows: Vec<Vec<f64>> = keep.iter().map(|k| if *k { Vec::with_capacity((steps - first_kept) as usize) } else { Vec::new() }).collect();
    let mut streams: Option<Streams> = None;
    let bar = progress_bar(g, progress);
    let move_bar = |k: u64, _: u64| bar.iter().for_each(|b| b.set_position(k));
    let ctl = phonate_api::RunControl { cancel: None, progress: bar.as_ref().map(|_| &move_bar as &(dyn Fn(u64, u64) + Sync)) };
    let r = phonate_api::run::step_all(g, ctl, |k, values, probes| {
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
        Ok::<(), CliError>(())
    });
    bar.iter().for_each(indicatif::ProgressBar::finish_and_clear);
    let mut r = r?;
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

/// The `voice` object of summary.json on every sample `r` holds
/// ([`phonate_api::summary::voice_summary`] on `g`'s glottis probes).
pub fn voice_summary(g: &phonate_core::Graph, r: &RunOutput) -> Option<Value> {
    summary_extra(g, r).remove("voice")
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

pub fn run(a: &RunArgs, out: &mut dyn Write, err: &mut dyn Write) -> Result<(), CliError> {
    let g = load_graph(&a.graph)?;
    super::check::print_warnings(&g, err);
    // Before the run, so a bad --out does not cost a long simulation.
    let od = OutDir::begin(&a.out)?;
    let (r, s) = od.finish(|od| {
        let (r, wavs) = simulate_streamed(&g, true, od, a.wav)?;
        let mut extra = summary_extra(&g, &r);
        extra.insert("warnings".into(), phonate_api::summary::warnings(&g));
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
