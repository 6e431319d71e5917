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
fn when_two_mass_a_runs_at_16_to_96_khz_expect_f0_to_follow_the_simulation_drift_only() {
    // The simulated F0 itself moves with the time step: the mass glottis takes
    // its areas one step late (IF72 eq. 18, two_mass.rs "Lagging decision"), a
    // first-order error, 146.8 Hz at 16 kHz to 150.0 Hz at 96 kHz. The issue's
    // 1% across 16–96 kHz needs that fixed in the node; the measure must add
    // nothing on top: F0 is linear in Δt to 0.2% (the simulation's own drift
    // has higher-order terms, measured up to 0.12%; a measurement jitter of
    // one sample at 16 kHz would be 0.9%).
    let f0: Vec<f64> = RATES_HZ.iter().map(|&fs| num(&voice_at(fs, "f0"), "f0_hz")).collect();
    let dt: Vec<f64> = RATES_HZ.iter().map(|fs| 1.0 / fs).collect();
    let n = dt.len() as f64;
    let (mx, my) = (dt.iter().sum::<f64>() / n, f0.iter().sum::<f64>() / n);
    let slope = dt.iter().zip(&f0).map(|(x, y)| (x - mx) * (y - my)).sum::<f64>() / dt.iter().map(|x| (x - mx) * (x - mx)).sum::<f64>();
    let f0_limit = my - slope * mx;
    eprintln!("F0 {f0:?}: {f0_limit:.3} Hz at Δt → 0, {:.3} Hz per µs of step", slope * 1e-6);
    for (x, y) in dt.iter().zip(&f0) {
        let fit = f0_limit + slope * x;
        assert!((y / fit - 1.0).abs() < 2e-3, "F0 {y} vs the linear drift {fit}");
    }
    // Between 44.1 and 96 kHz the drift is within the 1%.
    assert!((f0[3] / f0[4] - 1.0).abs() < 0.01, "{f0:?}");
}
