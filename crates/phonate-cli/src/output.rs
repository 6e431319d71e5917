//! Files written by the commands: signals.csv, WAV files, JSON summaries.
//! Numbers are written with ryu, the shortest decimal that reads back to the
//! same f64 (exact, and several times faster than `{:e}` formatting).

use std::io::{Read, Seek, Write};

/// Appends `v` to `line` as the shortest decimal that round-trips.
pub fn push_f64(line: &mut Vec<u8>, buf: &mut ryu::Buffer, v: f64) {
    line.extend_from_slice(buf.format(v).as_bytes());
}

/// Writes `t_s` plus one column per signal.
pub fn write_signals_csv(w: &mut dyn Write, dt_s: f64, names: &[String], columns: &[Vec<f64>]) -> std::io::Result<()> {
    w.write_all(csv_header(names).as_bytes())?;
    let n = columns.first().map_or(0, Vec::len);
    let mut buf = ryu::Buffer::new();
    let mut line = Vec::with_capacity(32 * (columns.len() + 1));
    for i in 0..n {
        line.clear();
        push_f64(&mut line, &mut buf, i as f64 * dt_s);
        for c in columns {
            line.push(b',');
            push_f64(&mut line, &mut buf, c[i]);
        }
        line.push(b'\n');
        w.write_all(&line)?;
    }
    w.flush()
}

/// `t_s,NAME,…\n` (names are identifiers, checked by the loader).
pub fn csv_header(names: &[String]) -> String {
    let mut h = String::from("t_s");
    for n in names {
        h.push(',');
        h.push_str(n);
    }
    h.push('\n');
    h
}

/// The physical value (signal units) of a WAV's full scale: the peak is 0.9 of it.
pub fn wav_full_scale(peak_abs: f64) -> f64 {
    if peak_abs > 0.0 {
        peak_abs / 0.9
    } else {
        1.0
    }
}

/// How WAVs are written (`--wav`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum)]
pub enum WavFormat {
    /// 16-bit integer, each file normalized to a peak of 0.9 full scale
    /// (for listening; the full scale's value is in summary.json).
    #[default]
    Pcm16,
    /// 32-bit IEEE float at absolute level: a pressure probe in pascals
    /// (1 dyn/cm² = 0.1 Pa), any other probe in its own unit; comparable
    /// across probes and runs.
    Float,
}

/// The factor from a probe's unit to a float WAV's samples, and the samples'
/// unit: CGS pressure dyn/cm² = 0.1 Pa (1 dyn = 1e−5 N, 1 cm² = 1e−4 m²);
/// other units pass unchanged.
pub fn float_wav_scale(unit: &str) -> (f64, String) {
    match unit {
        "dyn_cm2" => (0.1, "Pa".to_string()),
        u => (1.0, u.to_string()),
    }
}

fn wav_spec(sample_rate_hz: f64, format: WavFormat) -> hound::WavSpec {
    let (bits_per_sample, sample_format) = match format {
        WavFormat::Pcm16 => (16, hound::SampleFormat::Int),
        WavFormat::Float => (32, hound::SampleFormat::Float),
    };
    hound::WavSpec { channels: 1, sample_rate: sample_rate_hz.round() as u32, bits_per_sample, sample_format }
}

fn to_i16(v: f64, full_scale: f64) -> i16 {
    (v / full_scale * 32767.0).round().clamp(-32768.0, 32767.0) as i16
}

/// One sample in `format`: `scale` is the full scale (16-bit) or the unit
/// factor (float).
fn write_sample<W: Write + Seek>(w: &mut hound::WavWriter<W>, format: WavFormat, v: f64, scale: f64) -> Result<(), hound::Error> {
    match format {
        WavFormat::Pcm16 => w.write_sample(to_i16(v, scale)),
        WavFormat::Float => w.write_sample((v * scale) as f32),
    }
}

/// The `wav` entry of summary.json for a probe: the file, its format, and
/// either the 16-bit full scale in the probe's unit or the float samples' unit.
pub fn wav_entry(file: &str, format: WavFormat, unit: &str, peak_abs: f64) -> serde_json::Value {
    match format {
        WavFormat::Pcm16 => serde_json::json!({"file": file, "format": "pcm16", "full_scale": wav_full_scale(peak_abs), "unit": unit}),
        WavFormat::Float => {
            let (factor, sample_unit) = float_wav_scale(unit);
            serde_json::json!({"file": file, "format": "float32", "unit": unit, "sample_unit": sample_unit, "samples_per_unit": factor})
        }
    }
}

/// The scale [`write_sample`] takes for a probe of `unit` with peak `peak_abs`.
pub fn sample_scale(format: WavFormat, unit: &str, peak_abs: f64) -> f64 {
    match format {
        WavFormat::Pcm16 => wav_full_scale(peak_abs),
        WavFormat::Float => float_wav_scale(unit).0,
    }
}

/// Writes a mono WAV of `x` (a probe of `unit`) in `format`; returns its
/// summary.json entry ([`wav_entry`]).
pub fn write_wav<W: Write + Seek>(w: W, sample_rate_hz: f64, x: &[f64], format: WavFormat, file: &str, unit: &str) -> Result<serde_json::Value, hound::Error> {
    let mut w = hound::WavWriter::new(w, wav_spec(sample_rate_hz, format))?;
    let peak = x.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let scale = sample_scale(format, unit, peak);
    for v in x {
        write_sample(&mut w, format, *v, scale)?;
    }
    w.finalize()?;
    Ok(wav_entry(file, format, unit, peak))
}

/// Writes the WAV of samples stored as little-endian f64 in `raw` (the
/// streamed run's scratch file), reading it in blocks so memory stays
/// bounded; hound patches the header's lengths when it finalizes.
pub fn write_wav_from_raw<W: Write + Seek>(w: W, sample_rate_hz: f64, raw: &mut dyn Read, format: WavFormat, scale: f64) -> Result<(), hound::Error> {
    let mut w = hound::WavWriter::new(w, wav_spec(sample_rate_hz, format))?;
    let mut block = vec![0u8; 8 << 13];
    loop {
        let n = read_full(raw, &mut block)?;
        for s in block[..n - n % 8].chunks_exact(8) {
            write_sample(&mut w, format, f64::from_le_bytes(s.try_into().expect("8 bytes")), scale)?;
        }
        if n < block.len() {
            break;
        }
    }
    w.finalize()
}

/// Reads until `buf` is full or the input ends; the count read.
fn read_full(r: &mut dyn Read, buf: &mut [u8]) -> std::io::Result<usize> {
    let mut n = 0;
    while n < buf.len() {
        match r.read(&mut buf[n..])? {
            0 => break,
            k => n += k,
        }
    }
    Ok(n)
}

/// min, max and RMS of a signal.
pub fn stats(x: &[f64]) -> (f64, f64, f64) {
    let mut s = Stats::default();
    x.iter().for_each(|v| s.push(*v));
    s.min_max_rms()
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
