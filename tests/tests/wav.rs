//! WAV output at absolute level (`--wav float`) and WAV input (`Samples`
//! sources, `fit --area/--egg`). WAVs are built and parsed here by hand, from
//! the RIFF/WAVE layout, independently of the reader and writer under test.

use std::path::{Path, PathBuf};

use phonate_tests::*;

/// A canonical WAV: format tag 1 (integer PCM) or 3 (IEEE float), one Vec of
/// samples per channel; integer samples are given as integers.
fn wav_bytes(tag: u16, bits: u16, rate: u32, channels: &[Vec<f64>]) -> Vec<u8> {
    let width = bits as usize / 8;
    let mut data = Vec::new();
    for i in 0..channels[0].len() {
        for c in channels {
            let v = c[i];
            match (tag, bits) {
                (3, 32) => data.extend_from_slice(&(v as f32).to_le_bytes()),
                _ => data.extend_from_slice(&(v as i64).to_le_bytes()[..width]),
            }
        }
    }
    let n = channels.len() as u16;
    let mut b = Vec::new();
    b.extend_from_slice(b"RIFF");
    b.extend_from_slice(&(36 + data.len() as u32).to_le_bytes());
    b.extend_from_slice(b"WAVEfmt ");
    b.extend_from_slice(&16u32.to_le_bytes());
    for v in [tag, n] {
        b.extend_from_slice(&v.to_le_bytes());
    }
    b.extend_from_slice(&rate.to_le_bytes());
    b.extend_from_slice(&(rate * (width as u32) * n as u32).to_le_bytes());
    for v in [width as u16 * n, bits] {
        b.extend_from_slice(&v.to_le_bytes());
    }
    b.extend_from_slice(b"data");
    b.extend_from_slice(&(data.len() as u32).to_le_bytes());
    b.extend_from_slice(&data);
    b
}

/// (format tag, with WAVE_FORMAT_EXTENSIBLE resolved; bits; data bytes) of a WAV file.
fn parse_wav(path: &Path) -> (u16, u16, Vec<u8>) {
    let b = std::fs::read(path).unwrap();
    assert_eq!((&b[0..4], &b[8..12]), (&b"RIFF"[..], &b"WAVE"[..]));
    let (mut at, mut fmt, mut data) = (12, None, None);
    while at + 8 <= b.len() {
        let size = u32::from_le_bytes(b[at + 4..at + 8].try_into().unwrap()) as usize;
        let body = &b[at + 8..at + 8 + size];
        match &b[at..at + 4] {
            b"fmt " => {
                let tag = u16::from_le_bytes([body[0], body[1]]);
                let tag = if tag == 0xFFFE { u16::from_le_bytes([body[24], body[25]]) } else { tag };
                fmt = Some((tag, u16::from_le_bytes([body[14], body[15]])));
            }
            b"data" => data = Some(body.to_vec()),
            _ => {}
        }
        at += 8 + size + size % 2;
    }
    let (tag, bits) = fmt.unwrap();
    (tag, bits, data.unwrap())
}

/// A column of signals.csv.
fn csv_column(dir: &Path, column: &str) -> Vec<f64> {
    let text = std::fs::read_to_string(dir.join("signals.csv")).unwrap();
    let mut lines = text.lines();
    let idx = lines.next().unwrap().split(',').position(|c| c == column).unwrap();
    lines.map(|l| l.split(',').nth(idx).unwrap().parse().unwrap()).collect()
}

fn run_vowel(name: &str, extra: &[&str]) -> (PathBuf, serde_json::Value) {
    let out = scratch(name).join("out");
    let graph = graph_path("vowel_a_tract.ron");
    let mut args = vec!["run", graph.to_str().unwrap(), "--out", out.to_str().unwrap(), "--duration-s", "0.05"];
    args.extend_from_slice(extra);
    let (code, so, se) = cli(&args);
    assert_eq!(code, 0, "{so}{se}");
    let summary = serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    (out, summary)
}

#[test]
fn when_wav_float_expect_samples_in_pascals_equal_to_signals_csv_times_a_tenth() {
    let (out, summary) = run_vowel("wav_float", &["--wav", "float"]);
    let (tag, bits, data) = parse_wav(&out.join("speech.wav"));
    assert_eq!((tag, bits), (3, 32), "IEEE float, 32 bits");
    let samples: Vec<f32> = data.chunks_exact(4).map(|c| f32::from_le_bytes(c.try_into().unwrap())).collect();
    let speech = csv_column(&out, "speech_dyn_cm2");
    assert_eq!(samples.len(), speech.len());
    // 1 dyn/cm² = 1e−5 N / 1e−4 m² = 0.1 Pa; the only loss is the rounding to
    // f32, so each sample is exactly (value × 0.1) as f32.
    for (k, (s, v)) in samples.iter().zip(&speech).enumerate() {
        assert_eq!(*s, (v * 0.1) as f32, "sample {k}");
    }
    assert!(speech.iter().any(|v| v.abs() > 1.0), "a silent run would prove nothing");
    let w = &summary["wav"]["speech"];
    assert_eq!((w["format"].as_str(), w["sample_unit"].as_str(), w["samples_per_unit"].as_f64(), w["unit"].as_str()), (Some("float32"), Some("Pa"), Some(0.1), Some("dyn_cm2")), "{w}");

    // The default stays 16-bit, normalized: its peak is 0.9 of the full scale
    // written in summary.json (in dyn/cm², the probe's unit).
    let (out16, s16) = run_vowel("wav_pcm16", &[]);
    let (tag, bits, data) = parse_wav(&out16.join("speech.wav"));
    assert_eq!((tag, bits), (1, 16));
    let peak = data.chunks_exact(2).map(|c| i16::from_le_bytes([c[0], c[1]]).unsigned_abs()).max().unwrap();
    let fs = s16["wav"]["speech"]["full_scale"].as_f64().unwrap();
    let csv_peak = speech.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    // 0.9 · 32767 rounded to the nearest integer step.
    assert_eq!(peak, (0.9f64 * 32767.0).round() as u16);
    assert!(rel(fs, csv_peak / 0.9) < 1e-12, "{fs} {csv_peak}");
}

#[test]
fn when_two_runs_differ_in_level_expect_float_wavs_to_keep_the_ratio() {
    // The tract is linear: doubling the source amplitude doubles the radiated
    // pressure. Normalized 16-bit WAVs of the two runs are identical; float
    // WAVs keep the factor 2 (to f32 rounding, 2⁻²⁴ relative; 1e−6 allows it).
    let wave = |a: f64| format!("glottis.waveform=PulseTrain(f0_hz: 120.0, amplitude_cm3_s: {a:?}, open_quotient: 0.6, speed_quotient: 2.0)");
    let (w1, w2) = (wave(500.0), wave(1000.0));
    let samples = |name: &str, set: &str| {
        let (out, _) = run_vowel(name, &["--wav", "float", "--set", set]);
        let (_, _, data) = parse_wav(&out.join("speech.wav"));
        data.chunks_exact(4).map(|c| f32::from_le_bytes(c.try_into().unwrap()) as f64).collect::<Vec<f64>>()
    };
    let (a, b) = (samples("wav_level_1", &w1), samples("wav_level_2", &w2));
    let peak = a.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    for (x, y) in a.iter().zip(&b) {
        assert!((y - 2.0 * x).abs() <= 1e-6 * 2.0 * peak, "{x} {y}");
    }
}

/// Runs vowel_a_tract with a `Samples` source reading `file`; the lip flow.
fn lip_flow_with_samples(file: &Path) -> Vec<f64> {
    let set = format!("Samples(file: \"{}\")", file.display());
    phonate_nodes::link();
    let opts = phonate_core::LoadOptions { sets: vec![("glottis.waveform".into(), set)], duration_s: Some(0.02), ..Default::default() };
    let g = phonate_core::Graph::load(&graph_path("vowel_a_tract.ron"), &opts).unwrap_or_else(|e| panic!("{e}"));
    // Probe 1 of vowel_a_tract.ron is lip_flow.
    run_probes(&g).swap_remove(1)
}

/// A test flow: a 200 Hz half-wave pulse of 400 cm³/s, rounded to f32 (so a
/// float WAV holds it exactly) or to 16-bit steps of `full_scale`.
fn flow(i: usize, fs: f64) -> f64 {
    400.0 * (2.0 * std::f64::consts::PI * 200.0 * i as f64 / fs).sin().max(0.0)
}

fn write_csv(path: &Path, fs: f64, v: &[f64]) {
    let mut s = String::from("t_s,flow_cm3_s\n");
    for (i, x) in v.iter().enumerate() {
        s.push_str(&format!("{:?},{x:?}\n", i as f64 / fs));
    }
    std::fs::write(path, s).unwrap();
}

#[test]
fn when_samples_source_reads_a_wav_expect_the_run_of_the_same_samples_as_csv() {
    let dir = scratch("wav_samples");
    let fs = 44100.0;
    let n = 1000;
    // Float, mono: the values as written (exact in f32).
    let v: Vec<f64> = (0..n).map(|i| flow(i, fs) as f32 as f64).collect();
    std::fs::write(dir.join("flow.wav"), wav_bytes(3, 32, 44100, std::slice::from_ref(&v))).unwrap();
    write_csv(&dir.join("flow.csv"), fs, &v);
    let (from_wav, from_csv) = (lip_flow_with_samples(&dir.join("flow.wav")), lip_flow_with_samples(&dir.join("flow.csv")));
    assert!(from_csv.iter().any(|x| x.abs() > 1.0));
    // The same samples at the same times (i / rate): the same run, bit for bit.
    assert_eq!(from_wav, from_csv);

    // 16-, 24- and 32-bit PCM, stereo, channel 2 picked: sample k / 2^(bits−1)
    // of full scale (the WAV definition), so the CSV holds k / 2^(bits−1).
    for bits in [16u16, 24, 32] {
        let full = (1u64 << (bits - 1)) as f64;
        let k: Vec<f64> = (0..n).map(|i| (flow(i, fs) / 400.0 * (full - 1.0)).round()).collect();
        let other: Vec<f64> = k.iter().map(|x| -x).collect();
        let wav = dir.join(format!("pcm{bits}.wav"));
        std::fs::write(&wav, wav_bytes(1, bits, 44100, &[other, k.clone()])).unwrap();
        let csv = dir.join(format!("pcm{bits}.csv"));
        write_csv(&csv, fs, &k.iter().map(|x| x / full).collect::<Vec<_>>());
        let picked = PathBuf::from(format!("{}#2", wav.display()));
        assert_eq!(lip_flow_with_samples(&picked), lip_flow_with_samples(&csv), "{bits}-bit PCM, channel 2");
    }
}

#[test]
fn when_wav_input_is_bad_expect_exit_two_naming_node_field_file_and_problem() {
    let dir = scratch("wav_bad");
    let good = wav_bytes(1, 16, 44100, &[vec![0.0; 100], vec![1.0; 100]]);
    let cases: Vec<(&str, Vec<u8>, &str, &str)> = vec![
        ("truncated.wav", good[..good.len() - 10].to_vec(), "", "truncated: the `data` chunk"),
        ("eight_bit.wav", wav_bytes(1, 8, 44100, &[vec![1.0; 10]]), "", "8-bit integer PCM is not supported"),
        ("stereo.wav", good.clone(), "#3", "channel 3 does not exist: the file has 2 channel(s)"),
        ("stereo2.wav", good.clone(), "", "it has 2 channels; pick one with FILE.wav#N"),
        ("not_a_wav.csv", b"t_s,flow_cm3_s\n0,1\n1,2\n".to_vec(), "#1", "picks a WAV channel, but this file is not a WAV"),
    ];
    let graph = graph_path("vowel_a_tract.ron");
    for (name, bytes, suffix, expect) in cases {
        let path = dir.join(name);
        std::fs::write(&path, bytes).unwrap();
        let set = format!("glottis.waveform=Samples(file: \"{}{suffix}\")", path.display());
        let (code, _, err) = cli(&["check", graph.to_str().unwrap(), "--set", &set]);
        assert_eq!(code, 2, "{name}: {err}");
        for part in ["glottis", "waveform", path.to_str().unwrap(), expect] {
            assert!(err.contains(part), "{name}: `{part}` missing from:\n{err}");
        }
    }
    // fit reports the same problems, naming the file.
    let path = dir.join("truncated.wav");
    let out = dir.join("fit_out");
    let (code, _, err) = cli(&["fit", "--area", path.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains(path.to_str().unwrap()) && err.contains("truncated"), "{err}");
    assert!(!out.exists());
}

#[test]
fn when_fit_reads_an_area_wav_channel_expect_the_fit_of_the_same_csv() {
    // Rosenberg's pulse as a glottal area (peak 0.15 cm², 125 Hz, 20 kHz),
    // rounded to f32, in channel 2 of a float WAV beside noise in channel 1.
    let dir = scratch("wav_fit");
    let fs = 20_000.0;
    let area: Vec<f64> = (0..2000)
        .map(|i| {
            let ph = (i as f64 / fs * 125.0 + 0.37).rem_euclid(1.0);
            let a = if ph < 0.4 { 0.5 * (1.0 - (std::f64::consts::PI * ph / 0.4).cos()) } else if ph < 0.56 { (std::f64::consts::PI * (ph - 0.4) / 0.32).cos() } else { 0.0 };
            (0.15 * a) as f32 as f64
        })
        .collect();
    let noise: Vec<f64> = (0..2000).map(|i| ((i * 7919) % 13) as f64 * 0.01).collect();
    std::fs::write(dir.join("area.wav"), wav_bytes(3, 32, 20_000, &[noise, area.clone()])).unwrap();
    let mut csv = String::from("t_s,area_cm2\n");
    for (i, a) in area.iter().enumerate() {
        csv.push_str(&format!("{:?},{a:?}\n", i as f64 / fs));
    }
    std::fs::write(dir.join("area.csv"), csv).unwrap();
    let fit = |input: String, out: &str| {
        let out = dir.join(out);
        let (code, so, se) = cli(&["fit", "--area", &input, "--out", out.to_str().unwrap(), "--iterations", "300", "--restarts", "1", "--seed", "5"]);
        assert_eq!(code, 0, "{so}{se}");
        let j: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out.join("fit.json")).unwrap()).unwrap();
        (j["parameters"].clone(), j["error_distance"].as_f64().unwrap())
    };
    let from_wav = fit(format!("{}#2", dir.join("area.wav").display()), "fit_wav");
    let from_csv = fit(dir.join("area.csv").display().to_string(), "fit_csv");
    // The same samples at the same times, the same seed: the same fit exactly.
    assert_eq!(from_wav, from_csv);
    assert!(from_csv.1.is_finite());
}
