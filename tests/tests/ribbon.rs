//! The ribbon glottis through the whole program: graphs/ribbon_a.ron synthesizes
//! /ɑ/ at the prescribed F0, its flow stops when the minimum area closes, and
//! `phonate animate` writes a decodable, deterministic GIF and a PNG frame.

use std::path::Path;

use phonate_tests::{cli, repo_root, scratch};

use phonate_glottogram::f0::f0_autocorrelation_hz;

/// The columns of signals.csv by name.
fn signals(dir: &Path) -> Vec<(String, Vec<f64>)> {
    let text = std::fs::read_to_string(dir.join("signals.csv")).unwrap();
    let mut lines = text.lines().filter(|l| !l.starts_with('#'));
    let header: Vec<String> = lines.next().unwrap().split(',').map(|s| s.trim().to_string()).collect();
    let mut cols: Vec<Vec<f64>> = vec![Vec::new(); header.len()];
    for l in lines {
        for (c, v) in cols.iter_mut().zip(l.split(',')) {
            c.push(v.trim().parse().unwrap());
        }
    }
    header.into_iter().zip(cols).collect()
}

fn column<'a>(s: &'a [(String, Vec<f64>)], name: &str) -> &'a [f64] {
    &s.iter().find(|c| c.0 == name).unwrap_or_else(|| panic!("no column {name}")).1
}

/// F0 of the glottal flow after the 10 ms onset and the first cycles (from 0.1 s).
fn flow_f0_hz(s: &[(String, Vec<f64>)], fs: f64) -> f64 {
    let flow = column(s, "glottal_flow_cm3_s");
    f0_autocorrelation_hz(&flow[(0.1 * fs) as usize..], fs, 60.0, 500.0).expect("a periodic flow")
}

#[test]
fn when_ribbon_a_runs_through_tract_expect_set_f0_and_closed_phase_without_flow() {
    let graph = repo_root().join("graphs/ribbon_a.ron");
    let out = scratch("ribbon-ribbon_a");
    let (code, _, err) = cli(&["run", graph.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    let summary: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let fs = summary["sample_rate_hz"].as_f64().unwrap();
    for (probe, unit) in [("projected_area", "cm2"), ("min_area", "cm2"), ("contact_area", "cm2"), ("egg", "rel"), ("glottal_flow", "cm3_s")] {
        assert_eq!(summary["probes"][probe]["unit"], unit, "{probe}");
    }
    let s = signals(&out);
    // F0 from the glottal flow by normalized autocorrelation with parabolic
    // interpolation (phonate_glottogram::f0); the shared `voice` metrics are not
    // on this branch. The kinematics impose f exactly, so 0.5% is generous: the
    // estimator alone is good to 0.02% (its unit test).
    let f0 = flow_f0_hz(&s, fs);
    let f0_summary = summary["voice"]["f0_hz"].as_f64();
    println!("ribbon_a: F0 from the flow {f0:.4} Hz (set 120 Hz); summary voice.f0_hz = {f0_summary:?}; peak flow {:.1} cm3/s", summary["probes"]["glottal_flow"]["max"]);
    assert!((f0 / 120.0 - 1.0).abs() < 0.005, "F0 {f0}");
    if let Some(f) = f0_summary {
        assert!((f / 120.0 - 1.0).abs() < 0.005, "summary F0 {f}");
    }
    // The minimum area drives the orifice: whenever it is 0, the viscous term
    // (∝ 1/A³ at the smoothing area ε/2 = 5e-7 cm²) leaves < 1e-6 cm³/s of flow
    // (8 cm H2O / 5e15 dyn·s/cm⁵ ~ 1e-12); open, the flow reaches hundreds of cm³/s.
    let (a, u) = (column(&s, "min_area_cm2"), column(&s, "glottal_flow_cm3_s"));
    let closed: Vec<usize> = (0..a.len()).filter(|&i| a[i] == 0.0 && i as f64 > 0.05 * fs).collect();
    assert!(closed.len() as f64 > 0.1 * a.len() as f64, "the glottis must close each cycle");
    assert!(closed.iter().all(|&i| u[i].abs() < 1e-6), "flow through a closed glottis");
    assert!(summary["probes"]["glottal_flow"]["max"].as_f64().unwrap() > 100.0);
    // Glottograms: contact and EGG move in opposite directions (A10.7.3.1).
    let (c, egg) = (column(&s, "contact_area_cm2"), column(&s, "egg_rel"));
    assert!(c.iter().cloned().fold(0.0, f64::max) > 0.1 && egg.iter().cloned().fold(f64::INFINITY, f64::min) < 0.9);
    assert!((1..c.len()).all(|i| (c[i] - c[i - 1]) * (egg[i] - egg[i - 1]) <= 0.0));
}

#[test]
fn when_f0_and_amplitude_set_from_command_line_expect_new_f0() {
    // The field names scripts rely on: glottis.f0_hz, glottis.xi_m_cm, glottis.qa, …
    let graph = repo_root().join("graphs/ribbon_a.ron");
    let out = scratch("ribbon-set_f0");
    let (code, _, err) = cli(&[
        "run", graph.to_str().unwrap(), "--out", out.to_str().unwrap(), "--duration-s", "0.25",
        "--set", "glottis.f0_hz=180.0", "--set", "glottis.xi_m_cm=0.08", "--set", "glottis.qa=0.05", "--set", "glottis.qs=0.4",
        "--set", "glottis.phi_v_rad=1.0", "--set", "glottis.phi_h_rad=0.3", "--set", "glottis.phi_m_rad=0.7853981633974483",
        "--set", "glottis.length_cm=1.2", "--set", "glottis.thickness_cm=0.25",
    ]);
    assert_eq!(code, 0, "{err}");
    let f0 = flow_f0_hz(&signals(&out), 44100.0);
    println!("ribbon_a with f0_hz = 180: F0 from the flow {f0:.4} Hz");
    // Same estimator and tolerance as above.
    assert!((f0 / 180.0 - 1.0).abs() < 0.005, "F0 {f0}");
}

#[test]
fn when_ribbon_fields_bad_expect_exit_2_naming_each_field() {
    let graph = repo_root().join("graphs/ribbon_a.ron");
    let (code, _, err) = cli(&["check", graph.to_str().unwrap(), "--set", "glottis.xi_m_cm=-0.1", "--set", "glottis.n_depth=1"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("xi_m_cm") && err.contains("n_depth"), "{err}");
}

#[test]
fn when_animating_ribbon_a_expect_gif_of_at_least_20_frames_png_and_determinism() {
    let graph = repo_root().join("graphs/ribbon_a.ron");
    let (a, b) = (scratch("ribbon-anim_a"), scratch("ribbon-anim_b"));
    for d in [&a, &b] {
        let (code, _, err) = cli(&["animate", graph.to_str().unwrap(), "--out", d.to_str().unwrap()]);
        assert_eq!(code, 0, "{err}");
    }
    let file = std::fs::File::open(a.join("folds.gif")).unwrap();
    let mut opts = gif::DecodeOptions::new();
    opts.set_color_output(gif::ColorOutput::RGBA);
    let mut dec = opts.read_info(file).unwrap();
    let (w, h) = (dec.width(), dec.height());
    let mut frames = 0;
    while let Some(f) = dec.read_next_frame().unwrap() {
        assert!(f.width == w && f.height == h);
        frames += 1;
    }
    println!("folds.gif: {frames} frames of {w} x {h}");
    // One cycle at the default 24 frames per cycle (the issue asks for >= 20).
    assert_eq!((frames, w, h), (24, 800, 600));
    let png = std::fs::read(a.join("folds_frame.png")).unwrap();
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    for f in ["folds.gif", "folds_frame.png", "glottograms.csv"] {
        assert_eq!(std::fs::read(a.join(f)).unwrap(), std::fs::read(b.join(f)).unwrap(), "{f} differs between two runs");
    }
}

#[test]
fn when_graph_has_no_ribbon_expect_animate_bad_input() {
    let graph = repo_root().join("graphs/vowel_a_tract.ron");
    let (code, _, err) = cli(&["animate", graph.to_str().unwrap(), "--out", scratch("ribbon-no_ribbon").to_str().unwrap()]);
    assert_eq!(code, 2);
    assert!(err.contains("ribbon_glottis"), "{err}");
}

#[test]
fn when_node_example_loaded_expect_valid_graph() {
    // The RON example of `phonate nodes` (and the rustdoc) is a working spec.
    let info = phonate_core::params::lookup("ribbon_glottis").expect("registered");
    let text = format!(
        r#"#![enable(implicit_some)]
(solver: (sample_rate_hz: 44100.0, duration_s: 0.01),
 nodes: [(name: "lungs", kind: {{"pressure_source": (pressure_cmh2o: 8.0)}}),
         (name: "glottis", kind: {}),
         (name: "lips", kind: {{"flanagan_radiation": (area_cm2: 2.0)}})],
 connections: [["lungs.out", "glottis.in"], ["glottis.out", "lips.in"]],
 probes: [(name: "egg", node: "glottis", output: "egg")])"#,
        info.example
    );
    phonate_nodes::link();
    let g = phonate_core::Graph::from_str("example.ron", &text, &repo_root(), &phonate_core::LoadOptions::default()).expect("example loads");
    phonate_core::circuit::Circuit::build(&g).expect("example builds");
}

#[test]
fn when_vibration_slow_expect_flow_to_obey_orifice_law_at_minimum_area() {
    // At f = 2 Hz into a Flanagan load of 5 cm² (parallel R-L: at 2 Hz the
    // inductor shorts the load, p_out ~ ρ/(…)·dU/dt < 1 dyn/cm²), the glottis is
    // a slowly varying orifice: P_lung = Δp(U, A_min, A_min) + L_g(A_min) dU/dt.
    // Independently of the solver, U must then be the root of that equation (IF72
    // orifice with A1 = A2 = A_min, d1 = d2 = T/2, A_t = 2 cm²), with dU/dt
    // from central differences of the flow itself. What is left is the neglected
    // load pressure (< 1 dyn/cm², 1e-4 of P_lung) and the O(dt²) gap between
    // central differences and the solver's trapezoid rule on an inertive term of
    // ≤ 1% of P_lung; measured 3.6e-4 relative in U, so 1e-3 is the tolerance.
    use phonate_nodes::glottis::orifice::{orifice_terms, OrificeGeometry};
    let text = r#"#![enable(implicit_some)]
(solver: (sample_rate_hz: 8000.0, duration_s: 0.5),
 nodes: [(name: "lungs", kind: {"pressure_source": (pressure_cmh2o: 8.0, onset_s: 0.01)}),
         (name: "glottis", kind: {"ribbon_glottis": (f0_hz: 2.0, xi_m_cm: 0.1, qa: 0.0, qs: 0.5, phi_v_rad: 1.5708, phi_h_rad: 0.5236,
                                                     length_cm: 1.4, thickness_cm: 0.3, tract_area_cm2: 2.0)}),
         (name: "lips", kind: {"flanagan_radiation": (area_cm2: 5.0)})],
 connections: [["lungs.out", "glottis.in"], ["glottis.out", "lips.in"]],
 probes: [(name: "flow", node: "glottis", output: "flow"), (name: "a", node: "glottis", output: "min_area")])"#;
    phonate_nodes::link();
    let g = phonate_core::Graph::from_str("quasi_steady.ron", text, &repo_root(), &phonate_core::LoadOptions::default()).unwrap();
    let k = g.constants.clone();
    let r = phonate_cli::commands::run::simulate(&g, false).unwrap_or_else(|e| panic!("{}", e.message()));
    let (u, a) = (r.probe("flow").unwrap(), r.probe("a").unwrap());
    let geom = OrificeGeometry { length_cm: 1.4, d1_cm: 0.15, d2_cm: 0.15, tract_area_cm2: 2.0, rho_g_cm3: k.rho_g_cm3, mu_poise: k.mu_poise };
    let p_lung = 8.0 * phonate_core::constants::DYN_CM2_PER_CMH2O;
    let (mut worst, mut checked) = (0.0f64, 0);
    for i in (0.05 * 8000.0) as usize..u.len() - 1 {
        if a[i] < 0.03 {
            continue;
        }
        let du_dt = (u[i + 1] - u[i - 1]) * 8000.0 / 2.0;
        let target = p_lung - orifice_terms(&geom, 0.0, a[i], a[i]).inertance * du_dt;
        // Bisection on the monotone Δp(U): 60 halvings of [0, 2000] reach 1e-15 relative.
        let (mut lo, mut hi) = (0.0, 2000.0);
        for _ in 0..60 {
            let mid = 0.5 * (lo + hi);
            if orifice_terms(&geom, mid, a[i], a[i]).dp < target { lo = mid } else { hi = mid }
        }
        worst = worst.max((u[i] / lo - 1.0).abs());
        checked += 1;
    }
    println!("orifice law at the minimum area: {checked} samples, worst relative flow error {worst:.2e}");
    assert!(checked > 500 && worst < 1e-3, "{checked} samples, worst {worst}");
}

/// Titze (1984) with Qa = Qs = 0 (graphs/ribbon_titze_a.ron): ξ = ξm sin(πy/L)
/// sin(θ − 2πQp z/T), θ = 2πft, so both the projected and the minimum area
/// are (4ξmL/π)·max(0, min(sin θ, sin(θ − 2πQp))) (the minimum of a sine over
/// a phase interval shorter than π lies at an end): open while θ ∈ (2πQp, π),
/// an open quotient of 1/2 − Qp, and a peak of (4ξmL/π)cos(πQp) at
/// θ = π/2 + πQp. Evaluated here, independently of the glottogram code.
#[test]
fn when_titze_1984_rectangular_glottis_runs_expect_open_quotient_half_minus_qp_and_closed_form_peak() {
    let graph = repo_root().join("graphs/ribbon_titze_a.ron");
    let out = scratch("ribbon-titze_a");
    let (code, _, err) = cli(&["run", graph.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    let s = signals(&out);
    let (xi_m, l, qp, fs) = (0.12, 1.4, 0.2, 44100.0);
    let peak = 4.0 * xi_m * l / std::f64::consts::PI * (std::f64::consts::PI * qp).cos();
    for probe in ["min_area_cm2", "projected_area_cm2"] {
        // Whole cycles from 50 ms to the end (30 of them at 120 Hz, 367.5 samples each).
        let a = &column(&s, probe)[(0.05 * fs) as usize..(0.05 * fs + 30.0 * fs / 120.0) as usize];
        let oq = a.iter().filter(|&&v| v > 0.0).count() as f64 / a.len() as f64;
        let max = a.iter().cloned().fold(0.0, f64::max);
        println!("ribbon_titze_a {probe}: open quotient {oq:.4} (1/2 − Qp = {}), peak {max:.5} cm² (closed form {peak:.5})", 0.5 - qp);
        // Each opening and closing falls within a sample of the formula's:
        // ±2 samples a cycle of 367.5 is 0.005.
        assert!((oq - (0.5 - qp)).abs() < 0.005, "{probe}: OQ {oq}");
        // The peak is the kink of two sines, sampled every 1/367.5 cycle: the
        // largest sample is below it by at most sin(πQp)·(π/367.5)/cos(πQp)
        // = 0.6%; the sum over 40 ducts adds 0.03%. So 1%.
        assert!(max <= peak * 1.0005 && max > peak * 0.99, "{probe}: peak {max} against {peak}");
    }
    // The same glottis reached from ribbon_a by `--set`: setting the variant
    // removes the φ fields Titze's form refuses; the areas are those of the graph.
    let out2 = scratch("ribbon-titze_by_set");
    let ribbon_a = repo_root().join("graphs/ribbon_a.ron");
    let (code, _, err) = cli(&[
        "run", ribbon_a.to_str().unwrap(), "--out", out2.to_str().unwrap(),
        "--set", "glottis.variant=Titze1984(qb: 0.0, qp: 0.2)", "--set", "glottis.qs=0.0", "--set", "glottis.xi_m_cm=0.12",
    ]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(column(&signals(&out2), "min_area_cm2"), column(&s, "min_area_cm2"));
}
