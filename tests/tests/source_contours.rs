//! Sources and the ribbon glottis that follow contours: a frequency that
//! changes advances the phase φ = 2π∫f dt, so pulses keep their shape. The
//! references: the static node (bit for bit, for a contour that holds its
//! value) and the analytic integral of a linear glide, C(t) = ∫f dt.

use phonate_nodes::glottis::ribbon::{RibbonGlottisSpec, RibbonVariant};
use phonate_tests::*;

/// vowel_a_tract.ron (Rosenberg pulses into the Story /ɑ/ tract) for 50 ms,
/// no fade-in, with `waveform` and `controls` substituted.
fn pulse_graph(f0_hz: f64, controls: &str) -> String {
    let text = std::fs::read_to_string(graph_path("vowel_a_tract.ron")).unwrap();
    text.replace("duration_s: 0.5", "duration_s: 0.05")
        .replace("PulseTrain(f0_hz: 120.0,", &format!("PulseTrain(f0_hz: {f0_hz:?},"))
        .replace("            onset_s: 0.01,\n", "")
        .replacen("    probes: [", &format!("    controls: [{controls}],\n    probes: ["), 1)
}

/// The probe `name` of a run.
fn probe(g: &phonate_core::Graph, probes: &[Vec<f64>], name: &str) -> Vec<f64> {
    probes[g.probes.iter().position(|p| p.name == name).unwrap_or_else(|| panic!("no probe {name}"))].clone()
}

#[test]
fn when_pulse_train_f0_contour_holds_expect_the_static_samples_bit_for_bit() {
    let static_run = run_probes(&graph_from_text(&pulse_graph(120.0, ""), &[]));
    // A contour of 1 on both scales changes nothing.
    let ones = r#"(path: "glottis.f0_scale", points: [(0.0, 1.0), (0.04, 1.0)]), (path: "glottis.amplitude_scale", points: [(0.0, 1.0)])"#;
    assert_eq!(run_probes(&graph_from_text(&pulse_graph(120.0, ones), &[])), static_run);
    // 96 Hz × 1.25 is 120 Hz exactly in binary: the clock runs at the same
    // frequency from t = 0, so every sample equals the static 120 Hz run.
    let scaled = r#"(path: "glottis.f0_scale", points: [(0.0, 1.25), (0.04, 1.25)])"#;
    assert_eq!(run_probes(&graph_from_text(&pulse_graph(96.0, scaled), &[])), static_run);
}

/// Times where C(t) = f_a·t + (f_b − f_a)·t²/(2T) crosses each whole number
/// of cycles k = 0, 1, … before `t_end` (the roots of the quadratic).
fn whole_cycle_times(f_a: f64, f_b: f64, glide_s: f64, t_end: f64) -> Vec<f64> {
    let a = (f_b - f_a) / (2.0 * glide_s);
    (0..).map(|k| (-f_a + (f_a * f_a + 4.0 * a * k as f64).sqrt()) / (2.0 * a)).take_while(|&t| t < t_end).collect()
}

#[test]
fn when_pulse_train_f0_glides_expect_onsets_where_the_integrated_phase_crosses_whole_cycles() {
    // f0 = 100 Hz × (1 → 1.5) linearly over the 50 ms run: the integrated
    // phase is C(t) = 100 t + 25 t²/0.05, 5.6 cycles.
    let (f_a, f_b, glide_s) = (100.0, 150.0, 0.05);
    let g = graph_from_text(&pulse_graph(f_a, r#"(path: "glottis.f0_scale", points: [(0.0, 1.0), (0.05, 1.5)])"#), &[]);
    let fs = g.solver.sample_rate_hz;
    let flow = probe(&g, &run_probes(&g), "glottal_flow");
    // Rosenberg rise ½(1 − cos(π·frac/r)) with r = OQ·SQ/(1 + SQ) = 0.4 of a
    // cycle (A = 500 cm³/s): the first open sample gives the fraction of the
    // cycle since the onset, and the onset is that fraction of the period before it.
    let r = 0.6 * 2.0 / 3.0;
    let mut onsets = Vec::new();
    for n in 1..flow.len() {
        if flow[n - 1] == 0.0 && flow[n] > 0.0 {
            let t_n = n as f64 / fs;
            let frac = r * (1.0 - 2.0 * flow[n] / 500.0).acos() / std::f64::consts::PI;
            // C(t_n − δ) = C(t_n) − f·δ + ½f'·δ² = k: one step of the fixed
            // point δ = (frac + ½f'δ²)/f from δ = frac/f leaves O(f'²δ³/f²) ~ 1e-14 s.
            let (f_n, slope) = (f_a + (f_b - f_a) * t_n / glide_s, (f_b - f_a) / glide_s);
            let d0 = frac / f_n;
            onsets.push(t_n - (frac + 0.5 * slope * d0 * d0) / f_n);
        }
    }
    let expected = whole_cycle_times(f_a, f_b, glide_s, (flow.len() - 1) as f64 / fs);
    println!("pulse-train glide: onsets {onsets:?}\n  analytic {expected:?}");
    // k = 0 is the onset at t = 0 (the pulse is 0 at sample 0 and rises after it).
    assert_eq!(onsets.len(), expected.len(), "one onset per whole cycle");
    for (got, want) in onsets.iter().zip(&expected) {
        // The trapezoid phase is exact for a linear glide and the onset
        // estimate is good to 1e-14 s, so what is left is rounding: the
        // phase anchor and acos of a value near 0. 1e-10 s is 4e-6 of a
        // sample; f0·t instead of ∫f dt would miss by milliseconds.
        assert!((got - want).abs() < 1e-10, "onset {got} s, integrated phase says {want} s");
    }
}

/// ribbon_a.ron for `duration_s`, with `controls`.
fn ribbon_graph(duration_s: f64, controls: &str) -> String {
    let text = std::fs::read_to_string(graph_path("ribbon_a.ron")).unwrap();
    text.replace("duration_s: 0.3", &format!("duration_s: {duration_s:?}")).replacen("    probes: [", &format!("    controls: [{controls}],\n    probes: ["), 1)
}

#[test]
fn when_ribbon_contours_hold_expect_the_static_samples_bit_for_bit() {
    let static_run = run_probes(&graph_from_text(&ribbon_graph(0.03, ""), &[]));
    // The file's values, on f0 and on fields the kinematics, contact and EGG
    // are derived from: the element derives them again, to the same bits.
    let held = r#"(path: "glottis.f0_hz", points: [(0.0, 120.0), (0.02, 120.0)]),
        (path: "glottis.xi_m_cm", points: [(0.0, 0.1)]),
        (path: "glottis.phi_m_rad", points: [(0.0, 0.7853981633974483)]),
        (path: "glottis.egg_k2_cm2", points: [(0.0, 1.0)])"#;
    assert_eq!(run_probes(&graph_from_text(&ribbon_graph(0.03, held), &[])), static_run);
}

#[test]
fn when_ribbon_f0_glides_expect_the_static_motion_at_the_integrated_phase() {
    // f = 100 → 160 Hz over 60 ms. The ribbon's areas are a periodic function
    // of the phase alone, so at every sample the glide's projected area must
    // equal the constant-f kinematics (phonate_glottogram, tested against its
    // closed forms) at the time whose phase is the analytic C(t).
    let (f_a, f_b, glide_s) = (100.0, 160.0, 0.06);
    let g = graph_from_text(&ribbon_graph(glide_s, &format!("(path: \"glottis.f0_hz\", points: [(0.0, {f_a:?}), ({glide_s:?}, {f_b:?})])")), &[]);
    let fs = g.solver.sample_rate_hz;
    let projected = probe(&g, &run_probes(&g), "projected_area");
    // ribbon_a.ron's glottis at f_a (its fields as written there).
    let s = RibbonGlottisSpec {
        f0_hz: f_a,
        xi_m_cm: 0.1,
        qa: 0.0,
        qs: 0.5,
        phi_v_rad: Some(std::f64::consts::FRAC_PI_2),
        phi_h_rad: Some(std::f64::consts::FRAC_PI_6),
        phi_m_rad: Some(std::f64::consts::FRAC_PI_4),
        length_cm: 1.4,
        thickness_cm: 0.3,
        variant: RibbonVariant::ChildersWu,
        n_length: 40,
        n_depth: 20,
        incompressible_contact: true,
        tissue_boundary_cm: 0.1,
        egg_k1_cm2: 1.0,
        egg_k2_cm2: 1.0,
        tract_area_cm2: None,
        gap_area_cm2: 0.0,
        gap_length_cm: 0.3,
        aspiration: None,
    };
    let (kin, grid, contact, _) = s.glottograph().unwrap();
    let mut worst: f64 = 0.0;
    for (n, &a) in projected.iter().enumerate() {
        let t = n as f64 / fs;
        let cycles = f_a * t + (f_b - f_a) * t * t / (2.0 * glide_s);
        // The static motion at f_a has this phase at t = cycles / f_a.
        let want = phonate_glottogram::areas_at(&kin, &grid, &contact, cycles / f_a).projected_area_cm2;
        worst = worst.max((a - want).abs());
    }
    // Projected area peaks near 0.25 cm²; its slope is at most ~2π·f·0.25 ≈
    // 250 cm²/s, so a phase error of 1e-9 cycles would show as 2.5e-9 cm²
    // (at 160 Hz); 1e-8 cm² bounds rounding in the trapezoid anchor and in
    // the sin of a phase of up to 8 cycles; f·t instead of ∫f dt drifts by cycles.
    println!("ribbon glide: worst |A_glide − A_static(C(t))| = {worst:.3e} cm²");
    assert!(worst < 1e-8, "{worst}");
    // Whole cycles: C(0.06) = 7.8, so the glide opens the glottis 8 times
    // (once at t = 0); count upward crossings of half the peak.
    let peak = projected.iter().cloned().fold(0.0, f64::max);
    let ups = projected.windows(2).filter(|w| w[0] < 0.5 * peak && w[1] >= 0.5 * peak).count();
    let expected = (f_a * glide_s + (f_b - f_a) * glide_s / 2.0).floor() as usize;
    assert!(ups == expected || ups == expected + 1, "{ups} openings for {expected} whole cycles");
}
