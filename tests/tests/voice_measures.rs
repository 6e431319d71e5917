//! The voice measures of summary.json (docs/voice-measures.md) hold across
//! sample rates: `graphs/two_mass_a.ron` run at 16, 22.05, 32, 44.1 and 96 kHz
//! through `phonate run --sample-rate-hz`, in-process.

use phonate_tests::cli;
use serde_json::Value;

const RATES_HZ: [f64; 5] = [16000.0, 22050.0, 32000.0, 44100.0, 96000.0];

/// The `voice` object of `phonate run two_mass_a.ron` at `fs` for 0.4 s
/// (`tag` keeps the output directories of parallel tests apart).
fn voice_at(fs: f64, tag: &str) -> Value {
    let out = std::env::temp_dir().join(format!("phonate_voice_measures_{}_{tag}_{fs}", std::process::id()));
    let graph = phonate_tests::graph_path("two_mass_a.ron");
    let (code, _, err) = cli(&["run", graph.to_str().unwrap(), "--out", out.to_str().unwrap(), "--duration-s", "0.4", "--sample-rate-hz", &fs.to_string()]);
    assert_eq!(code, 0, "{err}");
    let s: Value = serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let _ = std::fs::remove_dir_all(&out);
    s["voice"].clone()
}

fn num(v: &Value, key: &str) -> f64 {
    v[key].as_f64().unwrap_or_else(|| panic!("{key} is {} in {v}", v[key]))
}

#[test]
fn when_two_mass_a_runs_at_16_to_96_khz_expect_the_same_voice_measures() {
    let runs: Vec<Value> = RATES_HZ.iter().map(|&fs| voice_at(fs, "quotients")).collect();
    for (fs, v) in RATES_HZ.iter().zip(&runs) {
        eprintln!("{fs} Hz: {v}");
    }
    let reference = &runs[RATES_HZ.len() - 1];
    for (fs, v) in RATES_HZ.iter().zip(&runs) {
        // The tolerances for OQ and SQ, against the finest rate: 5%.
        for key in ["open_quotient", "speed_quotient"] {
            let (a, b) = (num(v, key), num(reference, key));
            assert!((a / b - 1.0).abs() < 0.05, "{fs} Hz: {key} {a} vs {b} at 96 kHz");
        }
        // IF72 Fig. 7: the pulse rises slowly and falls fast (right-skewed).
        assert!(num(v, "speed_quotient") > 1.0, "{fs} Hz: {v}");
        assert!(v["null_reasons"].as_object().is_some_and(|o| o.is_empty()), "{fs} Hz: {v}");
    }
}

#[test]
fn when_two_mass_a_runs_at_16_to_96_khz_expect_f0_within_1_percent() {
    // The tolerance, against the finest rate. The simulated F0 itself
    // moves with the time step: with IF72's previous-sample contact flags and
    // areas it went from 146.8 Hz at 16 kHz to 150.0 Hz at 96 kHz (2.2%); the
    // glottis now takes them at the step's predicted midpoint (two_mass.rs
    // "Explicit decision"), measured 149.0 to 150.1 Hz.
    let f0: Vec<f64> = RATES_HZ.iter().map(|&fs| num(&voice_at(fs, "f0"), "f0_hz")).collect();
    eprintln!("F0 {f0:?}");
    let reference = f0[RATES_HZ.len() - 1];
    for (fs, y) in RATES_HZ.iter().zip(&f0) {
        assert!((y / reference - 1.0).abs() < 0.01, "{fs} Hz: F0 {y} vs {reference} at 96 kHz");
    }
}
