//! Perturbation generators (`Jitter`, `Shimmer`, `Flutter` in a control) and
//! the measured jitter and shimmer of summary.json's `voice.perturbation`
//! (Praat's local definitions, REFERENCE_NEXT §5.2–5.3), on the Titze (1984)
//! ribbon glottis of graphs/ribbon_titze_a.ron: its F0 and amplitude are
//! fields, so a requested perturbation reaches the voice without a mass
//! model's own dynamics in between.

use phonate_tests::{cli, repo_root, scratch};


/// ribbon_titze_a.ron with `controls`, its data paths made absolute so the
/// file runs from a scratch directory.
fn titze_with(controls: &str) -> String {
    let text = std::fs::read_to_string(repo_root().join("graphs/ribbon_titze_a.ron")).unwrap();
    let data = format!("{}/", repo_root().join("data").display());
    text.replace("../data/", &data).replacen("    probes: [", &format!("    controls: [{controls}],\n    probes: ["), 1)
}

/// `voice.perturbation` of a run of `text` for `duration_s` with `sets`.
fn perturbation(name: &str, text: &str, duration_s: &str, sets: &[&str]) -> serde_json::Value {
    let dir = scratch(&format!("perturbation_{name}"));
    let p = dir.join("g.ron");
    std::fs::write(&p, text).unwrap();
    let out = dir.join("out");
    let mut args = vec!["run", p.to_str().unwrap(), "--out", out.to_str().unwrap(), "--duration-s", duration_s];
    for s in sets {
        args.extend(["--set", s]);
    }
    let (code, _, err) = cli(&args);
    assert_eq!(code, 0, "{name}: {err}");
    let s: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    println!("{name}: {}", s["voice"]["perturbation"]);
    s["voice"]["perturbation"].clone()
}

fn num(v: &serde_json::Value, key: &str) -> f64 {
    v[key].as_f64().unwrap_or_else(|| panic!("`{key}` is not a number: {v}"))
}

#[test]
fn when_unperturbed_expect_jitter_and_shimmer_below_a_tenth_of_a_percent() {
    // The kinematics are exactly periodic; what is left is the tract's
    // settling and the band-limited grid (a few 1e-3 %).
    let p = perturbation("none", &titze_with(""), "1.0", &[]);
    assert!(num(&p, "jitter_local_percent") < 0.1 && num(&p, "shimmer_local_percent") < 0.1, "{p}");
    // 0.1% of amplitude in dB: 20·log10(1.001) = 0.0087 dB.
    assert!(num(&p, "shimmer_local_db") < 0.0087, "{p}");
}

#[test]
fn when_jitter_one_percent_on_f0_expect_praat_local_jitter_of_one_percent() {
    // Jitter(1.0) draws periods T(1 + ε_k) with E|ε_{k+1} − ε_k| = 1%, so
    // Praat's local jitter of the held periods is 1% in expectation. The
    // held value changes at phase 0.5, the closure of this glottis (its area
    // closes at half a cycle: tests/tests/ribbon.rs), where the pulses are
    // marked, so the pulse-to-pulse periods are the held ones. 20%: the
    // issue's tolerance; the sampling spread of 119 periods is about 8%.
    let text = titze_with(r#"(path: "glottis.f0_hz", generators: [Jitter(percent: 1.0, seed: 7, phase: 0.5)])"#);
    let p = perturbation("jitter", &text, "2.0", &[]);
    let j = num(&p, "jitter_local_percent");
    assert!((j / 1.0 - 1.0).abs() < 0.2, "jitter {j}%");
    // Deterministic: the same seed gives the same voice, another seed another one.
    assert_eq!(perturbation("jitter_again", &text, "2.0", &[]), p);
    let other = perturbation("jitter_seed", &text.replace("seed: 7", "seed: 8"), "2.0", &[]);
    assert_ne!(num(&other, "jitter_local_percent"), j);
}

#[test]
fn when_shimmer_three_percent_on_amplitude_expect_praat_local_shimmer_of_three_percent() {
    // Shimmer(3.0) multiplies ξm by 1 + ε_k over each 1/120 s cycle (from its
    // opening at phase 0), so the area's local shimmer is 3%. The flow follows
    // the area where the glottis is small against the tract (ξm = 0.04 cm,
    // a peak area of 0.06 cm²: the glottal resistance dominates). The static
    // reference: two runs at ξm ± 3% give the flow's amplitude sensitivity
    // S = d ln A / d ln ξm, and it must be within 15% of 1 for the request to
    // reach the voice. Then local shimmer 3% within 20% (the issue's
    // tolerance), and in dB 20·log10(e)·3% = 0.2606 dB within 20% (the
    // first-order relation of the two definitions; Praat computes both).
    let sets = ["glottis.xi_m_cm=0.04"];
    let static_amp = |x: &str| {
        let text = titze_with("");
        let dir = scratch(&format!("perturbation_static_{x}"));
        std::fs::write(dir.join("g.ron"), text).unwrap();
        let out = dir.join("out");
        let (code, _, err) = cli(&["run", dir.join("g.ron").to_str().unwrap(), "--out", out.to_str().unwrap(), "--set", &format!("glottis.xi_m_cm={x}")]);
        assert_eq!(code, 0, "{err}");
        let s: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
        s["voice"]["peak_flow_cm3_s"].as_f64().unwrap()
    };
    let sensitivity = (static_amp("0.0412") / static_amp("0.0388")).ln() / (0.0412f64 / 0.0388).ln();
    println!("flow amplitude sensitivity to xi_m at 0.04 cm: {sensitivity:.3}");
    assert!((sensitivity - 1.0).abs() < 0.15, "S = {sensitivity}");
    let text = titze_with(r#"(path: "glottis.xi_m_cm", generators: [Shimmer(percent: 3.0, seed: 3, period_s: 0.008333333333333333)])"#);
    let p = perturbation("shimmer", &text, "2.0", &sets);
    let (s, db) = (num(&p, "shimmer_local_percent"), num(&p, "shimmer_local_db"));
    assert!((s / 3.0 - 1.0).abs() < 0.2, "shimmer {s}%");
    let expected_db = 20.0 * std::f64::consts::E.log10() * 0.03;
    assert!((db / expected_db - 1.0).abs() < 0.2, "shimmer {db} dB (expected {expected_db})");
}
