//! Radiation loads against the exact baffled piston, their time-domain stamps
//! against their own analytic impedances, and `phonate compare` on the two /ɑ/
//! graphs (issue 5).

use std::f64::consts::PI;
use std::path::Path;

use phonate_tests::{cli, repo_root, scratch};

use phonate_core::ac::{self, AcPorts};
use phonate_core::circuit::Circuit;
use phonate_core::element::Complex;
use phonate_core::transient::Transient;
use phonate_core::{Graph, LoadOptions, NodeSpec, PhysicalConstants};
use phonate_nodes::radiation::flanagan::{flanagan_impedance, flanagan_values};
use phonate_nodes::radiation::piston::{baffled_piston_impedance, ka, low_frequency_piston_impedance, piston_radius_cm};
use phonate_nodes::radiation::stevens::{stevens_impedance, stevens_values, BERANEK_C1_COEFFICIENT, FITTED_C1_COEFFICIENT};
use phonate_nodes::radiation::{s_of_omega, s_trapezoidal};

fn sub(a: Complex, b: Complex) -> Complex {
    Complex { re: a.re - b.re, im: a.im - b.im }
}
fn abs(a: Complex) -> f64 {
    a.re.hypot(a.im)
}

/// A time-domain load by name, as an impedance function of s for mouth area A.
#[derive(Clone, Copy, Debug)]
enum Load {
    Flanagan,
    Stevens(f64),
}

impl Load {
    fn impedance(self, k: &PhysicalConstants, area_cm2: f64, s: Complex) -> Complex {
        match self {
            Load::Flanagan => {
                let (r, l) = flanagan_values(k, area_cm2);
                flanagan_impedance(r, l, s)
            }
            Load::Stevens(c1) => stevens_impedance(&stevens_values(k, area_cm2, c1), s),
        }
    }
    fn kind_ron(self, area_cm2: f64) -> String {
        match self {
            Load::Flanagan => format!(r#"{{"flanagan_radiation": (area_cm2: {area_cm2:?})}}"#),
            Load::Stevens(c1) => format!(r#"{{"stevens_radiation": (area_cm2: {area_cm2:?}, c1_coefficient: {c1:?})}}"#),
        }
    }
}

/// RMS over 1–5000 Hz (1 Hz steps) of |Z − Z_exact|/(ρc/A).
fn rms_deviation(k: &PhysicalConstants, area_cm2: f64, z: impl Fn(f64) -> Complex) -> f64 {
    let z0 = k.rho_c() / area_cm2;
    let n = 5000;
    let s: f64 = (1..=n).map(|i| i as f64).map(|f| (abs(sub(z(f), baffled_piston_impedance(k, area_cm2, f))) / z0).powi(2)).sum();
    (s / n as f64).sqrt()
}

#[test]
fn when_loads_at_ka_0_05_expect_the_piston_low_frequency_limit_within_2_percent() {
    let k = PhysicalConstants::default();
    for area in [1.0, 5.0] {
        let a = piston_radius_cm(area);
        let f = 0.05 * k.c_cm_s / (2.0 * PI * a);
        assert!((ka(&k, area, f) - 0.05).abs() < 1e-12);
        let z0 = k.rho_c() / area;
        // The limit R ≈ (ρc/A)(ka)²/2, X ≈ (ρc/A)·8ka/(3π).
        let lf = Complex { re: z0 * 0.05f64.powi(2) / 2.0, im: z0 * 8.0 * 0.05 / (3.0 * PI) };
        assert!((abs(sub(low_frequency_piston_impedance(&k, area, f), lf))) < 1e-12 * z0);
        let exact = baffled_piston_impedance(&k, area, f);
        let w = 2.0 * PI * f;
        for (name, z) in [
            ("exact", exact),
            ("flanagan", Load::Flanagan.impedance(&k, area, s_of_omega(w))),
            ("stevens", Load::Stevens(BERANEK_C1_COEFFICIENT).impedance(&k, area, s_of_omega(w))),
            ("stevens_fit", Load::Stevens(FITTED_C1_COEFFICIENT).impedance(&k, area, s_of_omega(w))),
        ] {
            let (er, ex) = (z.re / lf.re - 1.0, z.im / lf.im - 1.0);
            println!("A = {area} cm², ka = 0.05, {name}: R error {:+.4}%, X error {:+.4}%", 100.0 * er, 100.0 * ex);
            // 2%: the issue's criterion; the next terms of the piston series are
            // O((ka)²) ≈ 0.25% relative, the two-element fit's O(ωL/R)² ≈ 0.4%.
            assert!(er.abs() < 0.02 && ex.abs() < 0.02, "{name}: {er} {ex}");
        }
    }
}

#[test]
fn when_stevens_at_high_ka_expect_rho_c_over_a() {
    let k = PhysicalConstants::default();
    let area = 5.0;
    let a = piston_radius_cm(area);
    let z0 = k.rho_c() / area;
    let mut last = f64::INFINITY;
    for kav in [10.0, 100.0, 1000.0] {
        let w = kav * k.c_cm_s / a;
        let z = Load::Stevens(BERANEK_C1_COEFFICIENT).impedance(&k, area, s_of_omega(w));
        let dev = abs(sub(z, Complex { re: z0, im: 0.0 })) / z0;
        println!("stevens at ka = {kav}: |Z·A/(ρc) − 1| = {dev:.2e}");
        assert!(dev < last);
        last = dev;
    }
    // 3e-3: the leftover terms fall like 1/ka: 3π/(8ka) from M1 and π/(5.94ka) from C1.
    assert!(last < 3e-3, "{last}");
    // Flanagan's load tends to its R_r = 128/(9π²)·ρc/A ≈ 1.44ρc/A instead.
    let z = Load::Flanagan.impedance(&k, area, s_of_omega(1000.0 * k.c_cm_s / a));
    assert!((z.re / z0 - 128.0 / (9.0 * PI * PI)).abs() < 1e-2);
}

#[test]
fn when_loads_against_the_exact_piston_over_5_khz_expect_stevens_closer_than_flanagan() {
    let k = PhysicalConstants::default();
    for area in [1.0, 5.0] {
        let w = |f: f64| s_of_omega(2.0 * PI * f);
        let fl = rms_deviation(&k, area, |f| Load::Flanagan.impedance(&k, area, w(f)));
        let st = rms_deviation(&k, area, |f| Load::Stevens(BERANEK_C1_COEFFICIENT).impedance(&k, area, w(f)));
        let sf = rms_deviation(&k, area, |f| Load::Stevens(FITTED_C1_COEFFICIENT).impedance(&k, area, w(f)));
        let lf = rms_deviation(&k, area, |f| low_frequency_piston_impedance(&k, area, f));
        println!(
            "A = {area} cm² (ka at 5 kHz = {:.3}): RMS |Z − Z_piston|/(ρc/A) over 0–5 kHz: flanagan {fl:.5}, stevens (C1 = 5.94) {st:.5}, stevens (C1 = 3.27) {sf:.5}, low-frequency {lf:.5}",
            ka(&k, area, 5000.0)
        );
        // Physics: the four-element network has both asymptotes of the piston
        // (Flanagan's only the low-frequency one), so it is closer wherever ka
        // approaches 1; the fitted C1 was fitted to this curve, so it is closer
        // still; the low-frequency formula grows without bound, so it is worst.
        assert!(st < fl, "stevens {st} vs flanagan {fl}");
        assert!(sf < st, "fitted {sf} vs beranek {st}");
        assert!(fl < lf, "flanagan {fl} vs low-frequency {lf}");
    }
}

/// Runs `kind_ron` driven by a unit volume impulse through the transient solver
/// and returns the lip pressure samples.
fn impulse_response(kind_ron: &str, fs: f64, n: usize) -> Vec<f64> {
    let text = format!(
        r#"(
            solver: (sample_rate_hz: {fs:?}, duration_s: 0.1),
            nodes: [
                (name: "src", kind: {{"flow_source": (waveform: Impulse(volume_cm3: 1.0))}}),
                (name: "lips", kind: {kind_ron}),
            ],
            connections: [["src.out", "lips.in"]],
            probes: [(name: "p", node: "lips", output: "pressure")],
        )"#
    );
    phonate_nodes::link();
    let g = Graph::from_str("impulse.ron", &text, Path::new("."), &LoadOptions::default()).unwrap();
    let mut tr = Transient::new(Circuit::build(&g).unwrap()).unwrap();
    (0..n)
        .map(|_| {
            tr.step().unwrap();
            tr.probe_values()[0]
        })
        .collect()
}

#[test]
fn when_load_stamps_driven_by_an_impulse_expect_their_bilinear_warped_impedance() {
    let k = PhysicalConstants::default();
    let fs = 44100.0;
    let dt = 1.0 / fs;
    let n = 8192;
    for load in [Load::Flanagan, Load::Stevens(BERANEK_C1_COEFFICIENT)] {
        for area in [1.0, 5.0] {
            let p = impulse_response(&load.kind_ron(area), fs, n);
            // The source injects U = V/dt in the first step, so Σ p[n] e^{−jωn·dt}
            // = (V/dt)·Z(s) with s the trapezoidal rule's s = j(2/dt)tan(ω·dt/2).
            let spectrum = phonate_analysis::spectrum::fft(&p, n);
            let z0 = k.rho_c() / area;
            let (mut worst_warped, mut worst_unwarped_5k) = (0.0f64, 0.0f64);
            for (bin, x) in spectrum.iter().enumerate().take(n / 2).skip(1) {
                let w = 2.0 * PI * bin as f64 / (n as f64 * dt);
                let est = Complex { re: x.re * dt, im: x.im * dt };
                let warped = load.impedance(&k, area, s_trapezoidal(w, dt));
                worst_warped = worst_warped.max(abs(sub(est, warped)) / z0);
                if w <= 2.0 * PI * 5000.0 {
                    let plain = load.impedance(&k, area, s_of_omega(w));
                    worst_unwarped_5k = worst_unwarped_5k.max(abs(sub(est, plain)) / abs(plain));
                }
            }
            println!(
                "{load:?}, A = {area} cm²: max |Z_fft − Z(s_trap)|/(ρc/A) over 0–22 kHz = {worst_warped:.2e}; max relative deviation from Z(jω) below 5 kHz = {worst_unwarped_5k:.2e}"
            );
            // 1e-9 of ρc/A: the discrete system is exactly Z at the warped s, so
            // what is left is rounding in the sparse solves (≈ 1e-14) plus the
            // truncation of the impulse response after 8192 samples (its slowest
            // pole is at |z| < 0.7, so it has decayed below 1e-300).
            assert!(worst_warped < 1e-9, "{load:?} A = {area}: {worst_warped}");
            // Without the warp the discrepancy is the trapezoidal frequency
            // warping, tan(ω·dt/2) vs ω·dt/2: 4.4% at 5 kHz and 44.1 kHz.
            assert!(worst_unwarped_5k < 0.05, "{load:?} A = {area}: {worst_unwarped_5k}");
        }
    }
}

/// Z(f) of a load through the AC solver: unit flow in, `lips.pressure` out.
fn ac_impedance(kind_ron: &str, f: &[f64]) -> Vec<Complex> {
    let text = format!(
        r#"(
            nodes: [
                (name: "src", kind: {{"flow_source": (waveform: Impulse(volume_cm3: 1.0))}}),
                (name: "lips", kind: {kind_ron}),
            ],
            connections: [["src.out", "lips.in"]],
        )"#
    );
    phonate_nodes::link();
    let g = Graph::from_str("ac.ron", &text, Path::new("."), &LoadOptions::default()).unwrap();
    let c = Circuit::build(&g).unwrap();
    let ports = AcPorts { input_element: c.element_index("src").unwrap(), output_element: c.element_index("lips").unwrap(), output: 2 };
    ac::transfer(&c, &ports, f).unwrap()
}

#[test]
fn when_loads_in_ac_analysis_expect_their_analytic_impedance() {
    let k = PhysicalConstants::default();
    let f: Vec<f64> = (1..=100).map(|i| i as f64 * 100.0).collect();
    let area = 5.0;
    let z0 = k.rho_c() / area;
    type Case<'a> = (String, Box<dyn Fn(f64) -> Complex + 'a>);
    let cases: Vec<Case> = vec![
        (Load::Flanagan.kind_ron(area), Box::new(|f| Load::Flanagan.impedance(&k, area, s_of_omega(2.0 * PI * f)))),
        (Load::Stevens(3.27).kind_ron(area), Box::new(|f| Load::Stevens(3.27).impedance(&k, area, s_of_omega(2.0 * PI * f)))),
        (r#"{"piston_radiation": (area_cm2: 5.0)}"#.to_string(), Box::new(|f| baffled_piston_impedance(&k, area, f))),
    ];
    for (ron, z) in cases {
        let got = ac_impedance(&ron, &f);
        for (fi, g) in f.iter().zip(&got) {
            // 1e-12 of ρc/A: one complex LU solve of a 2–4 unknown system.
            assert!(abs(sub(*g, z(*fi))) < 1e-12 * z0, "{ron} at {fi} Hz: {g:?} vs {:?}", z(*fi));
        }
    }
}

#[test]
fn when_piston_load_runs_in_the_time_domain_expect_a_clear_refusal() {
    let text = r#"(
        nodes: [
            (name: "src", kind: {"flow_source": (waveform: Impulse(volume_cm3: 1.0))}),
            (name: "lips", kind: {"piston_radiation": (area_cm2: 5.0)}),
        ],
        connections: [["src.out", "lips.in"]],
    )"#;
    phonate_nodes::link();
    let g = Graph::from_str("t.ron", text, Path::new("."), &LoadOptions::default()).unwrap();
    let err = Transient::new(Circuit::build(&g).unwrap()).err().expect("refused").to_string();
    assert!(err.contains("lips") && err.contains("AC-only"), "{err}");
}

#[test]
fn when_radiation_examples_parse_expect_their_kinds_and_field_errors_named() {
    phonate_nodes::link();
    for kind in ["flanagan_radiation", "stevens_radiation", "piston_radiation"] {
        let info = phonate_core::params::lookup(kind).unwrap();
        let opts = ron::Options::default().with_default_extension(ron::extensions::Extensions::IMPLICIT_SOME);
        let s: Box<dyn NodeSpec> = opts.from_str(info.example).unwrap();
        assert_eq!(s.info().kind, kind);
        // The shared fields, so a graph can swap the kind tag.
        assert!(info.params.iter().any(|p| p.name == "area_cm2") && info.params.iter().any(|p| p.name == "mic_distance_cm"));
    }
    // Bad values are reported, never clamped.
    let text = r#"(
        nodes: [
            (name: "src", kind: {"flow_source": (waveform: Impulse(volume_cm3: 1.0))}),
            (name: "lips", kind: {"stevens_radiation": (area_cm2: -1.0, c1_coefficient: 0.0)}),
        ],
        connections: [["src.out", "lips.in"]],
    )"#;
    let e = Graph::from_str("t.ron", text, Path::new("."), &LoadOptions::default()).unwrap_err().to_string();
    assert!(e.contains("area_cm2") && e.contains("c1_coefficient"), "{e}");
}

#[test]
fn when_comparing_the_two_vowel_a_graphs_expect_bandwidths_differ_and_formants_within_5_percent() {
    let r = repo_root();
    let (fl, st) = (r.join("graphs/vowel_a_flanagan.ron"), r.join("graphs/vowel_a_stevens.ron"));
    // The two graphs are identical but for the radiation node.
    let (tf, ts) = (std::fs::read_to_string(&fl).unwrap(), std::fs::read_to_string(&st).unwrap());
    let body = |t: &str| t.lines().filter(|l| !l.starts_with("//")).collect::<Vec<_>>().join("\n");
    assert_eq!(body(&tf).replace("flanagan_radiation", "stevens_radiation"), body(&ts));
    let dir = scratch("radiation-compare");
    let (code, out, err) = cli(&["compare", fl.to_str().unwrap(), st.to_str().unwrap(), "--out", dir.to_str().unwrap()]);
    assert_eq!(code, 0, "{out}{err}");
    print!("{out}");
    let png = std::fs::read(dir.join("compare.png")).unwrap();
    assert_eq!(&png[..4], &[0x89, b'P', b'N', b'G']);
    let j: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(dir.join("compare.json")).unwrap()).unwrap();
    let g = j["graphs"].as_array().unwrap();
    assert_eq!(g.len(), 2);
    let diffs = g[1]["differences_from_first"].as_array().unwrap();
    let mut max_bw_change = 0.0f64;
    for d in diffs.iter().take(3) {
        let (fr, bw) = (d["f_relative"].as_f64().unwrap(), d["bandwidth_hz"].as_f64().unwrap());
        println!("{}: Δf = {:+.2} Hz ({:+.4}%), Δbandwidth = {:+.2} Hz", d["resonance"].as_str().unwrap(), d["f_hz"].as_f64().unwrap(), 100.0 * fr, bw);
        // 5%: the issue's bound; the loads differ only in their radiation
        // resistance above ka ≈ 0.5, which moves formants far less than it damps them.
        assert!(fr.abs() < 0.05, "{d}");
        max_bw_change = max_bw_change.max(bw.abs());
    }
    // Different loads give different bandwidths: the radiation resistance is the
    // main loss of F3 and above. 1 Hz is well above the resonance picker's
    // parabolic-interpolation noise on a 1 Hz grid (≈ 0.01 Hz).
    assert!(max_bw_change > 1.0, "bandwidths F1–F3 differ by at most {max_bw_change} Hz");
    // Each radiation load's deviation from the exact piston, ordered as in the physics test.
    let loads = j["radiation_loads"].as_array().unwrap();
    let dev = |i: usize| loads[i]["rms_deviation_from_baffled_piston"].as_f64().unwrap();
    assert_eq!(loads[0]["kind"], "flanagan_radiation");
    assert_eq!(loads[1]["kind"], "stevens_radiation");
    assert!(dev(1) < dev(0));
}

#[test]
fn when_swapping_the_lips_kind_expect_one_entry_per_kind_and_the_piston_deviation_zero() {
    let r = repo_root();
    let dir = scratch("radiation-swap");
    let g = r.join("graphs/vowel_a_tract.ron");
    let (code, out, err) = cli(&[
        "compare",
        g.to_str().unwrap(),
        "--swap",
        "lips=flanagan_radiation,stevens_radiation,piston_radiation",
        "--transient-s",
        "0.05",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{out}{err}");
    let j: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(dir.join("compare.json")).unwrap()).unwrap();
    let g = j["graphs"].as_array().unwrap();
    assert_eq!(g.len(), 3);
    assert_eq!(g[2]["swap"]["kind"], "piston_radiation");
    // The AC-only load cannot run the transient; the others do.
    assert!(g[2]["transient"].as_str().unwrap().contains("AC-only"));
    assert_eq!(g[0]["transient"]["probe"], "speech");
    // The exact load against itself: zero up to rounding (1e-12 of ρc/A).
    let d = g[2]["radiation_loads"][0]["rms_deviation_from_baffled_piston"].as_f64().unwrap();
    assert!(d < 1e-12, "{d}");
    // The swapped Flanagan run is the vowel_a_flanagan graph: the same formants
    // as that graph's own `compare` entry (same grid, so to rounding).
    let f1 = g[0]["resonances"][0]["f_hz"].as_f64().unwrap();
    let own = scratch("radiation-swap-own");
    let (code, out, err) = cli(&["compare", r.join("graphs/vowel_a_flanagan.ron").to_str().unwrap(), "--transient-s", "0.05", "--out", own.to_str().unwrap()]);
    assert_eq!(code, 0, "{out}{err}");
    let j_own: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(own.join("compare.json")).unwrap()).unwrap();
    let f1_own = j_own["graphs"][0]["resonances"][0]["f_hz"].as_f64().unwrap();
    assert!((f1 - f1_own).abs() < 1e-9 * f1_own, "{f1} vs {f1_own}");
}

#[test]
fn when_swap_names_an_unknown_kind_or_node_expect_exit_2_and_a_clear_message() {
    let r = repo_root();
    let g = r.join("graphs/vowel_a_tract.ron");
    let dir = scratch("radiation-bad");
    let (code, _, err) = cli(&["compare", g.to_str().unwrap(), "--swap", "lips=flanagan_radiation,bogus_radiation", "--out", dir.to_str().unwrap()]);
    assert_eq!(code, 2);
    assert!(err.contains("unknown node kind `bogus_radiation`") && err.contains("stevens_radiation"), "{err}");
    let (code, _, err) = cli(&["compare", g.to_str().unwrap(), "--swap", "mouth=stevens_radiation", "--out", dir.to_str().unwrap()]);
    assert_eq!(code, 2);
    assert!(err.contains("no node `mouth`; nodes: glottis, tract, lips"), "{err}");
    let (code, _, err) = cli(&["compare", g.to_str().unwrap(), "--swap", "lips", "--out", dir.to_str().unwrap()]);
    assert_eq!(code, 2);
    assert!(err.contains("expected NODE=KIND"), "{err}");
    // A swap whose fields do not fit the new kind is reported by the loader.
    let (code, _, err) = cli(&["compare", g.to_str().unwrap(), "--swap", "tract=stevens_radiation", "--out", dir.to_str().unwrap()]);
    assert_eq!(code, 2);
    assert!(err.contains("areas_file"), "{err}");
}

#[test]
fn when_vowel_a_graphs_run_in_the_time_domain_expect_speech() {
    // Each graph is runnable: a short transient of both, with finite, non-silent speech.
    for name in ["vowel_a_flanagan", "vowel_a_stevens"] {
        let dir = scratch(&format!("radiation-{name}"));
        let g = repo_root().join(format!("graphs/{name}.ron"));
        let (code, out, err) = cli(&["run", g.to_str().unwrap(), "--duration-s", "0.05", "--out", dir.to_str().unwrap()]);
        assert_eq!(code, 0, "{out}{err}");
        let s: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
        let rms = s["probes"]["speech"]["rms"].as_f64().unwrap();
        // Speech at 25 cm from a 500 cm³/s source is of order 1–10 dyn/cm²; 0.1 rules out silence.
        assert!(rms.is_finite() && rms > 0.1, "{name}: {rms}");
    }
}
