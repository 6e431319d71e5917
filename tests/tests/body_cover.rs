//! The body-cover glottis (Story & Titze 1995, Titze & Story 2002 rules) in
//! `graphs/body_cover_letalker.ron`: bounded self-oscillation, F0 against CT
//! activation and the time-step convergence.
//!
//! F0 and peak flow are measured on the last 0.3 s as
//! `tests/pyletalker/measure.py` measures pyLeTalker's run: F0 from the peak
//! of the glottal-area autocorrelation (50–600 Hz, parabolic interpolation),
//! peak flow as the maximum of the glottal flow, open quotient as the share of
//! samples whose glottal area exceeds 10⁻⁶ cm² (the glottal-area open quotient;
//! summary.json's `open_quotient` is the flow's, docs/voice-measures.md "Flow OQ
//! and area OQ"). The comparison with pyLeTalker
//! over a grid of activations and lung pressures is
//! `when_pyletalker_grid_expect_f0_oq_and_peak_flow_within_the_issue_tolerances`.

use phonate_tests::{graph_from_text, run_probes};

/// Samples measured: the last 0.3 s (the onset transient has died by then).
const TAIL_S: f64 = 0.3;

/// F0 (Hz), peak flow (cm³/s), and whether the area oscillates.
#[derive(Debug, Clone, Copy)]
struct Measures {
    f0_hz: f64,
    oq: f64,
    peak_flow: f64,
    max_area: f64,
    oscillating: bool,
    finite: bool,
}

fn measure(area: &[f64], flow: &[f64], fs: f64) -> Measures {
    let finite = area.iter().chain(flow).all(|v| v.is_finite());
    let peak_flow = flow.iter().cloned().fold(f64::MIN, f64::max);
    let (lo, hi) = area.iter().fold((f64::MAX, f64::MIN), |(a, b), &v| (a.min(v), b.max(v)));
    // A swing below 0.005 cm² (a tenth of a typical open area) is no oscillation.
    // Open: above 1e-6 cm², far below any open area and above the smoothed closed area.
    let oq = area.iter().filter(|&&a| a > 1e-6).count() as f64 / area.len() as f64;
    if !finite || hi - lo < 5e-3 {
        return Measures { f0_hz: f64::NAN, oq, peak_flow, max_area: hi, oscillating: false, finite };
    }
    let mean = area.iter().sum::<f64>() / area.len() as f64;
    let x: Vec<f64> = area.iter().map(|a| a - mean).collect();
    let r = |lag: usize| x[..x.len() - lag].iter().zip(&x[lag..]).map(|(a, b)| a * b).sum::<f64>();
    let (lo_lag, hi_lag) = ((fs / 600.0) as usize, (fs / 50.0) as usize);
    let lag = (lo_lag..hi_lag).max_by(|&a, &b| r(a).total_cmp(&r(b))).unwrap();
    let (a, b, c) = (r(lag - 1), r(lag), r(lag + 1));
    let den = a - 2.0 * b + c;
    let frac = if den != 0.0 { 0.5 * (a - c) / den } else { 0.0 };
    Measures { f0_hz: fs / (lag as f64 + frac), oq, peak_flow, max_area: hi, oscillating: b > 0.5 * r(0), finite }
}

/// The graph with activations, lung pressure (dyn/cm²) and sample rate replaced.
fn graph_text(act: f64, ata: f64, alc: f64, pl_dyn_cm2: f64, fs: f64) -> String {
    let text = std::fs::read_to_string(phonate_tests::graph_path("body_cover_letalker.ron")).unwrap();
    let text = text.replace("act: 0.2, ata: 0.2, alc: 0.5", &format!("act: {act}, ata: {ata}, alc: {alc}"));
    let text = text.replace("pressure_cmh2o: 7.9945751", &format!("pressure_cmh2o: {}", pl_dyn_cm2 / 980.665));
    text.replace("sample_rate_hz: 44100.0", &format!("sample_rate_hz: {fs:?}"))
}

/// Runs the graph and measures the tail.
fn run(act: f64, ata: f64, alc: f64, pl: f64, fs: f64) -> Measures {
    let g = graph_from_text(&graph_text(act, ata, alc, pl, fs), &[]);
    let probes = run_probes(&g);
    let tail = (TAIL_S * fs).round() as usize;
    let tails: Vec<Vec<f64>> = probes.iter().map(|p| p[p.len() - tail..].to_vec()).collect();
    // Probe order of the graph: ag1, ag2, min_area, glottal_flow, x1, x2, xb, ...
    measure(&tails[2], &tails[3], fs)
}

#[test]
fn when_pyletalker_defaults_expect_bounded_oscillation_in_the_male_range() {
    let m = run(0.2, 0.2, 0.5, 7840.0, 44100.0);
    eprintln!("{m:?}");
    assert!(m.finite && m.oscillating, "{m:?}");
    // A male chest voice at 8 cm H2O: F0 in 80–250 Hz, and a peak glottal
    // flow of a few hundred cm³/s (pyLeTalker's own run of this configuration:
    // 113.9 Hz, 452 cm³/s; the close comparison is the pyLeTalker grid below).
    assert!((80.0..250.0).contains(&m.f0_hz), "{m:?}");
    assert!((100.0..1500.0).contains(&m.peak_flow), "{m:?}");
}

#[test]
fn when_time_step_halved_expect_f0_within_1_percent() {
    // The issue's tolerance: 44.1 kHz against 88.2 kHz.
    let a = run(0.2, 0.2, 0.5, 7840.0, 44100.0);
    let b = run(0.2, 0.2, 0.5, 7840.0, 88200.0);
    eprintln!("44.1 kHz {a:?}\n88.2 kHz {b:?}");
    assert!(a.oscillating && b.oscillating);
    assert!((a.f0_hz / b.f0_hz - 1.0).abs() < 0.01, "F0 {} vs {}", a.f0_hz, b.f0_hz);
}

#[test]
fn when_ct_activation_rises_at_fixed_ta_expect_f0_rises() {
    // Titze & Story (2002): cricothyroid activity lengthens and stiffens the
    // folds, so F0 rises with act at fixed ata (pyLeTalker 0.1.0 at ata 0.25,
    // REFERENCE_NEXT §3.4: 114, 119, 175 Hz at act 0.1, 0.2, 0.7).
    let f0: Vec<f64> = [0.1, 0.3, 0.5].iter().map(|&act| run(act, 0.25, 0.5, 7840.0, 44100.0)).map(|m| {
        assert!(m.oscillating, "{m:?}");
        m.f0_hz
    }).collect();
    eprintln!("F0 at act 0.1, 0.3, 0.5: {f0:?}");
    assert!(f0.windows(2).all(|w| w[1] > w[0]), "{f0:?}");
}

/// The graph at (act, 0.25, 0.5), 7840 dyn/cm², with a contour on the
/// activations given as `points`.
fn with_rules_contour(act: f64, points: &str) -> String {
    graph_text(act, 0.25, 0.5, 7840.0, 44100.0).replacen("    probes: [", &format!("    controls: [(path: \"glottis.rules\", points: [{points}])],\n    probes: ["), 1)
}

#[test]
fn when_the_activations_follow_a_contour_expect_the_static_voice_of_the_held_values() {
    let point = |t: f64, act: f64| format!("({t}, TitzeStory2002(act: {act}, ata: 0.25, alc: 0.5))");
    // A contour that holds the node's own activations changes nothing, bit for bit.
    let held = run_probes(&graph_from_text(&with_rules_contour(0.1, &format!("{}, {}", point(0.0, 0.1), point(0.1, 0.1))), &[]));
    assert!(held == run_probes(&graph_from_text(&graph_text(0.1, 0.25, 0.5, 7840.0, 44100.0), &[])), "a held contour changed the samples");
    // CT activation 0.1 → 0.5 between 0.1 and 0.2 s, then held: over the
    // last 0.3 s the voice is the static act-0.5 voice (the rules derive the
    // same masses and stiffnesses; only the start differs, and the folds'
    // transients decay within a few cycles), F0 within 1% (the step-halving
    // bound), and well above act 0.1's.
    let fs = 44100.0;
    let probes = run_probes(&graph_from_text(&with_rules_contour(0.1, &format!("{}, {}", point(0.1, 0.1), point(0.2, 0.5))), &[]));
    let tail = (TAIL_S * fs).round() as usize;
    let t: Vec<Vec<f64>> = probes.iter().map(|p| p[p.len() - tail..].to_vec()).collect();
    let moved = measure(&t[2], &t[3], fs);
    let (low, high) = (run(0.1, 0.25, 0.5, 7840.0, fs), run(0.5, 0.25, 0.5, 7840.0, fs));
    eprintln!("F0: act 0.1 static {:.2} Hz, act 0.5 static {:.2} Hz, contour 0.1 -> 0.5 {:.2} Hz", low.f0_hz, high.f0_hz, moved.f0_hz);
    assert!(moved.oscillating && (moved.f0_hz / high.f0_hz - 1.0).abs() < 0.01, "{moved:?} vs {high:?}");
    assert!(moved.f0_hz > 1.05 * low.f0_hz, "{moved:?} vs {low:?}");
}

#[test]
fn when_an_activation_contour_is_bad_expect_exit_2_located() {
    let dir = phonate_tests::scratch("body_cover_bad_rules_contour");
    let data = format!("{}/", phonate_tests::repo_root().join("data").display());
    for (name, text, piece) in [
        ("range", with_rules_contour(0.1, "(0.0, TitzeStory2002(act: 1.5, ata: 0.25, alc: 0.5))"), "act must be between 0 and 1, got 1.5"),
        ("explicit_point", with_rules_contour(0.1, "(0.0, Explicit)"), "`Explicit` cannot be a contour point"),
        ("number", with_rules_contour(0.1, "(0.0, 0.3)"), "`0.3` does not fit the field"),
    ] {
        let path = dir.join(format!("{name}.ron"));
        std::fs::write(&path, text.replace("../data/", &data)).unwrap();
        let (code, _, err) = phonate_tests::cli(&["check", path.to_str().unwrap()]);
        let line = text.lines().position(|l| l.contains("controls: [")).unwrap() + 1;
        assert_eq!(code, 2, "{name}: {err}");
        assert!(err.contains(&format!("{name}.ron:{line}:")) && err.contains("node `glottis`") && err.contains("field `rules`") && err.contains(piece), "{name}: {err}");
    }
}

#[test]
fn when_activation_outside_0_1_expect_exit_2_naming_file_line_node_and_field() {
    let dir = phonate_tests::scratch("body_cover_bad_activation");
    let text = graph_text(1.5, 0.2, 0.5, 7840.0, 44100.0).replace("../data/", &format!("{}/", phonate_tests::repo_root().join("data").display()));
    let path = dir.join("bad.ron");
    std::fs::write(&path, &text).unwrap();
    let (code, _, err) = phonate_tests::cli(&["run", path.to_str().unwrap(), "--out", dir.join("out").to_str().unwrap()]);
    assert_eq!(code, 2, "{err}");
    // The error points at the `rules:` line of the graph.
    let line = text.lines().position(|l| l.contains("rules: TitzeStory2002")).unwrap() + 1;
    assert!(err.contains(&format!("bad.ron:{line}:")), "{err}");
    assert!(err.contains("node `glottis`") && err.contains("field `rules`") && err.contains("act must be between 0 and 1, got 1.5"), "{err}");
    assert!(!dir.join("out").join("summary.json").exists(), "nothing is written on bad input");
}

/// (act, ata, alc, lung pressure dyn/cm²) where pyLeTalker 0.1.0 oscillates and
/// stays bounded (largest glottal area under 2 cm²): act 0.1–0.7, ata 0.1–0.5,
/// alc 0.3–0.7, P_L 2000–11760 dyn/cm² (2–12 cm H2O).
const AGREEING: [(f64, f64, f64, f64); 18] = [
    (0.2, 0.2, 0.5, 7840.0),
    (0.2, 0.2, 0.5, 3000.0),
    (0.2, 0.2, 0.5, 5880.0),
    (0.2, 0.2, 0.5, 11760.0),
    (0.2, 0.2, 0.3, 7840.0),
    (0.2, 0.2, 0.7, 7840.0),
    (0.1, 0.25, 0.5, 2000.0),
    (0.1, 0.25, 0.5, 7840.0),
    (0.1, 0.25, 0.5, 11760.0),
    (0.1, 0.4, 0.5, 7840.0),
    (0.1, 0.5, 0.5, 7840.0),
    (0.15, 0.25, 0.5, 7840.0),
    (0.25, 0.25, 0.5, 7840.0),
    (0.2, 0.5, 0.5, 11760.0),
    (0.3, 0.1, 0.5, 7840.0),
    (0.3, 0.1, 0.5, 11760.0),
    (0.5, 0.5, 0.5, 7840.0),
    (0.7, 0.5, 0.5, 7840.0),
];

/// Points where pyLeTalker 0.1.0 runs away (glottal areas of 24–30 cm²: its
/// folds pass through each other without a collision force): left out of the
/// comparison; phonate must stay finite and physical there.
const PYLETALKER_DIVERGES: [(f64, f64, f64, f64); 4] = [(0.4, 0.2, 0.5, 7840.0), (0.3, 0.25, 0.5, 7840.0), (0.5, 0.25, 0.5, 7840.0), (0.2, 0.2, 0.5, 9800.0)];

/// Points below pyLeTalker's phonation threshold (the folds settle).
const PYLETALKER_SILENT: [(f64, f64, f64, f64); 2] = [(0.2, 0.2, 0.5, 700.0), (0.2, 0.2, 0.5, 1000.0)];

/// The Python of the virtual environment tests/pyletalker/setup.sh makes (.ci/run calls it).
fn pyletalker_python() -> std::path::PathBuf {
    let py = phonate_tests::repo_root().join("target/pyletalker-venv/bin/python");
    assert!(py.exists(), "pyLeTalker is not installed: run `sh tests/pyletalker/setup.sh` ({} missing)", py.display());
    py
}

/// pyLeTalker 0.1.0's run of one point, measured by tests/pyletalker/measure.py
/// with the definitions of [`measure`].
fn pyletalker(p: (f64, f64, f64, f64)) -> Measures {
    let script = phonate_tests::repo_root().join("tests/pyletalker/measure.py");
    let out = std::process::Command::new(pyletalker_python())
        .arg(&script)
        .args([p.0, p.1, p.2, p.3].map(|v| v.to_string()))
        .output()
        .expect("runs python");
    assert!(out.status.success(), "measure.py {p:?}: {}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("one JSON line");
    let num = |k: &str| v[k].as_f64().unwrap_or(f64::NAN);
    Measures {
        f0_hz: num("f0_hz"),
        oq: num("oq"),
        peak_flow: num("peak_flow_cm3_s"),
        max_area: num("max_area_cm2"),
        oscillating: v["oscillating"].as_bool().unwrap_or(false),
        finite: v["finite"].as_bool().unwrap_or(false),
    }
}

/// pyLeTalker over `points`, two processes at a time (pure Python, ~7 s a point).
fn pyletalker_all(points: &[(f64, f64, f64, f64)]) -> Vec<Measures> {
    let next = std::sync::atomic::AtomicUsize::new(0);
    let results = std::sync::Mutex::new(vec![None; points.len()]);
    std::thread::scope(|s| {
        for _ in 0..2 {
            s.spawn(|| loop {
                let i = next.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
                if i >= points.len() {
                    break;
                }
                let m = pyletalker(points[i]);
                results.lock().unwrap()[i] = Some(m);
            });
        }
    });
    results.into_inner().unwrap().into_iter().map(|m| m.expect("measured")).collect()
}

#[test]
fn when_pyletalker_grid_expect_f0_oq_and_peak_flow_within_the_issue_tolerances() {
    // The issue's targets: F0 within 3%, open quotient within 0.05, peak flow
    // within 10% of pyLeTalker 0.1.0 on the same configuration (the graph).
    let points: Vec<_> = AGREEING.iter().chain(&PYLETALKER_DIVERGES).chain(&PYLETALKER_SILENT).copied().collect();
    let theirs = pyletalker_all(&points);
    let mut worst = [(0.0f64, (0.0, 0.0, 0.0, 0.0)); 3];
    let mut failures = Vec::new();
    for (&p, py) in points.iter().zip(&theirs) {
        let ours = run(p.0, p.1, p.2, p.3, 44100.0);
        eprintln!("{p:?}\n  pyLeTalker {py:?}\n  phonate    {ours:?}");
        assert!(ours.finite && ours.max_area < 2.0, "{p:?}: phonate must stay finite and bounded: {ours:?}");
        if PYLETALKER_DIVERGES.contains(&p) {
            // Checks the list: pyLeTalker still runs away here.
            assert!(py.max_area > 2.0, "{p:?} was listed as diverging in pyLeTalker: {py:?}");
            continue;
        }
        if PYLETALKER_SILENT.contains(&p) {
            assert!(!py.oscillating, "{p:?} was listed as silent in pyLeTalker: {py:?}");
            assert!(!ours.oscillating, "{p:?}: pyLeTalker does not oscillate, phonate does: {ours:?}");
            continue;
        }
        assert!(py.finite && py.oscillating && py.max_area < 2.0, "{p:?} was listed as agreeing, pyLeTalker: {py:?}");
        assert!(ours.oscillating, "{p:?}: pyLeTalker oscillates, phonate does not: {ours:?}");
        let errors = [(ours.f0_hz / py.f0_hz - 1.0).abs(), (ours.oq - py.oq).abs(), (ours.peak_flow / py.peak_flow - 1.0).abs()];
        for (i, (e, tol)) in errors.iter().zip([0.03, 0.05, 0.10]).enumerate() {
            if *e > worst[i].0 {
                worst[i] = (*e, p);
            }
            if e > &tol {
                failures.push(format!("{p:?} measure {i}: error {e:.4} over {tol}"));
            }
        }
    }
    eprintln!("worst F0 {:.4} at {:?}; OQ {:.4} at {:?}; peak flow {:.4} at {:?}", worst[0].0, worst[0].1, worst[1].0, worst[1].1, worst[2].0, worst[2].1);
    assert!(failures.is_empty(), "{failures:#?}");
}

#[test]
fn when_the_flow_reverses_after_opening_expect_the_summary_open_quotient_below_the_area_one() {
    // summary.json's open_quotient is the flow's (10% of the AC flow above the
    // closed phase's flow); the area OQ of `measure` is the share of time the
    // glottis is open, measured on the same run. The flow OQ is the shorter by
    // the time the flow takes to reach its 10% level after the area opens: at
    // act 0.1, ata 0.1 the flow first reverses (to −66 cm³/s) and the gap is
    // 0.062 of a period; at the default 0.007. 0.08 bounds both. Before the
    // baseline was the closed phase's flow the summary read 0.97 at act 0.1,
    // ata 0.1 (the reversed flow as the baseline counted the closed phase as open).
    let data = format!("{}/", phonate_tests::repo_root().join("data").display());
    for (act, ata) in [(0.1, 0.1), (0.2, 0.2)] {
        let dir = phonate_tests::scratch(&format!("body_cover_oq_{act}_{ata}"));
        let path = dir.join("g.ron");
        std::fs::write(&path, graph_text(act, ata, 0.5, 7840.0, 44100.0).replace("../data/", &data)).unwrap();
        let (code, _, err) = phonate_tests::cli(&["run", path.to_str().unwrap(), "--out", dir.join("out").to_str().unwrap()]);
        assert_eq!(code, 0, "{err}");
        let summary: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(dir.join("out/summary.json")).unwrap()).unwrap();
        let flow_oq = summary["voice"]["open_quotient"].as_f64().unwrap();
        let area_oq = run(act, ata, 0.5, 7840.0, 44100.0).oq;
        eprintln!("act {act}, ata {ata}: flow OQ {flow_oq:.4}, area OQ {area_oq:.4}, min flow {}", summary["voice"]["min_flow_cm3_s"]);
        assert!(flow_oq <= area_oq && area_oq - flow_oq < 0.08, "act {act}, ata {ata}: flow OQ {flow_oq} against area OQ {area_oq}");
        // Closed, the Titze (2002) flow law passes no flow: the closed phase's
        // flow is 0 up to the band limit's ringing (its median, well below 1 cm³/s).
        assert!(summary["voice"]["min_flow_cm3_s"].as_f64().unwrap().abs() < 1.0, "{}", summary["voice"]);
    }
}
