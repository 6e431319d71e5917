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

#[test]
fn when_f0_glide_runs_expect_per_second_f0_rising_and_equal_to_the_mean_f0_track_of_each_second() {
    // f0_glide.ron: 1.3 s, tension 0.8 → 1.6 from 0.2 to 1.0 s. `voice.per_second`
    // holds [0, 1) and the final partial [1, 1.3) s (it has well over 3 cycles);
    // each F0 is defined as the mean of the f0_track cycles whose middles fall
    // in that second (docs/voice-measures.md), recomputed here from f0_track
    // itself (1e-12: the same sum in another order).
    let out = std::env::temp_dir().join(format!("phonate_voice_measures_{}_glide", std::process::id()));
    let graph = phonate_tests::graph_path("f0_glide.ron");
    let (code, _, err) = cli(&["run", graph.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    let s: Value = serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let _ = std::fs::remove_dir_all(&out);
    let v = &s["voice"];
    let secs = v["per_second"].as_array().unwrap_or_else(|| panic!("no per_second in {v}"));
    let bounds: Vec<(f64, f64)> = secs.iter().map(|m| (num(m, "t_start_s"), num(m, "t_end_s"))).collect();
    assert_eq!(bounds.len(), 2, "{bounds:?}");
    assert_eq!(bounds[0], (0.0, 1.0));
    assert_eq!(bounds[1].0, 1.0);
    assert!((bounds[1].1 - 1.3).abs() < 1e-9, "{bounds:?}");
    let track: Vec<(f64, f64)> = v["f0_track"].as_array().unwrap().iter().map(|p| (num(p, "t_s"), num(p, "f0_hz"))).collect();
    let mut f0s = Vec::new();
    for (m, (a, b)) in secs.iter().zip(&bounds) {
        let cycles: Vec<f64> = track.iter().filter(|p| p.0 >= *a && p.0 < *b).map(|p| p.1).collect();
        let mean = cycles.iter().sum::<f64>() / cycles.len() as f64;
        let f = num(m, "f0_hz");
        eprintln!("{a}..{b} s: F0 {f:.3} Hz over {} cycles, OQ {}, SQ {}", cycles.len(), m["open_quotient"], m["speed_quotient"]);
        assert_eq!(m["f0_cycles"].as_u64(), Some(cycles.len() as u64));
        assert!((f / mean - 1.0).abs() < 1e-12, "{f} vs {mean}");
        for key in ["open_quotient", "speed_quotient", "peak_flow_cm3_s", "min_flow_cm3_s", "max_flow_declination", "phase_lag_deg", "cycles", "null_reasons"] {
            assert!(m.get(key).is_some(), "{key} missing from {m}");
        }
        f0s.push(f);
    }
    // The tension rises through the first second and holds at 1.6 after it:
    // the second second's F0 is higher (IF72: F0 roughly ∝ Q).
    assert!(f0s[1] > 1.2 * f0s[0], "{f0s:?}");
}
