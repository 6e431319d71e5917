//! Every example graph in graphs/ loads, runs and produces finite probes.

use phonate_tests::*;

#[test]
fn when_running_every_example_graph_expect_finite_outputs_and_summary() {
    let mut seen = 0;
    for entry in std::fs::read_dir(repo_root().join("graphs")).unwrap() {
        let p = entry.unwrap().path();
        if p.extension().and_then(|e| e.to_str()) != Some("ron") {
            continue;
        }
        let name = p.file_name().unwrap().to_str().unwrap().to_string();
        let out = scratch(&format!("graph_{name}"));
        let (code, stdout, err) = cli(&["run", p.to_str().unwrap(), "--out", out.to_str().unwrap(), "--duration-s", "0.05"]);
        assert_eq!(code, 0, "{name}: {err}");
        println!("{stdout}");
        let s: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
        for key in ["graph", "sample_rate_hz", "duration_s", "steps", "wall_time_s", "realtime_factor", "probes"] {
            assert!(s.get(key).is_some(), "{name}: summary.json lacks `{key}`");
        }
        // 0.05 s at the graph's rate.
        assert_eq!(s["steps"].as_u64().unwrap() as f64, (0.05 * s["sample_rate_hz"].as_f64().unwrap()).round());
        for (probe, v) in s["probes"].as_object().unwrap() {
            for k in ["min", "max", "rms"] {
                assert!(v[k].as_f64().is_some_and(f64::is_finite), "{name}: probe {probe} {k} = {}", v[k]);
            }
        }
        let csv = std::fs::read_to_string(out.join("signals.csv")).unwrap();
        assert!(csv.starts_with("t_s,"));
        assert_eq!(csv.lines().count() as u64, s["steps"].as_u64().unwrap() + 1);
        seen += 1;
    }
    assert!(seen >= 2);
}

#[test]
fn when_vowel_a_runs_expect_speech_wav_and_formants_near_ac() {
    // The lip flow of the pulse-driven /ɑ/ carries the tract resonances: its
    // spectrum envelope peaks near the AC F1 (828 Hz). Harmonics are 120 Hz
    // apart, so the strongest harmonic in 600–1100 Hz lies within 60 Hz of F1.
    let out = scratch("vowel_a_run");
    let (code, _, err) = cli(&["run", graph_path("vowel_a_tract.ron").to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    let wav = std::fs::read(out.join("speech.wav")).unwrap();
    assert_eq!(&wav[..4], b"RIFF");
    let g = load_graph("vowel_a_tract.ron", &[]);
    let lip = &run_probes(&g)[1];
    let n = 16384;
    let x = &lip[lip.len() - n..];
    let db = phonate_analysis::spectrum::magnitude_db_hann(x, n);
    let fs = 44100.0;
    let (mut best, mut fbest) = (f64::NEG_INFINITY, 0.0);
    for (k, v) in db.iter().enumerate() {
        let f = k as f64 * fs / n as f64;
        if (600.0..1100.0).contains(&f) && *v > best {
            best = *v;
            fbest = f;
        }
    }
    let f1 = ac_resonances(&g, "glottis", "lips.flow", 2000.0, 1.0)[0].f_hz;
    println!("strongest harmonic {fbest:.1} Hz, AC F1 {f1:.1} Hz");
    assert!((fbest - f1).abs() < 60.0);
}
