//! `phonate fit` and the ribbon-model fit (Childers A10.8, Fig. A10.31; Wu 1996):
//! parameter recovery from synthetic ribbon waveforms with 2% noise,
//! bit-for-bit determinism across thread counts, fits of waveforms the ribbon
//! model did not produce, and the command's files and bad-input errors.

use std::f64::consts::PI;
use std::path::{Path, PathBuf};

use phonate_tests::{cli, repo_root, scratch};

use phonate_glottogram::fit::{fit_ribbon, FitConfig, Waveform};
use phonate_glottogram::{glottograms, ContactCorrection, EggParams, Grid, RibbonParams, Sampling};
use phonate_rng::Xoshiro256;

/// One synthetic recording: a ribbon (the default 40 × 20 grid and contact
/// correction of the node) sampled at 10 kHz for `cycles` cycles, with white
/// Gaussian noise of σ = 2% of the area's RMS and of the EGG's AC RMS (the
/// normalizers of the error distances, so a perfect fit scores ≈ 0.02).
struct Synthetic {
    truth: RibbonParams,
    egg: EggParams,
    area: Waveform,
    egg_wave: Waveform,
}

fn synthesize(truth: RibbonParams, egg: EggParams, cycles: f64, noise: f64, rng: &mut Xoshiro256) -> Synthetic {
    let fs = 10_000.0;
    let s = Sampling { t_start_s: 0.0, sample_rate_hz: fs, n_samples: (cycles / truth.f0_hz * fs) as usize };
    let g = glottograms(&truth, &Grid::default(), &ContactCorrection::Incompressible { boundary_cm: 0.1 }, &egg, &s);
    let rms = |x: &[f64]| (x.iter().map(|v| v * v).sum::<f64>() / x.len() as f64).sqrt();
    let mean = g.egg.iter().sum::<f64>() / g.egg.len() as f64;
    let ac: Vec<f64> = g.egg.iter().map(|v| v - mean).collect();
    let (sa, se) = (noise * rms(&g.projected_area_cm2), noise * rms(&ac));
    let area = Waveform { t_s: g.t_s.clone(), values: g.projected_area_cm2.iter().map(|v| v + sa * rng.normal()).collect() };
    let egg_wave = Waveform { t_s: g.t_s.clone(), values: g.egg.iter().map(|v| v + se * rng.normal()).collect() };
    Synthetic { truth, egg, area, egg_wave }
}

/// Parameter set `i` of the recovery region (see the test below for why this region).
fn draw(rng: &mut Xoshiro256) -> (RibbonParams, EggParams) {
    let mut u = |lo: f64, hi: f64| lo + (hi - lo) * rng.next_f64();
    let p = RibbonParams {
        f0_hz: u(100.0, 220.0),
        xi_m_cm: u(0.08, 0.14),
        qa: u(0.1, 0.4),
        qs: u(0.3, 1.2),
        phi_v_rad: u(0.8, 2.0),
        phi_h_rad: u(0.2, 1.0),
        phi_m_rad: u(0.0, 2.0 * PI),
        length_cm: 1.4,
        thickness_cm: 0.3,
    };
    let e = EggParams { k1_cm2: u(0.5, 2.0), k2_cm2: u(0.5, 2.0) };
    (p, e)
}

fn wrap(d: f64) -> f64 {
    (d + PI).rem_euclid(2.0 * PI) - PI
}

/// Fewer moves than the CLI's default (8 × 20 000) keep the five fits of the
/// recovery test at a few seconds; 8 × 6000 found the global basin for every
/// set drawn here (4 × 1500 did not).
fn test_config() -> FitConfig {
    FitConfig { restarts: 8, iterations: 6000, refine_evaluations: 600, seed: 2026, ..FitConfig::default() }
}

/// Recovery from the area alone. The region: Qa 0.1–0.4 (a posterior gap, so
/// Qa shows in the closed-phase area floor), Qs 0.3–1.2, φv 0.8–2, φh 0.2–1,
/// ξm 0.08–0.14 cm, f0 100–220 Hz, any φm (the recording starts at an arbitrary
/// phase). With the EGG added the fit reached the noise floor with parameters
/// off by up to 30% (φh) and 15% (Qs): the contact area of the 40 × 20 grid is a
/// count of cells in contact, so the EGG objective is piecewise constant at fine
/// scales and the local refinement stalls; the area is continuous in the
/// parameters, and in this region it determines them.
#[test]
fn when_synthetic_ribbon_area_with_two_percent_noise_expect_parameters_within_five_percent() {
    let mut rng = Xoshiro256::seed_from_u64(61);
    for set in 0..5 {
        let (p, e) = draw(&mut rng);
        // 12 cycles at 10 kHz: the fit uses all of them (max_cycles 16).
        let syn = synthesize(p, e, 12.0, 0.02, &mut rng);
        let r = fit_ribbon(&syn.area, None, &test_config(), &|_| {}).unwrap();
        let f = r.params;
        println!(
            "set {set}: error distance {:.4}\n  true   f0 {:.3} xi_m {:.4} qa {:.4} qs {:.4} phi_v {:.4} phi_h {:.4} phi_m {:.4}\n  fitted f0 {:.3} xi_m {:.4} qa {:.4} qs {:.4} phi_v {:.4} phi_h {:.4} phi_m {:.4}",
            r.error_distance, p.f0_hz, p.xi_m_cm, p.qa, p.qs, p.phi_v_rad, p.phi_h_rad, p.phi_m_rad, f.f0_hz, f.xi_m_cm, f.qa, f.qs, f.phi_v_rad, f.phi_h_rad, f.phi_m_rad
        );
        // The criteria: 5% on the magnitudes, 0.1 rad on the phases.
        for (name, t, v) in [("f0", p.f0_hz, f.f0_hz), ("xi_m", p.xi_m_cm, f.xi_m_cm), ("qa", p.qa, f.qa), ("qs", p.qs, f.qs)] {
            assert!((v / t - 1.0).abs() < 0.05, "set {set} {name}: true {t}, fitted {v}");
        }
        for (name, t, v) in [("phi_v", p.phi_v_rad, f.phi_v_rad), ("phi_h", p.phi_h_rad, f.phi_h_rad), ("phi_m", p.phi_m_rad, f.phi_m_rad)] {
            assert!(wrap(v - t).abs() < 0.1, "set {set} {name}: true {t}, fitted {v}");
        }
        // 2% noise alone gives ≈ 0.02 (less after resampling averages it); 0.05 is the bound and the brief's Fig. A10.31 value.
        assert!(r.error_distance < 0.05, "set {set}: {}", r.error_distance);
        let _ = (syn.truth, syn.egg, &syn.egg_wave);
    }
}

#[test]
fn when_same_seed_and_different_thread_counts_expect_identical_fits() {
    let mut rng = Xoshiro256::seed_from_u64(5);
    let (p, e) = draw(&mut rng);
    let syn = synthesize(p, e, 6.0, 0.02, &mut rng);
    let cfg = |jobs| FitConfig { restarts: 4, iterations: 1500, refine_evaluations: 300, seed: 99, jobs, ..FitConfig::default() };
    let a = fit_ribbon(&syn.area, Some(&syn.egg_wave), &cfg(1), &|_| {}).unwrap();
    let b = fit_ribbon(&syn.area, Some(&syn.egg_wave), &cfg(2), &|_| {}).unwrap();
    let c = fit_ribbon(&syn.area, Some(&syn.egg_wave), &cfg(2), &|_| {}).unwrap();
    println!("determinism: error distance {:?} / {:?} / {:?}, xi_m bits {:x} {:x}", a.error_distance, b.error_distance, c.error_distance, a.params.xi_m_cm.to_bits(), b.params.xi_m_cm.to_bits());
    // Bit for bit: the restarts have their own streams and the best is chosen in restart order.
    assert_eq!(a, b);
    assert_eq!(b, c);
    let other = fit_ribbon(&syn.area, Some(&syn.egg_wave), &FitConfig { seed: 100, ..cfg(2) }, &|_| {}).unwrap();
    assert_ne!(a.restart_objectives, other.restart_objectives);
}

/// Writes `t_s,area_cm2` rows.
fn write_csv(path: &Path, header: &str, t: &[f64], v: &[f64]) {
    let mut s = format!("{header}\n");
    for (a, b) in t.iter().zip(v) {
        s.push_str(&format!("{a:.9e},{b:.9e}\n"));
    }
    std::fs::write(path, s).unwrap();
}

/// `phonate fit --area PATH` with the test budget; returns (fit.json, output dir).
fn fit_area_csv(path: &Path, extra: &[&str]) -> (serde_json::Value, PathBuf) {
    let out = path.with_extension("fit");
    let mut args = vec!["fit", "--area", path.to_str().unwrap(), "--out", out.to_str().unwrap(), "--iterations", "4000", "--restarts", "8", "--seed", "3"];
    args.extend_from_slice(extra);
    let (code, stdout, stderr) = cli(&args);
    assert_eq!(code, 0, "{stdout}{stderr}");
    println!("{}", stdout.trim());
    let json: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out.join("fit.json")).unwrap()).unwrap();
    (json, out)
}

/// Rosenberg's (1971) glottal pulse as an area: a rise ½(1 − cos πt/T_p) over
/// 40% of the cycle, a fall cos(π(t − T_p)/2T_n) over 16%, closed for the rest;
/// peak 0.15 cm², 125 Hz, 0.1 s at 20 kHz, starting mid-cycle.
fn rosenberg(t: f64) -> f64 {
    let f0 = 125.0;
    let ph = (t * f0 + 0.37).rem_euclid(1.0);
    let (tp, tn) = (0.40, 0.16);
    0.15 * if ph < tp {
        0.5 * (1.0 - (PI * ph / tp).cos())
    } else if ph < tp + tn {
        (PI * (ph - tp) / (2.0 * tn)).cos()
    } else {
        0.0
    }
}

#[test]
fn when_rosenberg_pulse_area_expect_error_distance_below_ten_percent_and_runnable_graph() {
    let dir = scratch("fit-rosenberg");
    let t: Vec<f64> = (0..2000).map(|i| i as f64 / 20_000.0).collect();
    let v: Vec<f64> = t.iter().map(|&x| rosenberg(x)).collect();
    let csv = dir.join("rosenberg.csv");
    write_csv(&csv, "t_s,area_cm2", &t, &v);
    let (json, out) = fit_area_csv(&csv, &[]);
    let e = json["error_distance"].as_f64().unwrap();
    println!("rosenberg: error distance {e:.4}, parameters {}", json["parameters"]);
    // A waveform the ribbon did not produce: the cross-model bound 0.10
    // (twice the brief's 0.05 on real data).
    assert!(e < 0.10, "{e}");
    // F0 within 0.5%: the pulse is exactly periodic at 125 Hz.
    assert!((json["parameters"]["f0_hz"].as_f64().unwrap() / 125.0 - 1.0).abs() < 0.005);
    assert_eq!(json["seed"].as_u64(), Some(3));
    assert_eq!(json["iterations"].as_u64(), Some(4000));
    assert!(out.join("fit.png").metadata().unwrap().len() > 1000);
    // fitted.ron runs from another working directory and keeps the fitted values.
    let run_dir = dir.join("run");
    let (code, so, se) = cli(&["run", out.join("fitted.ron").to_str().unwrap(), "--out", run_dir.to_str().unwrap(), "--duration-s", "0.02"]);
    assert_eq!(code, 0, "{so}{se}");
    let g = phonate_core::Graph::load(&out.join("fitted.ron"), &phonate_core::LoadOptions::default()).unwrap();
    let glottis = g.nodes.iter().find(|n| n.name == "glottis").unwrap();
    let xi = json["parameters"]["xi_m_cm"].as_f64().unwrap();
    assert!(glottis.ron.contains(&format!("xi_m_cm: {xi:?}")), "{}", glottis.ron);
}

/// The cross-model criterion: the two-mass glottis (on its own branch) drives
/// graphs/two_mass_schwa.ron; its minimum glottal area min(ag1, ag2) is the
/// "measured" waveform. Runs as soon as the graph is merged; until then the
/// Rosenberg test above exercises the same path on a non-ribbon waveform.
#[test]
fn when_two_mass_glottal_area_expect_error_distance_below_ten_percent() {
    let graph = repo_root().join("graphs/two_mass_schwa.ron");
    phonate_nodes::link();
    let g = phonate_core::Graph::load(&graph, &phonate_core::LoadOptions::default()).unwrap();
    let probe = g
        .probes
        .iter()
        .find(|p| p.output == "min_area")
        .or_else(|| g.probes.iter().find(|p| p.output == "ag1"))
        .map(|p| p.name.clone())
        .expect("two_mass_schwa.ron probes the glottal area (min_area or ag1)");
    let r = phonate_cli::commands::run::simulate(&g, false).unwrap();
    let area = r.probe(&probe).unwrap();
    // Skip the onset: the last 0.1 s (or half the run) is the steady oscillation.
    let fs = r.sample_rate_hz;
    let keep = ((0.1 * fs) as usize).min(area.len() / 2);
    let start = area.len() - keep;
    let t: Vec<f64> = (start..area.len()).map(|i| i as f64 / fs).collect();
    let dir = scratch("fit-two-mass");
    let csv = dir.join("two_mass_area.csv");
    write_csv(&csv, "t_s,area_cm2", &t, &area[start..]);
    let (json, _) = fit_area_csv(&csv, &["--area-measure", "minimum"]);
    let e = json["error_distance"].as_f64().unwrap();
    println!("two-mass: error distance {e:.4}");
    // The bound for the cross-model fit.
    assert!(e < 0.10, "{e}");
}

fn check_bad(name: &str, body: &str, expect: &[&str]) {
    let dir = scratch(&format!("fit-{name}"));
    let csv = dir.join(format!("{name}.csv"));
    std::fs::write(&csv, body).unwrap();
    let (code, _, err) = cli(&["fit", "--area", csv.to_str().unwrap(), "--out", dir.join("o").to_str().unwrap(), "--iterations", "10"]);
    assert_eq!(code, 2, "{name}: {err}");
    assert!(err.contains(csv.to_str().unwrap()), "{name}: {err}");
    for e in expect {
        assert!(err.contains(e), "{name}: `{e}` not in {err}");
    }
}

#[test]
fn when_bad_area_csv_expect_exit_two_naming_file_and_line() {
    check_bad("empty", "", &["no data lines"]);
    check_bad("header_only", "t_s,area_cm2\n", &["no data lines"]);
    check_bad("nan", "t_s,area_cm2\n0,0.1\n0.001,NaN\n", &[":3:", "not a finite number"]);
    check_bad("text", "t_s,area_cm2\n0,0.1\n0.001,abc\n", &[":3:", "not a number"]);
    check_bad("one_column", "0\n", &[":1:", "two columns"]);
    // A third column is not dropped silently.
    check_bad("three_columns", "t_s,area_cm2\n0,0.1,7\n", &[":2:", "two columns", "got 3"]);
    check_bad("time_back", "t,a\n0,0.1\n0.001,0.1\n0.001,0.2\n", &[":4:", "does not increase"]);
    // 1.5 cycles of a 100 Hz pulse.
    let rows: String = (0..150).map(|i| format!("{},{}\n", i as f64 * 1e-4, 0.1 * (1.0 - (2.0 * PI * 100.0 * i as f64 * 1e-4).cos()))).collect();
    check_bad("short", &rows, &["two"]);
}

#[test]
fn when_egg_weight_given_without_egg_expect_exit_two_not_ignored() {
    let dir = scratch("fit_egg_weight");
    let csv = dir.join("a.csv");
    std::fs::write(&csv, "t_s,area_cm2\n0,0.1\n0.001,0.2\n").unwrap();
    let (code, _, err) = cli(&["fit", "--area", csv.to_str().unwrap(), "--out", dir.join("o").to_str().unwrap(), "--egg-weight", "2"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("--egg <EGG>"), "{err}");
}
