//! Golden summaries: every graph in graphs/ still gives the committed probe
//! RMS, AC resonances and voice measures (tolerances in `xtask::golden::compare`).

#[test]
fn when_summarizing_every_graph_expect_committed_golden_values() {
    let graphs = xtask::example_graphs();
    assert!(graphs.len() >= 2);
    let mut problems = Vec::new();
    for g in &graphs {
        let fresh = xtask::golden::summary(g).unwrap();
        let path = xtask::golden::golden_path(g);
        let Ok(text) = std::fs::read_to_string(&path) else {
            problems.push(format!("{}: no golden file {}", g.display(), path.display()));
            continue;
        };
        let golden: serde_json::Value = serde_json::from_str(&text).unwrap();
        println!("{}: {}", g.display(), serde_json::to_string(&fresh).unwrap());
        problems.extend(xtask::golden::compare(&fresh, &golden));
    }
    // A golden file whose graph is gone is stale too.
    for e in std::fs::read_dir(xtask::repo_root().join("tests").join("golden")).unwrap().flatten() {
        let stem = e.path().file_stem().and_then(|s| s.to_str()).unwrap_or_default().to_string();
        if !graphs.iter().any(|g| g.file_stem().and_then(|s| s.to_str()) == Some(stem.as_str())) {
            problems.push(format!("{}: no graph graphs/{stem}.ron", e.path().display()));
        }
    }
    assert!(problems.is_empty(), "golden summaries differ; if the change is intended, run `{}` and commit tests/golden:\n{}", xtask::golden::GOLDEN_COMMAND, problems.join("\n"));
}

#[test]
fn when_rounding_to_significant_digits_expect_decimal_values() {
    assert_eq!(xtask::golden::round_sig(123.456, 4), 123.5);
    assert_eq!(xtask::golden::round_sig(-0.00123456, 3), -0.00123);
    assert_eq!(xtask::golden::round_sig(0.0, 4), 0.0);
}

#[test]
fn when_a_resonance_moves_expect_compare_to_report_it() {
    let a = serde_json::json!({"graph": "g.ron", "sample_rate_hz": 44100.0, "steps": 10, "probes": {"p": {"rms": 1.0}}, "ac": {"resonances": [{"f_hz": 500.0, "bandwidth_hz": 50.0}]}});
    let mut b = a.clone();
    assert!(xtask::golden::compare(&a, &b).is_empty());
    b["ac"]["resonances"][0]["f_hz"] = serde_json::json!(500.3);
    b["probes"]["p"]["rms"] = serde_json::json!(1.01);
    let d = xtask::golden::compare(&a, &b);
    assert_eq!(d.len(), 2, "{d:?}");
}
