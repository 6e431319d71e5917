//! The mucosal wave of the body-cover glottis: Story & Titze (1995), JASA
//! 97:1249–1260, Tables II and III (data/story_titze_1995_cases.csv), run as
//! `tests/configs/body_cover_st95_c.ron` (case C; why it is not in graphs/ is
//! in its header) with each case's parameters.
//!
//! ST95 give the vertical phase difference (VPD) in degrees per mm: the upper
//! mass's delay behind the lower, φ = 360·τ/T (their eq. 37), over the
//! distance z between the two mass centres (eq. 38). With T_l = T_u = 0.15 cm
//! the centres are z = 1.5 mm apart, so the published phases are
//! A 36·1.5 = 54°, B 144°, C 64.5°, D 25.5°. (Their mucosal-wave velocities
//! check the conversion: c = 360·F0/VPD = 0.95, 0.56, 1.12, 7.2 m/s against the
//! table's 0.9, 0.3, 1.1, 6.9; z cancels, B's 0.3 does not fit its own row.)
//!
//! Measured here: the phase of the fundamental (a least-squares fit of a sine
//! at F0) of the lower and upper cover displacements x1, x2 over the second
//! half of a 0.4 s run (the onset has died out after 0.1 s). The voice is
//! not strictly periodic (case C: jitter 0.4%, shimmer 1.5%), so the fit
//! averages some 35 cycles; the bounds below are wide against that spread.

use phonate_tests::{graph_from_text, run_probes};

/// One row of data/story_titze_1995_cases.csv: the parameters (SI, as the
/// paper gives them) and the published results.
#[derive(Debug, Clone)]
struct Case {
    name: String,
    m_u_g: f64,
    m_l_g: f64,
    m_b_g: f64,
    k_u_n_m: f64,
    k_l_n_m: f64,
    k_b_n_m: f64,
    k_c_n_m: f64,
    x_u0_cm: f64,
    x_l0_cm: f64,
    p_l_kpa: f64,
    f0_hz: f64,
    vpd_deg_per_mm: f64,
}

fn cases() -> Vec<Case> {
    let path = phonate_tests::repo_root().join("data/story_titze_1995_cases.csv");
    let text = std::fs::read_to_string(&path).unwrap();
    let mut lines = text.lines().filter(|l| !l.starts_with('#'));
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    lines
        .map(|l| {
            let cells: Vec<&str> = l.split(',').collect();
            let num = |k: &str| cells[header.iter().position(|h| *h == k).unwrap_or_else(|| panic!("no column {k}"))].parse::<f64>().unwrap();
            // The geometry this test's conversion relies on (T_l = T_u = 0.15 cm).
            assert_eq!((num("T_u_cm"), num("T_l_cm")), (0.15, 0.15), "{l}");
            Case {
                name: cells[0].to_string(),
                m_u_g: num("m_u_g"),
                m_l_g: num("m_l_g"),
                m_b_g: num("m_b_g"),
                k_u_n_m: num("k_u_N_per_m"),
                k_l_n_m: num("k_l_N_per_m"),
                k_b_n_m: num("k_b_N_per_m"),
                k_c_n_m: num("k_c_N_per_m"),
                x_u0_cm: num("x_u0_cm"),
                x_l0_cm: num("x_l0_cm"),
                p_l_kpa: num("P_L_kPa"),
                f0_hz: num("F0_Hz"),
                vpd_deg_per_mm: num("VPD_deg_per_mm"),
            }
        })
        .collect()
}

/// Distance between the centres of the two 0.15 cm cover masses, mm.
const MASS_CENTRES_MM: f64 = 1.5;

/// `tests/configs/body_cover_st95_c.ron` with case `c`'s parameters (1 N/m = 1000
/// dyn/cm; 1 kPa = 10 000 dyn/cm²) and the tissue springs' cubic η.
fn graph_text(c: &Case, eta_per_cm2: f64) -> String {
    let text = std::fs::read_to_string(phonate_tests::repo_root().join("tests/configs/body_cover_st95_c.ron")).unwrap();
    let fields = [
        ("mass1_g", c.m_l_g),
        ("mass2_g", c.m_u_g),
        ("mass_body_g", c.m_b_g),
        ("k1_dyn_cm", 1000.0 * c.k_l_n_m),
        ("k2_dyn_cm", 1000.0 * c.k_u_n_m),
        ("k_body_dyn_cm", 1000.0 * c.k_b_n_m),
        ("kc_dyn_cm", 1000.0 * c.k_c_n_m),
        ("rest_half_width1_cm", c.x_l0_cm),
        ("rest_half_width2_cm", c.x_u0_cm),
    ];
    let mut replaced = 0;
    let out: Vec<String> = text
        .lines()
        .map(|l| {
            let key = l.trim_start().split(':').next().unwrap_or("");
            match fields.iter().find(|(k, _)| *k == key) {
                Some((k, v)) => {
                    replaced += 1;
                    format!("            {k}: {v:?},")
                }
                None => l.to_string(),
            }
        })
        .collect();
    assert_eq!(replaced, fields.len(), "every case field is in the graph");
    let text = out.join("\n").replace("pressure_cmh2o: 8.1577297", &format!("pressure_cmh2o: {:?}", c.p_l_kpa * 10_000.0 / 980.665));
    text.replace("contact_zeta_increment: 1.0,", &format!("contact_zeta_increment: 1.0,\n            eta_per_cm2: {eta_per_cm2:?},"))
}

/// F0 (Hz), the upper mass's lag behind the lower on the fundamental
/// (degrees, in (−180, 180]) and the amplitude ratio lower/upper.
#[derive(Debug, Clone, Copy)]
struct Wave {
    f0_hz: f64,
    lag_deg: f64,
    amplitude_ratio: f64,
}

/// Amplitude and phase (radians) of the component at `f_hz` of `x`, a least
/// squares fit of a + b·cos(ωt) + c·sin(ωt).
fn fundamental(x: &[f64], fs: f64, f_hz: f64) -> (f64, f64) {
    let w = 2.0 * std::f64::consts::PI * f_hz / fs;
    // Normal equations of the 3-parameter fit, solved by Cramer's rule.
    let basis = |i: usize| [1.0, (w * i as f64).cos(), (w * i as f64).sin()];
    let (mut a, mut b) = ([[0.0; 3]; 3], [0.0; 3]);
    for (i, &v) in x.iter().enumerate() {
        let e = basis(i);
        for r in 0..3 {
            b[r] += e[r] * v;
            for c in 0..3 {
                a[r][c] += e[r] * e[c];
            }
        }
    }
    let det = |m: [[f64; 3]; 3]| m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1]) - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0]) + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]);
    let d = det(a);
    let solve = |col: usize| {
        let mut m = a;
        for r in 0..3 {
            m[r][col] = b[r];
        }
        det(m) / d
    };
    let (cos_part, sin_part) = (solve(1), solve(2));
    // x ≈ A cos(ωt − φ): A cos φ = cos_part, A sin φ = sin_part.
    (cos_part.hypot(sin_part), sin_part.atan2(cos_part))
}

fn measure(c: &Case, eta_per_cm2: f64) -> Wave {
    let g = graph_from_text(&graph_text(c, eta_per_cm2), &[]);
    let fs = g.solver.sample_rate_hz;
    let probes = run_probes(&g);
    let half = probes[4].len() / 2;
    // Probe order of the graph: ag1, ag2, min_area, glottal_flow, x1, x2, ...
    let (x1, x2) = (&probes[4][half..], &probes[5][half..]);
    let f0_hz = phonate_analysis::voice::f0_hz(x1, fs, 1e-3).unwrap_or_else(|| panic!("case {}: x1 does not oscillate", c.name));
    let ((a1, p1), (a2, p2)) = (fundamental(x1, fs, f0_hz), fundamental(x2, fs, f0_hz));
    // x_j ≈ A_j cos(ωt − φ_j): the upper mass lags by φ2 − φ1.
    let lag = (p2 - p1).to_degrees();
    let lag_deg = lag - 360.0 * ((lag + 180.0) / 360.0).floor();
    Wave { f0_hz, lag_deg, amplitude_ratio: a1 / a2 }
}

#[test]
fn when_fundamental_fit_of_a_known_sine_pair_expect_its_phase_and_ratio() {
    // The measure itself, on x1 = 2 cos(ωt), x2 = cos(ωt − 50°) at 134.3 Hz
    // (not a whole number of samples per period): 50° and 2 to 1e-9, the
    // fit is exact for a pure sine over any length.
    let (fs, f) = (44100.0, 134.3);
    let w = 2.0 * std::f64::consts::PI * f / fs;
    let x1: Vec<f64> = (0..8820).map(|i| 2.0 * (w * i as f64).cos() + 0.3).collect();
    let x2: Vec<f64> = (0..8820).map(|i| (w * i as f64 - 50f64.to_radians()).cos()).collect();
    let ((a1, p1), (a2, p2)) = (fundamental(&x1, fs, f), fundamental(&x2, fs, f));
    assert!(((p2 - p1).to_degrees() - 50.0).abs() < 1e-9 && (a1 / a2 - 2.0).abs() < 1e-9, "{} {}", (p2 - p1).to_degrees(), a1 / a2);
}

#[test]
fn when_story_titze_1995_normal_case_expect_upper_mass_lags_by_30_to_90_degrees() {
    let all = cases();
    let c = all.iter().find(|c| c.name == "C").unwrap();
    let published = c.vpd_deg_per_mm * MASS_CENTRES_MM;
    for eta in [100.0, 0.0] {
        let w = measure(c, eta);
        eprintln!("case C, eta {eta} cm^-2: {w:?}; ST95: F0 {} Hz, lag {published}°", c.f0_hz);
        // The mucosal-wave band, which ST95's own case C (64.5°) is in.
        // ±15° of the published 64.5° bounds what the model differences leave
        // (ST95's wave-reflection tract and pressure law against IF72's
        // two-mass pressures and our ladder): measured 60.6° (η = 100 cm⁻²)
        // and 53.8° (linear springs).
        assert!((30.0..=90.0).contains(&w.lag_deg), "case C lag {w:?}");
        assert!((w.lag_deg - published).abs() <= 15.0, "case C lag {w:?} against ST95's {published}°");
        // The lower mass swings at least as far as the upper (ST95: 1.29);
        // measured 1.10 and 1.17.
        assert!(w.amplitude_ratio > 1.0, "{w:?}");
    }
}

#[test]
fn when_story_titze_1995_cases_expect_the_published_order_of_phase_lags() {
    // ST95 Table III orders the vertical phase difference B > C > A > D
    // (96, 43, 36, 17 °/mm): a stiff body leaves the cover to vibrate alone
    // with a large phase difference, the falsetto case (stiff cover, light
    // body) the smallest. Our lags (η = 100 cm⁻²): B 101.6°, C 60.6°, A 31.8°,
    // D 4.6° against the published 144, 64.5, 54, 25.5°; with linear springs
    // 59.0, 53.8, 15.2, 4.6°. Only the order is asserted for all four: cases A,
    // B and D are not within the 15° of case C. They move with the contact
    // damping increment that REFERENCE §5 leaves open (case A: 31.8° at +1.0,
    // 98.7° at +0.4, no steady voice at 0) and with the pressure law (Titze
    // 2002's force table instead of IF72's: A 16.7°, B 35.1°, C 20.3°); case D
    // stays at 2–5° under every choice tried (its cover springs are 40 times
    // k_c, so the two masses move almost as one).
    let all = cases();
    for eta in [100.0, 0.0] {
        let waves: Vec<(String, Wave)> = all.iter().map(|c| (c.name.clone(), measure(c, eta))).collect();
        for ((name, w), c) in waves.iter().zip(&all) {
            eprintln!("eta {eta}: case {name}: {w:?}; ST95 F0 {} Hz, lag {}°", c.f0_hz, c.vpd_deg_per_mm * MASS_CENTRES_MM);
        }
        let lag = |n: &str| waves.iter().find(|(name, _)| name == n).unwrap().1.lag_deg;
        assert!(lag("B") > lag("C") && lag("C") > lag("A") && lag("A") > lag("D"), "{waves:?}");
        assert!(lag("D") > 0.0, "the upper mass lags in every case: {waves:?}");
    }
}

#[test]
fn when_story_titze_1995_cases_with_linear_springs_expect_table_iii_f0_within_12_percent() {
    // With the tissue springs' η = 100 cm⁻² the folds' swing (peak area
    // 0.37 cm² over L = 1 cm: half widths up to 0.18 cm) stiffens the springs'
    // slope 1 + 3ηy² by 5–10 times near the turning points, and
    // F0 is 36–48% above Table III for cases A–C (140.9, 174.6, 182.4 Hz against
    // 95, 150, 134). With linear springs F0 is 105.4, 137.5, 140.9, 357.1 Hz, within
    // 11% of all four (95, 150, 134, 339): ST95's "η = 100" is likely SI,
    // 100 m⁻² = 0.01 cm⁻² (their stiffnesses are in N/m), which is linear at
    // these swings. 12%: the largest of the four gaps (A: 10.9%) plus margin;
    // the tract and pressure-law differences of the phase test remain.
    for c in cases() {
        let w = measure(&c, 0.0);
        eprintln!("case {}: F0 {:.1} Hz against {} Hz", c.name, w.f0_hz, c.f0_hz);
        assert!(phonate_tests::rel(w.f0_hz, c.f0_hz) < 0.12, "case {}: {w:?} against {} Hz", c.name, c.f0_hz);
    }
}
