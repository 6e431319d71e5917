//! Self-oscillating glottis (issue 3): the two-mass and one-mass nodes against
//! the published behaviour of Ishizaka & Flanagan (1972) ("IF72", BSTJ 51:1233;
//! REFERENCE §2.10), the example graphs, robustness over the parameter ranges,
//! and `phonate sweep`.
//!
//! Readings of IF72's figures get ±15% (the brief's rule for values read off
//! published plots); each assertion says where its bounds come from.

use std::path::PathBuf;

use phonate_cli::commands::run;
use serde_json::Value;

fn graph_path(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../graphs").join(name)
}

fn load(name: &str, sets: &[(&str, &str)], duration_s: Option<f64>, sample_rate_hz: Option<f64>) -> phonate_core::Graph {
    phonate_nodes::link();
    let opts = phonate_core::LoadOptions { sets: sets.iter().map(|(k, v)| (k.to_string(), v.to_string())).collect(), sample_rate_hz, duration_s, ..Default::default() };
    phonate_core::Graph::load(&graph_path(name), &opts).unwrap_or_else(|e| panic!("{name}: {e}"))
}

/// The `voice` object of summary.json for a run of `name` with `sets`.
fn voice_with(name: &str, sets: &[(&str, &str)], duration_s: Option<f64>, sample_rate_hz: Option<f64>) -> Value {
    let g = load(name, sets, duration_s, sample_rate_hz);
    let r = run::simulate(&g, false).unwrap_or_else(|e| panic!("{name} {sets:?}: {}", e.message()));
    let v = run::voice_summary(&g, &r).expect("graph has a glottis flow probe");
    eprintln!("{name} {sets:?}: {v}");
    v
}

fn voice(name: &str, sets: &[(&str, &str)]) -> Value {
    voice_with(name, sets, None, None)
}

fn num(v: &Value, key: &str) -> f64 {
    v[key].as_f64().unwrap_or_else(|| panic!("{key} is {:?} in {v}", v[key]))
}

#[test]
fn when_schwa_ps8_q1_expect_if72_f0_duty_ratio_phase_lag_and_peak_flow() {
    let v = voice("two_mass_schwa.ron", &[]);
    // Bounds from the issue: F0 120–190 Hz (IF72 figure readings 125–150 Hz at
    // P_s 2–8 cm H2O, and the reference re-implementation's 163 Hz, REFERENCE §9);
    // duty ratio 0.5–0.7 (IF72 ≈ 0.6 ± 15%); phase lag 40–70° (IF72 ≈ 55°, p.1251);
    // peak U_g 300–900 cm³/s (IF72 Fig. 7 plots U_g on 0–1000 cm³/s).
    let f0 = num(&v, "f0_hz");
    assert!((120.0..=190.0).contains(&f0), "F0 {f0}");
    let oq = num(&v, "open_quotient");
    assert!((0.5..=0.7).contains(&oq), "open quotient {oq}");
    let lag = num(&v, "phase_lag_deg");
    assert!((40.0..=70.0).contains(&lag), "phase lag {lag}");
    let peak = num(&v, "peak_flow_cm3_s");
    assert!((300.0..=900.0).contains(&peak), "peak flow {peak}");
    // A glottal pulse skewed to the right closes faster than it opens (IF72 Fig. 7).
    assert!(num(&v, "max_flow_declination") > 0.0);
}

#[test]
fn when_tension_q_rises_from_0_75_to_1_5_expect_f0_rising_monotonically_by_1_4_to_2() {
    let qs = ["0.75", "1.0", "1.25", "1.5"];
    let f0: Vec<f64> = qs.iter().map(|q| num(&voice("two_mass_schwa.ron", &[("glottis.tension_q", q)]), "f0_hz")).collect();
    eprintln!("F0 vs Q {qs:?}: {f0:?}");
    assert!(f0.windows(2).all(|w| w[1] > w[0]), "not monotonic: {f0:?}");
    // IF72 Fig. 15: ≈ 120 Hz at Q = 0.75 to ≈ 210 Hz at Q = 1.5, a ratio of 1.75;
    // F0 ∝ Q would give 2. The band 1.4–2.0 is the reading ± 15% capped at
    // the proportional limit.
    let ratio = f0[3] / f0[0];
    assert!((1.4..=2.0).contains(&ratio), "F0(1.5)/F0(0.75) = {ratio}");
}

#[test]
fn when_subglottal_pressure_rises_expect_f0_slope_near_2_5_hz_per_cmh2o_and_duty_ratio_falling() {
    let ps = [4.0, 8.0, 16.0, 24.0];
    let runs: Vec<Value> = ps.iter().map(|p| voice("two_mass_schwa.ron", &[("lungs.pressure_cmh2o", &format!("{p:?}"))])).collect();
    let f0: Vec<f64> = runs.iter().map(|v| num(v, "f0_hz")).collect();
    let oq: Vec<f64> = runs.iter().map(|v| num(v, "open_quotient")).collect();
    eprintln!("F0 vs Ps {ps:?}: {f0:?}; open quotient {oq:?}");
    assert!(f0.windows(2).all(|w| w[1] > w[0]), "F0 not rising with Ps: {f0:?}");
    // Least-squares slope over 4–24 cm H2O. IF72 (p.1233, 1257): "2 to 3 Hz per
    // cm H2O", ≈ 2.5 for η_k = 100; ±15% on the range gives 1.7–3.45.
    let n = ps.len() as f64;
    let (mx, my) = (ps.iter().sum::<f64>() / n, f0.iter().sum::<f64>() / n);
    let slope = ps.iter().zip(&f0).map(|(x, y)| (x - mx) * (y - my)).sum::<f64>() / ps.iter().map(|x| (x - mx) * (x - mx)).sum::<f64>();
    eprintln!("dF0/dPs = {slope:.3} Hz per cm H2O");
    assert!((1.7..=3.45).contains(&slope), "slope {slope}");
    // IF72 Fig. 13: the duty ratio falls with P_s toward ≈ 0.5 at 32 cm H2O.
    assert!(oq[3] < oq[1], "duty ratio at 24 cm H2O ({}) not below that at 8 ({})", oq[3], oq[1]);
    assert!((0.43..=0.6).contains(&oq[3]), "duty ratio at 24 cm H2O {}", oq[3]);
}

#[test]
fn when_rest_area_0_3_cm2_or_more_expect_no_sustained_oscillation() {
    // IF72 p.1253–1254: self-oscillation up to ≈ 0.25 cm², none at 0.30 cm².
    let v = voice("two_mass_schwa.ron", &[("glottis.rest_area_cm2", "0.25")]);
    assert!(v["f0_hz"].as_f64().is_some(), "0.25 cm² should still oscillate: {v}");
    for a in ["0.3", "0.4", "0.5"] {
        let v = voice("two_mass_schwa.ron", &[("glottis.rest_area_cm2", a)]);
        assert!(v["f0_hz"].is_null(), "rest area {a} cm² oscillates: {v}");
        // The glottis stays open: a steady flow, reported as the peak.
        assert!(num(&v, "peak_flow_cm3_s") > 500.0);
    }
}

#[test]
fn when_time_step_halved_expect_f0_change_below_1_percent() {
    let coarse = num(&voice_with("two_mass_schwa.ron", &[], Some(0.3), Some(44100.0)), "f0_hz");
    let fine = num(&voice_with("two_mass_schwa.ron", &[], Some(0.3), Some(88200.0)), "f0_hz");
    let change = (fine / coarse - 1.0).abs();
    eprintln!("F0 at 44.1 kHz {coarse:.3} Hz, at 88.2 kHz {fine:.3} Hz: change {:.3}%", 100.0 * change);
    // The convergence criterion: < 1%.
    assert!(change < 0.01, "{coarse} vs {fine}");
}

#[test]
fn when_two_mass_a_runs_at_16_to_32_khz_expect_the_voice_f0_of_the_fold_motion() {
    // At these rates the glottal flow falls back almost to zero just after
    // opening (tract loading), which once made the mean-crossing detector see
    // two cycles per period and report no F0. The reference is independent:
    // the autocorrelation F0 of the lower-edge area over the same half.
    for fs in [16000.0, 22050.0, 32000.0] {
        let g = load("two_mass_a.ron", &[], Some(0.5), Some(fs));
        let r = run::simulate(&g, false).unwrap_or_else(|e| panic!("{fs}: {}", e.message()));
        let v = run::voice_summary(&g, &r).expect("a glottis");
        let ag1 = r.probe("ag1").expect("ag1 probe");
        let steady = &ag1[ag1.len() / 2..];
        let reference = phonate_glottogram::f0::f0_autocorrelation_hz(steady, fs, 60.0, 500.0).expect("the folds oscillate");
        let f0 = num(&v, "f0_hz");
        eprintln!("{fs} Hz: voice f0 {f0:.3}, area autocorrelation {reference:.3}");
        // Two estimators of one period: the crossing mean and the parabolic
        // autocorrelation peak agree to a small fraction of a sample (1 sample
        // of a 108-sample period at 16 kHz is 0.9%); 0.2% allows for that.
        assert!((f0 / reference - 1.0).abs() < 2e-3, "{fs}: {f0} vs {reference}");
    }
}

#[test]
fn when_parameters_at_range_corners_expect_a_result_or_a_clear_error_never_nan() {
    // Ps 0–30 cm H2O, Q 0.5–3, rest areas −0.05–0.5 cm² (the ranges).
    for ps in ["0.0", "30.0"] {
        for q in ["0.5", "3.0"] {
            for a in ["-0.05", "0.0", "0.5"] {
                let sets = [("lungs.pressure_cmh2o", ps), ("glottis.tension_q", q), ("glottis.rest_area_cm2", a)];
                let g = load("two_mass_schwa.ron", &sets, Some(0.1), None);
                match run::simulate(&g, false) {
                    Ok(r) => {
                        for (name, _, _, x) in &r.probes {
                            assert!(x.iter().all(|v| v.is_finite()), "{sets:?}: probe {name} not finite");
                        }
                        let v = run::voice_summary(&g, &r).unwrap();
                        assert!(v["f0_hz"].is_null() || v["f0_hz"].as_f64().unwrap().is_finite());
                    }
                    // A failure must name the time (and the node and unknown).
                    Err(e) => assert!(e.message().contains("t ="), "{sets:?}: unclear error `{}`", e.message()),
                }
            }
        }
    }
}

#[test]
fn when_two_mass_a_graph_runs_expect_voiced_vowel_with_if72_like_source() {
    let g = load("two_mass_a.ron", &[], Some(0.4), None);
    let r = run::simulate(&g, false).unwrap();
    let v = run::voice_summary(&g, &r).unwrap();
    eprintln!("two_mass_a: {v}");
    // IF72 p.1251–1257: F0 and the area waveforms hardly depend on the vowel, so the
    // /ə/ bounds apply (F0 120–190 Hz, duty ratio 0.5–0.7 ± 0.05 for the /ɑ/ ripple).
    let f0 = num(&v, "f0_hz");
    assert!((120.0..=190.0).contains(&f0), "F0 {f0}");
    let oq = num(&v, "open_quotient");
    assert!((0.45..=0.75).contains(&oq), "open quotient {oq}");
    // Speech is radiated: the WAV probe carries sound.
    let speech = r.probe("speech").unwrap();
    let rms = (speech[speech.len() / 2..].iter().map(|x| x * x).sum::<f64>() / (speech.len() / 2) as f64).sqrt();
    assert!(rms > 0.1, "speech rms {rms} dyn/cm²");
}

#[test]
fn when_one_mass_replaces_two_mass_expect_oscillation_without_phase_lag_and_larger_duty_ratio() {
    let one = voice_with("one_mass_a.ron", &[], Some(0.4), None);
    let two = voice_with("two_mass_a.ron", &[], Some(0.4), None);
    assert!(one["f0_hz"].as_f64().is_some(), "one-mass does not oscillate: {one}");
    assert_eq!(num(&one, "phase_lag_deg"), 0.0);
    // IF72 p.1258: the one-mass model's duty ratio is greater than the two-mass one's.
    assert!(num(&one, "open_quotient") > num(&two, "open_quotient"), "one {one} two {two}");
}

#[test]
fn when_node_examples_parsed_expect_valid_specs() {
    for kind in ["two_mass", "one_mass"] {
        let info = phonate_core::params::lookup(kind).unwrap();
        let spec: Box<dyn phonate_core::NodeSpec> = ron::from_str(info.example).unwrap_or_else(|e| panic!("{kind}: {e}"));
        assert_eq!(spec.info().kind, kind);
    }
}

#[test]
fn when_sweeping_tension_expect_sweep_csv_rows_and_an_error_row_for_a_bad_value() {
    let out = std::env::temp_dir().join(format!("phonate_glottis_sweep_{}", std::process::id()));
    let args: Vec<String> = [
        "phonate",
        "sweep",
        graph_path("two_mass_schwa.ron").to_str().unwrap(),
        "--set",
        "glottis.tension_q=1.0:21.0:10.0",
        "--set",
        "lungs.pressure_cmh2o=8.0",
        "--duration-s",
        "0.15",
        "--jobs",
        "2",
        "--out",
        out.to_str().unwrap(),
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    let (mut o, mut e) = (Vec::new(), Vec::new());
    let code = phonate_cli::main_with(&args, &mut o, &mut e);
    // Two of the three runs fail: the sweep says so with exit 1 (issue 19), and keeps every row.
    assert_eq!(code, 1, "{}", String::from_utf8_lossy(&e));
    assert!(String::from_utf8_lossy(&e).contains("2 of 3 runs failed"));
    let text = std::fs::read_to_string(out.join("sweep.csv")).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    let header: Vec<&str> = lines[0].split(',').collect();
    assert_eq!(header[0], "glottis.tension_q");
    assert_eq!(*header.last().unwrap(), "error");
    let f0_col = header.iter().position(|h| *h == "voice.f0_hz").unwrap();
    // Q = 1, 11, 21: Q = 1 runs; Q = 11 and 21 are outside tension_q's 0.1–10 range.
    assert_eq!(lines.len(), 4, "{text}");
    let row0: Vec<&str> = lines[1].split(',').collect();
    assert!(row0[f0_col].parse::<f64>().unwrap() > 100.0);
    assert!(lines[2].contains("tension_q"), "{}", lines[2]);
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn when_tract_areas_file_is_set_expect_glottis_recovery_area_to_follow() {
    // A_1 of the pressure recovery is the area of the tube at `glottis.out`.
    let inlet = |sets: &[(&str, &str)]| {
        let g = load("two_mass_schwa.ron", sets, Some(0.01), None);
        let c = phonate_core::circuit::Circuit::build(&g).unwrap();
        let i = c.element_names().iter().position(|n| n == "glottis").unwrap();
        let m = c.element(i).metadata();
        m.iter().find(|(k, _)| *k == "tract_inlet_area_cm2").unwrap().1.parse::<f64>().unwrap()
    };
    assert_eq!(inlet(&[]), 5.0);
    // Story (1996) /i/, first section 0.4658 cm² (data/story1996_letalker_44sections.csv).
    assert_eq!(inlet(&[("tract.areas_file", "\"../data/story1996_letalker_44sections.csv#ii\"")]), 0.4658);
}
