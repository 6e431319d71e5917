//! Uniform tubes against analytic resonances, walls against a hand calculation,
//! and the trapezoidal step against the bilinear transform of the AC response.

use phonate_tests::*;

const C: f64 = 3.53e4;

fn uniform(lips: &str, topology: &str, extra: &str) -> String {
    let areas = vec!["5.0"; 35].join(", ");
    format!(
        r#"#![enable(implicit_some)]
(
    solver: (sample_rate_hz: 44100.0, duration_s: 0.05),
    nodes: [
        (name: "glottis", kind: {{"flow_source": (waveform: Impulse(volume_cm3: 1.0))}}),
        (name: "tract", kind: {{"area_function": (areas_cm2: [{areas}], section_length_cm: 0.5, topology: {topology},
            viscous_loss: false, thermal_loss: false {extra})}}),
        (name: "lips", kind: {lips}),
    ],
    connections: [["glottis.out", "tract.in"], ["tract.out", "lips.in"]],
)"#
    )
}

#[test]
fn when_uniform_tube_with_flanagan_load_expect_continuous_tube_resonances() {
    // Exact continuous 17.5 cm × 5 cm² tube with the same Flanagan load (issue 2):
    // 475.4, 1429.8, 2392.7, 3364.6 Hz. A 35-section lumped ladder is dispersive
    // (error ≈ (k·l)²/24, 0.37% at F4), so the bound is the issue's 0.5%.
    let expected = [475.4, 1429.8, 2392.7, 3364.6];
    for topology in ["Pi", "T"] {
        let g = graph_from_text(&uniform(r#"{"flanagan_radiation": ()}"#, topology, ""), &[]);
        let r = ac_resonances(&g, "glottis", "lips.flow", 4000.0, 0.5);
        assert!(r.len() >= 4, "{r:?}");
        for (i, e) in expected.iter().enumerate() {
            let err = rel(r[i].f_hz, *e);
            println!("{topology}: F{} = {:.2} Hz (exact {e}), error {:.3}%", i + 1, r[i].f_hz, 100.0 * err);
            assert!(err < 0.005, "{topology} F{}: {} vs {e}", i + 1, r[i].f_hz);
        }
    }
}

#[test]
fn when_uniform_tube_with_ideal_open_end_expect_quarter_wave_resonances() {
    // Closed–open tube: F_n = (2n − 1)c/(4L), L = 17.5 cm (Kinsler & Frey §9).
    let g = graph_from_text(&uniform(r#"{"open_end": ()}"#, "Pi", ""), &[]);
    let r = ac_resonances(&g, "glottis", "lips.flow", 4000.0, 0.5);
    for n in 1..=4 {
        let exact = (2 * n - 1) as f64 * C / (4.0 * 17.5);
        let err = rel(r[n - 1].f_hz, exact);
        println!("open end: F{n} = {:.2} Hz (exact {exact:.2}), error {:.3}%", r[n - 1].f_hz, 100.0 * err);
        assert!(err < 0.005);
    }
}

#[test]
fn when_closed_tube_with_yielding_walls_expect_wall_resonance_by_hand() {
    // Both ends closed: the lowest mode has uniform pressure (no flow in the
    // series arms), so it is exactly the parallel resonance of the air
    // compliance C = A·l/(ρc²) with the wall branch L_w = m/(S·l), C_w = S·l/k:
    // ω² = 1/(L_w·C) + 1/(L_w·C_w) = (ρc²·S/A + k)/m, per unit area
    // (REFERENCE §6.2). A = 5 cm², S = 2√(πA), m = 2.1 g/cm², k = 84 500 dyn/cm³
    // (relaxed cheek, Ishizaka et al. 1975) → 167.9 Hz. The wall resistance is set
    // low (50 dyn·s/cm³, ζ ≈ 0.01) so the peak sits at ω within ζ²/2 ≈ 1e-4.
    let wall = ", wall: (mass_g_cm2: 2.1, resistance_dyn_s_cm3: 50.0, stiffness_dyn_cm3: 84500.0)";
    let g = graph_from_text(&uniform(r#"{"closed_end": ()}"#, "Pi", wall), &[]);
    let r = ac_resonances(&g, "glottis", "tract.pressure_in", 400.0, 0.05);
    let k = phonate_core::PhysicalConstants::default();
    let s = 2.0 * (std::f64::consts::PI * 5.0).sqrt();
    let f = ((k.rho_c2() * s / 5.0 + 84500.0) / 2.1).sqrt() / (2.0 * std::f64::consts::PI);
    println!("closed tube with walls: {:.3} Hz, hand calculation {f:.3} Hz", r[0].f_hz);
    assert!((f - 167.9).abs() < 0.1);
    assert!(rel(r[0].f_hz, f) < 1e-3, "{} vs {f}", r[0].f_hz);
    // The wall's own resonance sqrt(k/m)/2π is independent of the section (31.9 Hz):
    // the per-unit-area form, not the brief's S² form, which would scale with S.
}

#[test]
fn when_trapezoidal_impulse_response_expect_bilinear_warped_ac_response() {
    // Trapezoidal integration of a linear network is exactly the bilinear
    // transform: the DFT of the response to a one-sample impulse of volume V,
    // times dt/V, equals H(j·2πf_a) with f_a = (fs/π)·tan(πf/fs), i.e. the AC
    // response at the frequency that warps to f_d = (fs/π)·atan(πf_a/fs).
    // Viscous and thermal losses (≈ 9 Hz bandwidth on every mode, including the
    // weakly radiating ones near the ladder's cutoff) make the response decay by
    // e^-40 within the 1.49 s record, so truncation adds no visible error.
    let fs = 44100.0;
    let text = uniform(r#"{"flanagan_radiation": ()}"#, "Pi", "")
        .replace("viscous_loss: false, thermal_loss: false", "viscous_loss: true, thermal_loss: true")
        .replace("duration_s: 0.05", "duration_s: 1.486077097505669")
        .replace("connections:", "probes: [(name: \"u\", node: \"lips\", output: \"flow\")],\n    connections:");
    let g = graph_from_text(&text, &[]);
    let y = &run_probes(&g)[0];
    let n = 65536;
    assert_eq!(y.len(), n);
    let spec = phonate_analysis::spectrum::fft(y, n);
    let c = phonate_core::circuit::Circuit::build(&g).unwrap();
    let p = ports(&c, "glottis", "lips.flow");
    let bins: Vec<usize> = (1..n / 2).step_by(97).filter(|&k| (k as f64) * fs / (n as f64) < 8000.0).collect();
    let fa: Vec<f64> = bins.iter().map(|&k| (fs / std::f64::consts::PI) * (std::f64::consts::PI * k as f64 / n as f64).tan()).collect();
    let h = phonate_core::ac::transfer(&c, &p, &fa).unwrap();
    let dt = 1.0 / fs;
    let mut worst: f64 = 0.0;
    for (i, &k) in bins.iter().enumerate() {
        let d = spec[k] * dt; // V = 1 cm³
        let (hr, hi) = (h[i].re, h[i].im);
        let err = ((d.re - hr).powi(2) + (d.im - hi).powi(2)).sqrt() / (hr * hr + hi * hi).sqrt();
        worst = worst.max(err);
    }
    println!("bilinear: worst relative difference {worst:.2e} over {} bins to 8 kHz", bins.len());
    assert!(worst < 1e-6, "{worst}");
}
