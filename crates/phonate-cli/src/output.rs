//! Files written by the commands: signals.csv, WAV files, JSON summaries.

use std::io::Write;
use std::path::Path;

use anyhow::Context;

/// Writes `t_s` plus one column per signal.
pub fn write_signals_csv(path: &Path, dt_s: f64, names: &[String], columns: &[Vec<f64>]) -> anyhow::Result<()> {
    let f = std::fs::File::create(path).with_context(|| format!("cannot create {}", path.display()))?;
    let mut w = std::io::BufWriter::new(f);
    write!(w, "t_s")?;
    for n in names {
        write!(w, ",{n}")?;
    }
    writeln!(w)?;
    let n = columns.first().map_or(0, Vec::len);
    for i in 0..n {
        write!(w, "{:.9e}", i as f64 * dt_s)?;
        for c in columns {
            write!(w, ",{:.12e}", c[i])?;
        }
        writeln!(w)?;
    }
    Ok(())
}

/// Writes a mono 16-bit WAV normalized to a peak of 0.9 full scale; returns the
/// physical value (signal units) of full scale.
pub fn write_wav(path: &Path, sample_rate_hz: f64, x: &[f64]) -> anyhow::Result<f64> {
    let spec = hound::WavSpec { channels: 1, sample_rate: sample_rate_hz.round() as u32, bits_per_sample: 16, sample_format: hound::SampleFormat::Int };
    let mut w = hound::WavWriter::create(path, spec).with_context(|| format!("cannot create {}", path.display()))?;
    let peak = x.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let full_scale = if peak > 0.0 { peak / 0.9 } else { 1.0 };
    for v in x {
        let s = (v / full_scale * 32767.0).round().clamp(-32768.0, 32767.0) as i16;
        w.write_sample(s)?;
    }
    w.finalize()?;
    Ok(full_scale)
}

/// min, max and RMS of a signal.
pub fn stats(x: &[f64]) -> (f64, f64, f64) {
    let min = x.iter().cloned().fold(f64::INFINITY, f64::min);
    let max = x.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    let rms = if x.is_empty() { 0.0 } else { (x.iter().map(|v| v * v).sum::<f64>() / x.len() as f64).sqrt() };
    (min, max, rms)
}
