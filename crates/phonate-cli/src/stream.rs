//! Streamed run outputs: each step's probe values go to signals.csv as the run
//! goes, and each audio probe's samples to a scratch file that becomes its
//! WAV at the end (a 16-bit WAV's normalization needs the peak, known only
//! then; a float WAV is converted the same way), so memory does not grow with
//! the duration.

use std::io::{BufWriter, Write};

use crate::outdir::{OutDir, OutFile};
use crate::output;
use crate::CliError;

/// One audio probe being streamed.
struct Audio {
    probe_idx: usize,
    name: String,
    unit: String,
    raw: BufWriter<OutFile>,
    peak_abs: f64,
}

/// The open files of a streamed run.
pub struct Streams {
    csv: BufWriter<OutFile>,
    audio: Vec<Audio>,
    dt_s: f64,
    sample_rate_hz: f64,
    wav_format: output::WavFormat,
    ryu: ryu::Buffer,
    line: Vec<u8>,
}

/// (probe name, unit, audio) of each probe, in probe order.
pub type ProbeColumns<'a> = &'a [(String, String, bool)];

impl Streams {
    /// Opens signals.csv (header written) and one scratch file per audio probe.
    pub fn open(od: &OutDir, probes: ProbeColumns, sample_rate_hz: f64, wav_format: output::WavFormat) -> Result<Streams, CliError> {
        let mut csv = od.create("signals.csv")?;
        let names: Vec<String> = probes.iter().map(|p| format!("{}_{}", p.0, p.1)).collect();
        csv.write_all(output::csv_header(&names).as_bytes()).map_err(|e| od.failed(&format!("cannot write signals.csv: {e}")))?;
        let mut audio = Vec::new();
        for (i, (name, unit, is_audio)) in probes.iter().enumerate() {
            if *is_audio {
                let raw = od.create(&raw_name(name))?;
                audio.push(Audio { probe_idx: i, name: name.clone(), unit: unit.clone(), raw, peak_abs: 0.0 });
            }
        }
        Ok(Streams { csv, audio, dt_s: 1.0 / sample_rate_hz, sample_rate_hz, wav_format, ryu: ryu::Buffer::new(), line: Vec::with_capacity(32 * (probes.len() + 1)) })
    }

    /// Writes step `k`'s row (t = k·dt) and audio samples.
    pub fn push(&mut self, k: u64, values: &[f64]) -> std::io::Result<()> {
        self.line.clear();
        output::push_f64(&mut self.line, &mut self.ryu, k as f64 * self.dt_s);
        for v in values {
            self.line.push(b',');
            output::push_f64(&mut self.line, &mut self.ryu, *v);
        }
        self.line.push(b'\n');
        self.csv.write_all(&self.line)?;
        for a in &mut self.audio {
            let v = values[a.probe_idx];
            a.peak_abs = a.peak_abs.max(v.abs());
            a.raw.write_all(&v.to_le_bytes())?;
        }
        Ok(())
    }

    /// Flushes signals.csv and turns each scratch file into its WAV; returns
    /// summary.json's `wav` object.
    pub fn finish(self, od: &OutDir) -> Result<serde_json::Map<String, serde_json::Value>, CliError> {
        let mut csv = self.csv;
        csv.flush().map_err(|e| od.failed(&format!("cannot write signals.csv: {e}")))?;
        let mut wavs = serde_json::Map::new();
        for a in self.audio {
            let (file, raw_file) = (format!("{}.wav", a.name), raw_name(&a.name));
            let fail = |e: &dyn std::fmt::Display| od.failed(&format!("cannot write {file}: {e}"));
            let mut raw = a.raw;
            raw.flush().map_err(|e| fail(&e))?;
            drop(raw);
            let raw_path = od.path().join(&raw_file);
            let mut reader = std::io::BufReader::new(std::fs::File::open(&raw_path).map_err(|e| fail(&e))?);
            let scale = output::sample_scale(self.wav_format, &a.unit, a.peak_abs);
            output::write_wav_from_raw(od.create(&file)?, self.sample_rate_hz, &mut reader, self.wav_format, scale).map_err(|e| fail(&e))?;
            std::fs::remove_file(&raw_path).map_err(|e| fail(&e))?;
            wavs.insert(a.name.clone(), output::wav_entry(&file, self.wav_format, &a.unit, a.peak_abs));
        }
        Ok(wavs)
    }
}

/// The scratch file of an audio probe (removed before the directory is committed).
fn raw_name(probe: &str) -> String {
    format!("{probe}.wav.f64")
}
