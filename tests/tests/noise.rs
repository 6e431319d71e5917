//! Turbulence noise, aspiration and the posterior glottal gap (issue 20,
//! items 3-6): fricative_s.ron and breathy_a.ron against the spectra,
//! levels and flows they must show.

use phonate_analysis::spectrum::welch_power;
use phonate_core::LoadOptions;
use phonate_tests::*;
use serde_json::Value;

/// `phonate run GRAPH --out DIR [args]` into a scratch directory: summary.json and the directory.
fn run(graph: &str, name: &str, args: &[&str]) -> (Value, std::path::PathBuf) {
    let dir = scratch(&format!("noise_{name}"));
    let path = graph_path(graph);
    let mut argv = vec!["run", path.to_str().unwrap(), "--out", dir.to_str().unwrap()];
    argv.extend(args);
    let (code, _, err) = cli(&argv);
    assert_eq!(code, 0, "{graph} {args:?}: {err}");
    let summary = serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    (summary, dir)
}

/// The samples of probe `name` of a graph run in memory.
fn probe(g: &phonate_core::Graph, name: &str) -> Vec<f64> {
    let i = g.probes.iter().position(|p| p.name == name).unwrap_or_else(|| panic!("no probe `{name}`"));
    run_probes(g).swap_remove(i)
}

#[test]
fn when_fricative_s_runs_expect_a_high_centroid_and_the_noise_as_its_source() {
    let (on, _) = run("fricative_s.ron", "s_on", &[]);
    // Jongman et al. 2000: /s/ has its first moment at 6133 Hz and its peak
    // at 6839 Hz (data/fricative_spectra.csv); the issue asks above 3.5 kHz.
    // Measured: 4728 Hz (the 2 cm front cavity resonates at c/4L ≈ 4.4 kHz).
    let centroid = on["voice"]["spectral_centroid_hz"].as_f64().unwrap();
    assert!(centroid > 3500.0, "speech centroid {centroid} Hz");
    // Silencing the source leaves only the onset's smooth flow change:
    // measured 46.4 dB lower over the run (3.60 against 0.0172 dyn/cm² rms).
    let (off, _) = run("fricative_s.ron", "s_off", &["--set", "noise.enabled=false"]);
    let rms = |s: &Value| s["probes"]["speech"]["rms"].as_f64().unwrap();
    let drop_db = 20.0 * (rms(&on) / rms(&off)).log10();
    assert!(drop_db >= 30.0, "noise disabled only {drop_db:.1} dB lower");
    // The source's own rms, against the law at the measured Re:
    // G(Re² − Re_c²) with Re ≈ 6680 (the probe's rms; the flow is steady
    // after the onset) is 2e-5·(6680² − 1700²) ≈ 835 dyn/cm²; the probe's
    // rms includes the 20-ms onset, so 10 % is allowed.
    let (re, p) = (on["probes"]["reynolds"]["rms"].as_f64().unwrap(), on["probes"]["noise_pressure"]["rms"].as_f64().unwrap());
    let law = 2e-5 * (re * re - 1700.0f64.powi(2));
    assert!(rel(p, law) < 0.1, "noise rms {p} against the law's {law} at Re {re}");
}

/// Power of `x` in the octave bands from 500 Hz to 16 kHz, dB.
fn octave_bands_db(x: &[f64], fs: f64) -> Vec<f64> {
    let n = 2048;
    let p = welch_power(x, n);
    let df = fs / n as f64;
    (0..5)
        .map(|k| {
            let (lo, hi) = (500.0 * 2f64.powi(k), 1000.0 * 2f64.powi(k));
            10.0 * p.iter().enumerate().filter(|(i, _)| (*i as f64 * df) >= lo && (*i as f64 * df) < hi).map(|(_, v)| v).sum::<f64>().log10()
        })
        .collect()
}

#[test]
fn when_fricative_s_seeded_expect_identical_wavs_and_another_seed_the_same_spectrum() {
    let (_, a) = run("fricative_s.ron", "seed_a", &[]);
    let (_, b) = run("fricative_s.ron", "seed_b", &[]);
    let (_, c) = run("fricative_s.ron", "seed_c", &["--set", "noise.seed=2"]);
    let wav = |d: &std::path::Path| std::fs::read(d.join("speech.wav")).unwrap();
    assert_eq!(wav(&a), wav(&b), "the same seed gave different WAVs");
    assert_ne!(wav(&a), wav(&c), "another seed gave the same WAV");
    // The spectra of the two seeds, 50 ms to 1 s (the onset is over), in
    // octaves from 500 Hz: measured differences 0.3 to 1.1 dB (largest at
    // 8-16 kHz). Independent bins would give ≈ 0.2 dB (≥ 40 Welch frames ×
    // ≥ 23 bins per octave), but the amplitude follows the flow low-passed at
    // 500 Hz, which the source itself stirs, so the band powers wander more.
    // The bound is 2 dB. Below 500 Hz the speech is the onset's
    // deterministic flow change, not noise, so it is left out.
    let long = |sets: &[(&str, &str)]| {
        let opts = LoadOptions { duration_s: Some(1.0), sets: sets.iter().map(|(a, b)| (a.to_string(), b.to_string())).collect(), ..Default::default() };
        phonate_core::Graph::load(&graph_path("fricative_s.ron"), &opts).unwrap()
    };
    let (g1, g2) = (long(&[]), long(&[("noise.seed", "2")]));
    let fs = g1.solver.sample_rate_hz;
    let skip = (0.05 * fs) as usize;
    let (s1, s2) = (probe(&g1, "speech"), probe(&g2, "speech"));
    let (b1, b2) = (octave_bands_db(&s1[skip..], fs), octave_bands_db(&s2[skip..], fs));
    for (k, (x, y)) in b1.iter().zip(&b2).enumerate() {
        assert!((x - y).abs() < 2.0, "octave {k} (from {} Hz): {x:.2} dB against {y:.2} dB", 500 * (1 << k));
    }
}

#[test]
fn when_breathy_a_runs_expect_lower_hnr_than_two_mass_a() {
    // two_mass_a is deterministic and periodic (measured HNR 98.8 dB, the
    // limit of the frame-to-frame drift of F0); breathy_a's aspiration
    // brings it to 8.9 dB (breathy voices: ≈ 10 dB and below, healthy /a/
    // ≈ 20 dB in Praat's manual, REFERENCE_NEXT.md §5.4). The issue asks 6 dB lower.
    let (modal, _) = run("two_mass_a.ron", "modal", &[]);
    let (breathy, _) = run("breathy_a.ron", "breathy", &[]);
    let hnr = |s: &Value| s["voice"]["hnr_db"].as_f64().unwrap();
    assert!(hnr(&breathy) <= hnr(&modal) - 6.0, "breathy {} dB, modal {} dB", hnr(&breathy), hnr(&modal));
    assert!(hnr(&breathy) < 20.0, "breathy HNR {} dB is not breathy", hnr(&breathy));
}

#[test]
fn when_breathy_a_folds_close_expect_the_gap_to_carry_the_bernoulli_flow() {
    // While the membranous glottis is closed (min_area = 0) the flow is the
    // gap's alone; its mean (the DC flow the gap adds: two_mass_a's is 0 when
    // closed) against the Bernoulli flow U = A_gap·sqrt(2ΔP/ρ) of the gap's
    // area and the measured transglottal pressure ΔP over the same samples
    // (not the lung pressure: the trachea's closure surge makes ΔP during
    // closure ≈ 9900 dyn/cm², above the 7845 of the lungs).
    let g = load_graph("breathy_a.ron", &[]);
    let modal = load_graph("two_mass_a.ron", &[]);
    let (rho, a_gap) = (g.constants.rho_g_cm3, 0.03);
    let all = run_probes(&g);
    let col = |name: &str| &all[g.probes.iter().position(|p| p.name == name).unwrap()];
    let (area, flow, gap, dp) = (col("min_area"), col("glottal_flow"), col("gap_flow"), col("transglottal_pressure"));
    let steady = all[0].len() / 2;
    let closed: Vec<usize> = (steady..area.len()).filter(|&i| area[i] == 0.0).collect();
    assert!(closed.len() > 1000, "{} closed samples", closed.len());
    let mean = |x: &[f64]| closed.iter().map(|&i| x[i]).sum::<f64>() / closed.len() as f64;
    // The total flow is the gap's when closed (the membranous U is 0 to rounding).
    assert!((mean(flow) - mean(gap)).abs() < 1e-3 * mean(gap), "{} vs {}", mean(flow), mean(gap));
    let modal_probes = run_probes(&modal);
    let (m_area, m_flow) = (&modal_probes[modal.probes.iter().position(|p| p.name == "min_area").unwrap()], &modal_probes[modal.probes.iter().position(|p| p.name == "glottal_flow").unwrap()]);
    let m_closed: Vec<usize> = (steady..m_area.len()).filter(|&i| m_area[i] == 0.0).collect();
    let modal_dc = m_closed.iter().map(|&i| m_flow[i]).sum::<f64>() / m_closed.len() as f64;
    let raise = mean(flow) - modal_dc;
    // Bernoulli on the mean drop (the gap's inertance passes the mean and
    // smooths the surge): measured 124.4 cm³/s against 125.2. Per sample
    // (quasi-static) the mean of A·sqrt(2ΔP/ρ) is lower by Jensen's
    // inequality: 118.8. Both within the 10 %; the viscous drop of
    // the 0.3 cm duct takes ≈ 1 % (8πμT/A²·U ≈ 160 of 9900 dyn/cm²).
    let bernoulli_mean_drop = a_gap * (2.0 * mean(dp) / rho).sqrt();
    let bernoulli_per_sample = closed.iter().map(|&i| a_gap * (2.0 * dp[i].max(0.0) / rho).sqrt()).sum::<f64>() / closed.len() as f64;
    assert!(rel(raise, bernoulli_mean_drop) < 0.1, "DC raise {raise} against Bernoulli {bernoulli_mean_drop}");
    assert!(rel(raise, bernoulli_per_sample) < 0.1, "DC raise {raise} against per-sample Bernoulli {bernoulli_per_sample}");
}

#[test]
fn when_one_mass_and_ribbon_have_a_gap_expect_its_closed_phase_flow_to_be_bernoulli() {
    // The gap is the same branch on every glottis model: one_mass_a.ron and
    // ribbon_a.ron with gap_area_cm2 = 0.03 and two more probes. While the
    // folds are closed the flow is the gap's, against A·sqrt(2ΔP̄/ρ) on the
    // mean measured drop (10 %, as for breathy_a; the viscous part is ≈ 1 %).
    // Measured: one_mass_a 125.8 against 122.7, ribbon_a 107.0 against 108.4 cm³/s.
    for graph in ["one_mass_a.ron", "ribbon_a.ron"] {
        let text = std::fs::read_to_string(graph_path(graph)).unwrap().replacen(
            "    probes: [",
            "    probes: [\n        (name: \"gap\", node: \"glottis\", output: \"gap_flow\"),\n        (name: \"dp\", node: \"glottis\", output: \"transglottal_pressure\"),\n        (name: \"total\", node: \"glottis\", output: \"flow\"),\n        (name: \"closed_area\", node: \"glottis\", output: \"min_area\"),",
            1,
        );
        let g = graph_from_text(&text, &[("glottis.gap_area_cm2", "0.03")]);
        let all = run_probes(&g);
        let col = |name: &str| &all[g.probes.iter().position(|p| p.name == name).unwrap()];
        let (gap, dp, total, area) = (col("gap"), col("dp"), col("total"), col("closed_area"));
        let closed: Vec<usize> = (area.len() / 2..area.len()).filter(|&i| area[i] == 0.0).collect();
        assert!(closed.len() > 500, "{graph}: {} closed samples", closed.len());
        let mean = |x: &[f64]| closed.iter().map(|&i| x[i]).sum::<f64>() / closed.len() as f64;
        let bernoulli = 0.03 * (2.0 * mean(dp) / g.constants.rho_g_cm3).sqrt();
        assert!(rel(mean(total), bernoulli) < 0.1, "{graph}: {} against {bernoulli}", mean(total));
        assert!(rel(mean(total), mean(gap)) < 1e-3, "{graph}: the closed glottis passes only the gap's flow");
    }
}

#[test]
fn when_one_mass_and_ribbon_aspirate_expect_their_hnr_to_fall() {
    // The aspiration source on the other two models, with the law's defaults
    // (G = 2e-5 dyn/cm², Re_c = 1700, 4 kHz): the HNR of the speech falls by
    // more than the 6 dB breathy_a must show. Measured: one_mass_a 36.3 → 12.3 dB,
    // ribbon_a 96.7 → 18.2 dB.
    for graph in ["one_mass_a.ron", "ribbon_a.ron"] {
        let (quiet, _) = run(graph, &format!("quiet_{graph}"), &[]);
        let (noisy, _) = run(graph, &format!("noisy_{graph}"), &["--set", "glottis.aspiration=(seed: 3)"]);
        let hnr = |s: &Value| s["voice"]["hnr_db"].as_f64().unwrap();
        assert!(hnr(&noisy) <= hnr(&quiet) - 6.0, "{graph}: {} dB with aspiration, {} without", hnr(&noisy), hnr(&quiet));
    }
}
