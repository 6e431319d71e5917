//! Contours: parameters that follow time (`controls:` in a graph, `--control`
//! on the command line). References: static runs of the same graph at the
//! contour's end values, and Ishizaka & Flanagan (1972) for the onset.

use phonate_tests::*;

/// The probe `name` of a run.
fn probe<'a>(g: &phonate_core::Graph, probes: &'a [Vec<f64>], name: &str) -> &'a [f64] {
    &probes[g.probes.iter().position(|p| p.name == name).unwrap_or_else(|| panic!("no probe {name}"))]
}

/// F0 over the samples `from..to` of a glottal area: whole periods between
/// the first and last upward crossings of the window's own mean
/// (`phonate_analysis::voice::upward_crossings`, interpolated to a fraction of
/// a sample), so a slowly changing amplitude does not bias it.
fn f0_in(area: &[f64], fs: f64, from_s: f64, to_s: f64) -> f64 {
    let w = &area[(from_s * fs) as usize..(to_s * fs) as usize];
    let c = phonate_analysis::voice::upward_crossings(w);
    assert!(c.len() >= 3, "no oscillation in {from_s}..{to_s} s");
    (c.len() - 1) as f64 * fs / (c[c.len() - 1] - c[0])
}

#[test]
fn when_tension_glides_expect_f0_rising_monotonically_to_the_static_f0s_at_its_ends() {
    // f0_glide: Q = 0.8 until 0.2 s, linear to 1.6 at 1.0 s, then held. The
    // static references are two_mass_a at Q = 0.8 and 1.6 (same lungs, same
    // tract), measured over their second halves; the issue allows 1%.
    let g = load_graph("f0_glide.ron", &[]);
    let fs = g.solver.sample_rate_hz;
    let p = run_probes(&g);
    let area = probe(&g, &p, "ag1");
    let start = f0_in(area, fs, 0.1, 0.2);
    let end = f0_in(area, fs, 1.05, 1.2);
    let mut last = 0.0;
    for k in 0..16 {
        // 50 ms windows through the glide: each F0 above the one before.
        let t0 = 0.2 + 0.05 * k as f64;
        let f = f0_in(area, fs, t0, t0 + 0.05);
        assert!(f > last, "F0 {f} Hz at {t0} s after {last} Hz");
        last = f;
    }
    for (q, glide_f0) in [(0.8, start), (1.6, end)] {
        let s = load_graph("two_mass_a.ron", &[("glottis.tension_q", &q.to_string())]);
        let sp = run_probes(&s);
        let f = f0_in(probe(&s, &sp, "ag1"), fs, 0.25, 0.5);
        assert!(rel(glide_f0, f) < 0.01, "Q = {q}: glide {glide_f0} Hz, static {f} Hz");
    }
    // IF72 p.1259: F0 roughly proportional to Q; doubling Q here raises it by 1.64.
    assert!((1.4..2.0).contains(&(end / start)), "{start} → {end} Hz");
}

#[test]
fn when_a_contour_holds_the_static_value_expect_the_static_samples_bit_for_bit() {
    // The parameter phase re-derives the fold parameters from the same fields,
    // so a contour that never leaves the file's value changes nothing.
    let text = std::fs::read_to_string(graph_path("two_mass_a.ron")).unwrap();
    let with = text.replacen("    probes: [", "    controls: [(path: \"glottis.tension_q\", points: [(0.0, 1.0), (0.2, 1.0)])],\n    probes: [", 1);
    let a = run_probes(&graph_from_text(&text.replace("duration_s: 0.5", "duration_s: 0.05"), &[]));
    let b = run_probes(&graph_from_text(&with.replace("duration_s: 0.5", "duration_s: 0.05"), &[]));
    assert_eq!(a, b);
}

#[test]
fn when_lung_pressure_ramps_expect_an_onset_above_if72_threshold_and_an_offset_below_it() {
    // onset_offset: P_L 0 → 10 cm H2O over 0.4 s, held 0.2 s, back to 0 at 1 s.
    // IF72 p.1258: about 2 cm H2O is the least pressure that sustains voicing.
    // Oscillation starting from rest needs longer to grow (the onset delay) and
    // starts at a higher pressure than the one at which it dies on the way down
    // (onset-offset hysteresis). Measured: onset near 4.3 cm H2O, offset near 1.5.
    let g = load_graph("onset_offset.ron", &[]);
    let fs = g.solver.sample_rate_hz;
    let p = run_probes(&g);
    let area = probe(&g, &p, "ag1");
    let pressure = |t: f64| if t < 0.4 { 10.0 * t / 0.4 } else if t < 0.6 { 10.0 } else { 10.0 * (1.0 - t) / 0.4 };
    // 10 ms windows voiced when the area swings by over 0.05 cm² (a quarter of the steady 0.22 cm²).
    let win = (0.01 * fs) as usize;
    let voiced: Vec<(f64, bool)> = area
        .chunks(win)
        .enumerate()
        .map(|(k, w)| (k as f64 * 0.01, w.iter().cloned().fold(f64::MIN, f64::max) - w.iter().cloned().fold(f64::MAX, f64::min) > 0.05))
        .collect();
    let onset = voiced.iter().find(|v| v.1).expect("the voice starts").0;
    let offset = voiced.iter().rev().find(|v| v.1).expect("the voice stops").0 + 0.01;
    assert!(voiced.iter().filter(|v| v.0 > onset && v.0 < offset - 0.01).all(|v| v.1), "voicing is continuous between onset and offset");
    assert!((2.0..6.0).contains(&pressure(onset)), "onset at {onset} s, {} cm H2O", pressure(onset));
    assert!(onset > 0.08 + 0.02, "the onset lags the 2 cm H2O crossing (0.08 s) by at least 20 ms: {onset} s");
    assert!(pressure(offset) < pressure(onset) && offset < 1.0, "offset at {offset} s, {} cm H2O", pressure(offset));
}

#[test]
fn when_a_contour_comes_from_a_csv_with_control_expect_the_same_samples_as_in_the_graph() {
    let dir = scratch("controls-csv");
    let csv = dir.join("p.csv");
    std::fs::write(&csv, "t_s,value\n0,0\n0.4,10\n0.6,10\n1.0,0\n").unwrap();
    let g = graph_path("onset_offset.ron");
    let text = std::fs::read_to_string(&g).unwrap();
    let start = text.find("    controls: [").unwrap();
    let without = format!("{}){}", &text[..start], "\n");
    let bare = dir.join("bare.ron");
    std::fs::write(&bare, without.replace("../data/", &format!("{}/data/", repo_root().display()))).unwrap();
    let (a, b) = (dir.join("a"), dir.join("b"));
    let arg = format!("lungs.pressure_cmh2o={}", csv.display());
    let (code, _, err) = cli(&["run", bare.to_str().unwrap(), "--control", &arg, "--duration-s", "0.3", "--out", a.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    let (code, _, err) = cli(&["run", g.to_str().unwrap(), "--duration-s", "0.3", "--out", b.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(std::fs::read(a.join("signals.csv")).unwrap(), std::fs::read(b.join("signals.csv")).unwrap());
}

#[test]
fn when_controls_are_bad_expect_exit_2_with_located_messages() {
    let dir = scratch("controls-bad");
    let base = std::fs::read_to_string(graph_path("two_mass_a.ron")).unwrap().replace("../data/", &format!("{}/data/", repo_root().display()));
    let cases: [(&str, &str); 9] = [
        (r#"(path: "glottis.tension_q", points: [(0.2, 1.0), (0.1, 1.2)])"#, "strictly increasing"),
        (r#"(path: "larynx.tension_q", points: [(0.0, 1.0)])"#, "no node `larynx`"),
        (r#"(path: "glottis.tension", points: [(0.0, 1.0)])"#, "has no field `tension`"),
        (r#"(path: "glottis.tension_q", points: [(0.0, "high")])"#, "not a number"),
        (r#"(path: "glottis.tension_q", points: [(0.0, 20.0)])"#, "must be between 0.1 and 10"),
        (r#"(path: "glottis.tension_q", points: [(0.0, NaN)])"#, "must be finite"),
        (r#"(path: "glottis.tension_q", points: [])"#, "at least one point"),
        (r#"(path: "glottis.length_cm", points: [(0.0, 1.2)])"#, "cannot follow a contour"),
        (r#"(path: "tract.topology", points: [(0.0, T)])"#, "cannot follow a contour: a field that shapes the system"),
    ];
    for (i, (control, expected)) in cases.iter().enumerate() {
        let text = base.replacen("    probes: [", &format!("    controls: [{control}],\n    probes: ["), 1);
        let f = dir.join(format!("bad{i}.ron"));
        std::fs::write(&f, &text).unwrap();
        let (code, _, err) = cli(&["check", f.to_str().unwrap()]);
        assert_eq!(code, 2, "{control}: {err}");
        assert!(err.contains(expected), "{control}: expected `{expected}` in {err}");
        // Located: file:line:column of the control (or its point).
        let line = text[..text.find(control.split("points").next().unwrap()).unwrap()].lines().count();
        assert!(err.contains(&format!("bad{i}.ron:{line}:")), "{control}: not located at line {line}: {err}");
    }
    let two = base.replacen("    probes: [", "    controls: [(path: \"glottis.tension_q\", points: [(0.0, 1.0)]), (path: \"glottis.tension_q\", points: [(0.0, 1.2)])],\n    probes: [", 1);
    let f = dir.join("two.ron");
    std::fs::write(&f, &two).unwrap();
    let (code, _, err) = cli(&["check", f.to_str().unwrap()]);
    assert_eq!(code, 2);
    assert!(err.contains("has two controls"), "{err}");
}

#[test]
fn when_ac_at_is_not_a_time_expect_exit_2() {
    let out = scratch("controls-ac-at");
    let g = graph_path("f0_glide.ron");
    for bad in ["-1", "NaN", "inf"] {
        let at = format!("--at={bad}");
        let (code, _, err) = cli(&["ac", g.to_str().unwrap(), &at, "--out", out.join("x").to_str().unwrap()]);
        assert_eq!(code, 2, "--at {bad}: {err}");
        assert!(err.contains("--at must be a time >= 0 s"), "{err}");
    }
}

#[test]
fn when_a_control_file_is_not_a_regular_file_expect_exit_2_before_any_read() {
    // --control reads through the same bounded, regular-file reader as every
    // file a graph names: a device would otherwise be read without end.
    let out = scratch("controls-special").join("out");
    let g = graph_path("onset_offset.ron");
    for file in ["/dev/zero", "/tmp"] {
        let arg = format!("lungs.pressure_cmh2o={file}");
        let (code, _, err) = cli(&["run", g.to_str().unwrap(), "--control", &arg, "--duration-s", "0.01", "--out", out.to_str().unwrap()]);
        assert_eq!(code, 2, "{file}: {err}");
        assert!(err.contains("phonate reads only regular files"), "{file}: {err}");
        assert!(!out.exists(), "nothing is written for bad input");
    }
}

#[test]
fn when_a_control_file_sets_a_tract_field_expect_the_static_run_of_that_value_bit_for_bit() {
    // `--control tract.loss_frequency_hz=FILE.csv` holding 2000 Hz stamps the
    // tract's R and G at the first step exactly as a build with
    // `--set tract.loss_frequency_hz=2000` does (same derivation, same stamp
    // order), and nothing changes after it: the samples are those of the
    // static run, digit for digit; a control that steps to 2000 Hz later
    // differs from both (the check can fail).
    let dir = scratch("controls-tract-field");
    let g = graph_path("vowel_a_tract.ron");
    let (held, stepped) = (dir.join("held.csv"), dir.join("stepped.csv"));
    std::fs::write(&held, "t_s,value\n0,2000\n").unwrap();
    std::fs::write(&stepped, "t_s,value\n0,1000\n0.02,2000\n").unwrap();
    let run = |extra: &[&str], out: &str| -> String {
        let out = dir.join(out);
        let mut args = vec!["run", g.to_str().unwrap(), "--duration-s", "0.05", "--out", out.to_str().unwrap()];
        args.extend_from_slice(extra);
        let (code, _, err) = cli(&args);
        assert_eq!(code, 0, "{err}");
        std::fs::read_to_string(out.join("signals.csv")).unwrap()
    };
    let control = format!("tract.loss_frequency_hz={}", held.display());
    let with_control = run(&["--control", &control], "a");
    let with_set = run(&["--set", "tract.loss_frequency_hz=2000.0"], "b");
    assert_eq!(with_control, with_set);
    let control = format!("tract.loss_frequency_hz={}", stepped.display());
    let moved = run(&["--control", &control], "c");
    assert_ne!(moved, with_set);
}
