//! Glottograms of the ribbon model against closed forms and limits
//! (Childers A10.7; issue 4 acceptance numbers).

use std::f64::consts::PI;

use phonate_glottogram::glottogram::{contact_area_waveform_cm2, minimum_area_waveform_cm2, projected_area_waveform_cm2};
use phonate_glottogram::mass_panels::{two_mass_glottograms, TwoMassGeometry};
use phonate_glottogram::*;

/// The parameters of graphs/ribbon_a.ron.
fn ribbon_a() -> RibbonParams {
    RibbonParams { f0_hz: 120.0, xi_m_cm: 0.1, qa: 0.0, qs: 0.5, phi_v_rad: PI / 2.0, phi_h_rad: PI / 6.0, phi_m_rad: DEFAULT_PHI_M_RAD, length_cm: 1.4, thickness_cm: 0.3 }
}

fn rms(x: &[f64]) -> f64 {
    (x.iter().map(|v| v * v).sum::<f64>() / x.len() as f64).sqrt()
}

#[test]
fn when_no_phase_delays_and_no_shape_expect_closed_form_projected_area() {
    // With φv = φh = 0 and Qs = 0, ξ = ξm[Qa(1 − u) + sin(πu)·s(t)], u = y/L,
    // s(t) = sin(2πft − φm), independent of z, so projected and minimum areas
    // coincide: A(t) = 2∫₀^L max(0, ξ) dy.
    // (a) Qa = 0: ξ = ξm sin(πu) s(t) has one sign along the whole length, so
    //     A = 2ξm L max(0, s)∫₀¹ sin(πu) du = (4/π) ξm L max(0, s(t)).
    // (b) Qa ≥ π: since sin(πu) = sin(π(1 − u)) ≤ π(1 − u), ξ ≥ ξm(Qa − π)(1 − u) ≥ 0
    //     for every s ≥ −1, so A = 2ξm L (Qa/2 + (2/π)s) = ξm L (Qa + (4/π) s(t)).
    // The grid sum is the midpoint rule, exact for the linear term and, for
    // sin(πu), equal to 1/(M sin(π/2M)) = (2/π)(1 + (π/2M)²/6 + …): at M = 2000
    // the relative error is 1.0e-7, inside the 1e-6 required.
    let grid = Grid { n_length: 2000, n_depth: 3 };
    let mut worst: f64 = 0.0;
    for &qa in &[0.0, 4.0] {
        let p = RibbonParams { qa, qs: 0.0, phi_v_rad: 0.0, phi_h_rad: 0.0, ..ribbon_a() };
        for i in 0..200 {
            let t = i as f64 / (200.0 * p.f0_hz);
            let s = (2.0 * PI * p.f0_hz * t - p.phi_m_rad).sin();
            let expected = if qa == 0.0 { 4.0 / PI * p.xi_m_cm * p.length_cm * s.max(0.0) } else { p.xi_m_cm * p.length_cm * (qa + 4.0 / PI * s) };
            let a = areas_at(&p, &grid, &ContactCorrection::None, t);
            for got in [a.projected_area_cm2, a.minimum_area_cm2] {
                if expected == 0.0 {
                    assert_eq!(got, 0.0, "t = {t}: closed glottis must have zero area");
                } else {
                    let rel = (got / expected - 1.0).abs();
                    worst = worst.max(rel);
                    assert!(rel < 1e-6, "Qa = {qa}, t = {t}: {got} vs closed form {expected}");
                }
            }
        }
    }
    println!("closed-form projected area: worst relative error {worst:.3e}");
}

#[test]
fn when_parameters_vary_expect_areas_never_negative_and_projected_below_minimum() {
    // ξ⁺ ≥ 0 makes both areas ≥ 0 exactly; Σ_j min_k ≤ min_k Σ_j makes the
    // projected area ≤ the minimum area (1e-15 cm² allows summation rounding).
    let mut seed = 12345u64;
    let mut rnd = |lo: f64, hi: f64| {
        seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        lo + (hi - lo) * ((seed >> 11) as f64 / (1u64 << 53) as f64)
    };
    let grid = Grid { n_length: 24, n_depth: 12 };
    for _ in 0..60 {
        let p = RibbonParams { qa: rnd(-1.0, 1.5), qs: rnd(-1.0, 2.0), phi_v_rad: rnd(0.0, PI), phi_h_rad: rnd(0.0, PI), phi_m_rad: rnd(0.0, 2.0 * PI), ..ribbon_a() };
        let g = glottograms(&p, &grid, &ContactCorrection::Incompressible { boundary_cm: 0.1 }, &EggParams::default(), &Sampling::cycles(p.f0_hz, 1, 64));
        for i in 0..g.t_s.len() {
            assert!(g.projected_area_cm2[i] >= 0.0 && g.minimum_area_cm2[i] >= 0.0 && g.contact_area_cm2[i] >= 0.0);
            assert!(g.projected_area_cm2[i] <= g.minimum_area_cm2[i] + 1e-15, "{p:?}");
        }
    }
}

#[test]
fn when_folds_never_meet_expect_zero_contact_and_constant_egg() {
    // Qa = 4 ≥ π and Qs ≥ 0: ξ ≥ ξm(Qa − π)(1 − y/L) > 0 at every duct centre
    // (see the closed-form test), so no cell touches: c ≡ 0 and EGG ≡ k1/k2 exactly.
    let p = RibbonParams { qa: 4.0, ..ribbon_a() };
    let egg = EggParams { k1_cm2: 2.5, k2_cm2: 0.8 };
    for correction in [ContactCorrection::None, ContactCorrection::Incompressible { boundary_cm: 0.1 }] {
        let g = glottograms(&p, &Grid::default(), &correction, &egg, &Sampling::cycles(p.f0_hz, 2, 100));
        assert!(g.contact_area_cm2.iter().all(|&c| c == 0.0));
        assert!(g.egg.iter().all(|&e| e == 2.5 / 0.8));
    }
}

#[test]
fn when_contact_area_rises_expect_egg_to_fall() {
    // A10.7.3.1: EGG = k1/(c + k2) is strictly decreasing in c, so between any two
    // samples the EGG moves opposite to the contact area, and equals the formula
    // to rounding (1e-15 relative).
    let p = RibbonParams { qa: -0.1, ..ribbon_a() };
    let egg = EggParams::default();
    let g = glottograms(&p, &Grid::default(), &ContactCorrection::Incompressible { boundary_cm: 0.1 }, &egg, &Sampling::cycles(p.f0_hz, 1, 400));
    let (cmin, cmax) = g.contact_area_cm2.iter().fold((f64::INFINITY, 0.0f64), |(a, b), &c| (a.min(c), b.max(c)));
    assert!(cmax - cmin > 0.1, "the folds must collide in this case: contact {cmin}..{cmax}");
    for i in 1..g.egg.len() {
        let (dc, de) = (g.contact_area_cm2[i] - g.contact_area_cm2[i - 1], g.egg[i] - g.egg[i - 1]);
        assert!(dc * de <= 0.0 && (dc == 0.0) == (de == 0.0), "sample {i}: dc {dc}, dEGG {de}");
        assert!((g.egg[i] * (g.contact_area_cm2[i] + 1.0) - 1.0).abs() < 1e-15);
    }
}

#[test]
fn when_grid_doubled_expect_area_change_below_half_percent() {
    // The default 40 × 20 grid against 80 × 40 over one cycle of ribbon_a.ron:
    // RMS of the difference relative to the RMS of the fine waveform.
    let p = ribbon_a();
    let s = Sampling::cycles(p.f0_hz, 1, 400);
    let coarse = Grid::default();
    let fine = Grid { n_length: 2 * coarse.n_length, n_depth: 2 * coarse.n_depth };
    let rel = |a: &[f64], b: &[f64]| rms(&a.iter().zip(b).map(|(x, y)| x - y).collect::<Vec<_>>()) / rms(b);
    let proj = rel(&projected_area_waveform_cm2(&p, &coarse, &s), &projected_area_waveform_cm2(&p, &fine, &s));
    let min = rel(&minimum_area_waveform_cm2(&p, &coarse, &s), &minimum_area_waveform_cm2(&p, &fine, &s));
    let c = ContactCorrection::None;
    let contact = rel(&contact_area_waveform_cm2(&p, &coarse, &c, &s), &contact_area_waveform_cm2(&p, &fine, &c, &s));
    println!("grid doubling: projected {:.4}%, minimum {:.4}%, contact {:.4}% RMS", 100.0 * proj, 100.0 * min, 100.0 * contact);
    assert!(proj < 0.005 && min < 0.005, "projected {proj}, minimum {min}");
}

/// Fraction of samples whose EGG lies within 1% of the EGG swing above its minimum:
/// the width of the flat bottom (a rounded minimum spends little time there).
fn bottom_fraction(egg: &[f64]) -> f64 {
    let lo = egg.iter().cloned().fold(f64::INFINITY, f64::min);
    let hi = egg.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    egg.iter().filter(|&&e| e <= lo + 0.01 * (hi - lo)).count() as f64 / egg.len() as f64
}

#[test]
fn when_thickness_correction_on_expect_rounded_egg_minimum() {
    // Pressed folds without phase delays: Qa = −0.3, Qs = 0, φv = φh = 0. Every
    // cell touches when Qa(1 − u) + sin(πu)s ≤ 0 for all u, i.e. s ≤ −Qa·min_u
    // (1 − u)/sin(πu) = −Qa/π (the minimum is the limit u → 1). Without the
    // correction the contact area is then the constant L·T: the EGG has a flat
    // bottom lasting the fraction 1/2 + arcsin(−Qa/π)/π = 0.5304 of the cycle
    // (the grid's last duct centre shifts the bound by 3e-5; 2000 samples per
    // cycle resolve 5e-4: tolerance 3e-3).
    // With the A10.7.2.2 correction the contact keeps growing with the overlap,
    // so the EGG bottom is rounded: its minimum falls where the overlap is
    // deepest, s = −1, t* = (3/4 + φm/2π)/f, and the flat-bottom fraction drops.
    let p = RibbonParams { qa: -0.3, qs: 0.0, phi_v_rad: 0.0, phi_h_rad: 0.0, ..ribbon_a() };
    let s = Sampling::cycles(p.f0_hz, 1, 2000);
    let egg = EggParams::default();
    let flat = egg_of(&p, &s, &ContactCorrection::None, &egg);
    let round = egg_of(&p, &s, &ContactCorrection::Incompressible { boundary_cm: 0.1 }, &egg);
    let (f_flat, f_round) = (bottom_fraction(&flat), bottom_fraction(&round));
    let expected = 0.5 + (0.3f64 / PI).asin() / PI;
    // Curvature of the EGG at its minimum, normalized by swing/period²
    // (second difference over ±1% of the period).
    let curvature = |e: &[f64]| {
        let n = e.len();
        let i = (0..n).min_by(|&a, &b| e[a].total_cmp(&e[b])).unwrap();
        let h = n / 100;
        let swing = e.iter().cloned().fold(f64::NEG_INFINITY, f64::max) - e[i];
        (e[(i + h) % n] - 2.0 * e[i] + e[(i + n - h) % n]) * 1e4 / swing
    };
    let (k_flat, k_round) = (curvature(&flat), curvature(&round));
    println!("EGG bottom fraction: uncorrected {f_flat:.4} (closed form {expected:.4}), corrected {f_round:.4}; normalized curvature at the minimum: uncorrected {k_flat:.3}, corrected {k_round:.3}");
    assert!((f_flat - expected).abs() < 3e-3, "uncorrected flat bottom {f_flat} vs {expected}");
    // A rounded bottom: less than a fifth of the uncorrected plateau.
    assert!(f_round < 0.2 * f_flat, "corrected {f_round}");
    // Uncorrected: the minimum lies inside the plateau (which wraps through
    // t = 0 here), so the second difference is exactly 0; corrected: the bottom
    // is a smooth parabola-like dip with a clearly positive curvature.
    assert!(k_flat.abs() < 1e-9, "uncorrected curvature {k_flat}");
    assert!(k_round > 1.0, "corrected curvature {k_round}");
    let i_min = (0..round.len()).min_by(|&a, &b| round[a].total_cmp(&round[b])).unwrap();
    let t_star = (0.75 + p.phi_m_rad / (2.0 * PI)) / p.f0_hz;
    assert!((s.t_s(i_min) - t_star).abs() <= 1.0 / s.sample_rate_hz, "EGG minimum at {} s, deepest overlap at {t_star} s", s.t_s(i_min));
}

fn egg_of(p: &RibbonParams, s: &Sampling, c: &ContactCorrection, egg: &EggParams) -> Vec<f64> {
    glottograms(p, &Grid::default(), c, egg, s).egg
}

#[test]
fn when_horizontal_phase_delay_expect_posterior_opens_first() {
    // Qa = Qs = 0: duct j is open when sin(2πft − φv z/T − φh u_j − φm) > 0 at every
    // depth; with φv > 0 the last level to open is the superior edge z = T, so
    // the first opening after t = 0 is t_j = (φm + φv + φh u_j)/(2πf): it grows
    // along y (posterior y = 0 first, A10.6.3). Measured to one sample.
    let p = RibbonParams { qa: 0.0, qs: 0.0, phi_v_rad: 0.5, phi_h_rad: 1.0, ..ribbon_a() };
    let grid = Grid { n_length: 10, n_depth: 11 };
    let s = Sampling::cycles(p.f0_hz, 1, 4000);
    let mut previous = -1.0;
    for j in 0..grid.n_length {
        let y = grid.y_cm(p.length_cm, j);
        let open = |t: f64| (0..grid.n_depth).all(|k| p.displacement_cm(y, grid.z_cm(p.thickness_cm, k), t) > 0.0);
        let i = (0..s.n_samples).find(|&i| open(s.t_s(i))).expect("every duct opens");
        let t_open = s.t_s(i);
        let expected = (p.phi_m_rad + p.phi_v_rad + p.phi_h_rad * y / p.length_cm) / (2.0 * PI * p.f0_hz);
        assert!(t_open > previous, "duct {j} opens at {t_open} s, not after duct {}", j.max(1) - 1);
        assert!((t_open - expected).abs() <= 1.0 / s.sample_rate_hz, "duct {j}: {t_open} vs {expected}");
        previous = t_open;
    }
}

#[test]
fn when_two_mass_panels_move_sinusoidally_expect_closed_form_glottograms() {
    // Synthetic displacements with zero rest areas: x1 = X sin ωt, x2 = X sin(ωt − φ).
    // Each panel touches half the cycle, so the mean contact area is
    // l_g(d1 + d2)/2 uncorrected, and with the correction
    // l_g(d1 + d2)(1/2 + X/(πD)) (the mean of 1 + X|sin|/D over the closed half).
    // 4000 samples per cycle: the sampled means are within 1e-3 relative.
    let g = TwoMassGeometry { rest_area1_cm2: 0.0, rest_area2_cm2: 0.0, length_cm: 1.4, d1_cm: 0.25, d2_cm: 0.05 };
    let (x, phi, n) = (0.02, 0.6, 4000);
    let x1: Vec<f64> = (0..n).map(|i| x * (2.0 * PI * i as f64 / n as f64).sin()).collect();
    let x2: Vec<f64> = (0..n).map(|i| x * (2.0 * PI * i as f64 / n as f64 - phi).sin()).collect();
    let egg = EggParams::default();
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    let plain = two_mass_glottograms(&x1, &x2, &g, &ContactCorrection::None, &egg);
    let d = 0.1;
    let corrected = two_mass_glottograms(&x1, &x2, &g, &ContactCorrection::Incompressible { boundary_cm: d }, &egg);
    let full = g.length_cm * (g.d1_cm + g.d2_cm);
    assert!((mean(&plain.contact_area_cm2) / (0.5 * full) - 1.0).abs() < 1e-3);
    assert!((mean(&corrected.contact_area_cm2) / (full * (0.5 + x / (PI * d))) - 1.0).abs() < 1e-3);
    for i in 0..n {
        // Projected = minimum = 2 l_g max(0, min(x1, x2)) for uniform panels (exact).
        let expected = 2.0 * g.length_cm * x1[i].min(x2[i]).max(0.0);
        assert!((plain.projected_area_cm2[i] - expected).abs() < 1e-15 && (plain.minimum_area_cm2[i] - expected).abs() < 1e-15);
        assert!((plain.egg[i] - 1.0 / (plain.contact_area_cm2[i] + 1.0)).abs() < 1e-15);
    }
    // Open glottis (rest areas larger than the excursion): no contact, EGG = k1/k2.
    let open = TwoMassGeometry { rest_area1_cm2: 0.1, rest_area2_cm2: 0.1, ..g };
    let o = two_mass_glottograms(&x1, &x2, &open, &ContactCorrection::None, &egg);
    assert!(o.contact_area_cm2.iter().all(|&c| c == 0.0) && o.egg.iter().all(|&e| e == 1.0));
}
