//! Branching tracts and the nasal cavity (issue 20, items 1, 2 and the graphs
//! nasal_a.ron and ama.ron). References: Kirchhoff's current law at a
//! junction, the quarter-wave zero of a closed side branch, the static
//! vowel_a_tract.ron, the input impedance of the closed oral cavity computed
//! on its own, and published nasal acoustics (Chen 1997; Stevens 1998 ch. 9;
//! the issue's Fujimura 1962 ranges).

use phonate_core::ac;
use phonate_core::circuit::Circuit;
use phonate_tests::*;

/// |H| in dB of `output` driven at `input` on 1..=f_max_hz every `df_hz`.
fn response_db(c: &Circuit, input: &str, output: &str, f_max_hz: f64, df_hz: f64) -> (Vec<f64>, Vec<f64>) {
    let f: Vec<f64> = (1..=(f_max_hz / df_hz) as usize).map(|i| i as f64 * df_hz).collect();
    let h = ac::transfer(c, &ports(c, input, output), &f).unwrap();
    (f.clone(), h.iter().map(|z| 10.0 * (z.re * z.re + z.im * z.im).log10()).collect())
}

/// Local minima of `db` in `lo..hi`: (frequency, depth below the lower of
/// the neighbouring maxima).
fn dips(f: &[f64], db: &[f64], lo: f64, hi: f64) -> Vec<(f64, f64)> {
    let mut out = Vec::new();
    for i in 1..db.len() - 1 {
        if !(db[i] < db[i - 1] && db[i] <= db[i + 1] && f[i] > lo && f[i] < hi) {
            continue;
        }
        let left = (0..i).rev().take_while(|&j| db[j] >= db[j + 1]).last().map_or(db[i], |j| db[j]);
        let right = (i + 1..db.len()).take_while(|&j| db[j] >= db[j - 1]).last().map_or(db[i], |j| db[j]);
        out.push((f[i], left.min(right) - db[i]));
    }
    out
}

/// A flow pulse train into tube `a`, which meets tubes `b` and `c` at one
/// junction; each ends in a Flanagan load. T sections have no shunt at
/// their ports, so the junction holds nothing and KCL is the whole story.
const THREE_TUBES: &str = r#"#![enable(implicit_some)]
(
    solver: (sample_rate_hz: 44100.0, duration_s: 0.05),
    nodes: [
        (name: "glottis", kind: {"flow_source": (waveform: PulseTrain(f0_hz: 120.0, amplitude_cm3_s: 500.0, open_quotient: 0.6, speed_quotient: 2.0))}),
        (name: "a", kind: {"area_function": (areas_cm2: [1.0, 2.0, 3.0, 2.0], section_length_cm: 1.0, topology: T)}),
        (name: "b", kind: {"area_function": (areas_cm2: [2.0, 4.0, 3.0], section_length_cm: 1.0, topology: T)}),
        (name: "c", kind: {"area_function": (areas_cm2: [0.5, 1.5], section_length_cm: 2.0, topology: T)}),
        (name: "lips", kind: {"flanagan_radiation": ()}),
        (name: "nostrils", kind: {"flanagan_radiation": ()}),
    ],
    connections: [["glottis.out", "a.in"], ["a.out", "b.in", "c.in"], ["b.out", "lips.in"], ["c.out", "nostrils.in"]],
    probes: [
        (name: "into_junction", node: "a", output: "flow_last"),
        (name: "oral", node: "b", output: "flow_first"),
        (name: "nasal", node: "c", output: "flow_first"),
    ],
)"#;

#[test]
fn when_three_tubes_meet_expect_volume_velocity_conserved_to_rounding() {
    let p = run_probes(&graph_from_text(THREE_TUBES, &[]));
    let peak = p[0].iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let worst = (0..p[0].len()).map(|k| (p[0][k] - p[1][k] - p[2][k]).abs()).fold(0.0f64, f64::max);
    // Both branches carry flow (the test is not 0 = 0).
    assert!(p[1].iter().any(|v| v.abs() > 0.1 * peak) && p[2].iter().any(|v| v.abs() > 0.01 * peak));
    // One sparse LU solve per step: the KCL row holds to a few ulps of the
    // largest flow (measured 2.2e-16 of the peak; 1e-12 leaves room for
    // another elimination order).
    assert!(worst <= 1e-12 * peak, "KCL residual {worst:e} of peak {peak}");
}

#[test]
fn when_a_radiation_load_meets_two_tubes_expect_the_sum_of_their_areas() {
    // The rule of graph/adjacency.rs: a port sees the sum of the areas the
    // other ports of its junction offer; here b.out (3 cm²) and c.out
    // (1.5 cm²) both end at the load, which takes 4.5 cm².
    let text = THREE_TUBES.replace(r#"["c.out", "nostrils.in"]"#, r#"["c.out", "b.out", "lips.in"]"#).replace(r#"["b.out", "lips.in"], "#, "").replace(
        r#"        (name: "nostrils", kind: {"flanagan_radiation": ()}),
"#,
        "",
    );
    let c = Circuit::build(&graph_from_text(&text, &[])).unwrap();
    let meta = c.element(c.element_index("lips").unwrap()).metadata();
    let area: f64 = meta.iter().find(|(k, _)| *k == "area_cm2").unwrap().1.parse().unwrap();
    assert_eq!(area, 4.5);
}

#[test]
fn when_a_tube_has_a_closed_side_branch_expect_its_quarter_wave_zero() {
    // A uniform 17.5 cm, 5 cm² tube with a 6 cm, 1 cm² branch closed at its
    // far end, joined 8.75 cm from the source. The branch shorts the main
    // tube where its input impedance −jZ0·cot(kL) is 0: kL = π/2, f = c/(4L)
    // = 35 300/24 = 1470.8 Hz (Childers' c). Lossless, hard walls; 0.25 cm
    // sections put the lumped ladder's dispersion at (kl)²/24 ≈ 2e-4, so
    // 1% holds with room.
    let text = r#"#![enable(implicit_some)]
(
    nodes: [
        (name: "glottis", kind: {"flow_source": (waveform: Impulse(volume_cm3: 1.0))}),
        (name: "back", kind: {"area_function": (areas_cm2: [AREAS35], section_length_cm: 0.25, viscous_loss: false, thermal_loss: false)}),
        (name: "front", kind: {"area_function": (areas_cm2: [AREAS35], section_length_cm: 0.25, viscous_loss: false, thermal_loss: false)}),
        (name: "branch", kind: {"area_function": (areas_cm2: [AREAS24], section_length_cm: 0.25, viscous_loss: false, thermal_loss: false)}),
        (name: "end", kind: {"closed_end": ()}),
        (name: "lips", kind: {"flanagan_radiation": ()}),
    ],
    connections: [["glottis.out", "back.in"], ["back.out", "front.in", "branch.in"], ["branch.out", "end.in"], ["front.out", "lips.in"]],
    probes: [(name: "u", node: "lips", output: "flow")],
)"#
    .replace("AREAS35", &vec!["5.0"; 35].join(", "))
    .replace("AREAS24", &vec!["1.0"; 24].join(", "));
    let c = Circuit::build(&graph_from_text(&text, &[])).unwrap();
    let (f, db) = response_db(&c, "glottis", "lips.flow", 3000.0, 0.5);
    let expected = c.constants.c_cm_s / (4.0 * 6.0);
    let zero = dips(&f, &db, 1000.0, 2000.0).into_iter().max_by(|a, b| a.1.total_cmp(&b.1)).expect("a dip").0;
    // Measured 1470.5 Hz.
    assert!(rel(zero, expected) < 0.01, "zero {zero} Hz, quarter wave {expected} Hz");
}

#[test]
fn when_the_velum_is_closed_expect_the_oral_vowel_sample_for_sample() {
    // nasal_a.ron with a closed port against vowel_a_tract.ron, same pulse
    // train: the split tract has the same sections, its junction the same
    // half shunts (two walls of half the area in parallel are the one wall),
    // and the microphone passes the lip flow unchanged; only the order of
    // rounding differs (measured: glottal flow equal, lip flow 8e-15 and speech
    // 1e-13 of the peak). The issue's bound: 1e-9 of each probe's peak.
    let nasal = run_probes(&load_graph("nasal_a.ron", &[("velum.area_cm2", "0.0")]));
    let oral = run_probes(&load_graph("vowel_a_tract.ron", &[]));
    // (nasal probe, oral probe): glottal_flow, lip_flow and speech.
    for (n, o) in [(0, 0), (1, 1), (3, 2)] {
        let peak = oral[o].iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let worst = nasal[n].iter().zip(&oral[o]).map(|(a, b)| (a - b).abs()).fold(0.0f64, f64::max);
        assert!(worst <= 1e-9 * peak, "probe {n}: {worst:e} of peak {peak}");
    }
    // Nothing enters the nose: its flow is exactly 0.
    assert!(nasal[2].iter().all(|&v| v == 0.0));
}

#[test]
fn when_the_velum_opens_expect_a_pole_zero_pair_near_f1() {
    // Closed, the speech response has vowel_a_tract's F1 (829.6 Hz). Opened
    // to 0.3 cm², F1 splits into two poles around a zero (measured poles
    // 709.5 and 977.1 Hz, zero 859 Hz, 8.2 dB deep): the pole-zero pair that nasal
    // coupling adds in the F1 region (House & Stevens 1956; Stevens 1998
    // ch. 9), with the extra pole where Chen (1997) measured the nasal
    // peak P1 of nasalized English vowels, 966 Hz on average
    // (data: reference nasal_murmur_acoustics.csv). 10%: Chen's is a mean
    // over speakers, this is one nasal cavity without sinuses.
    let closed = ac_resonances(&load_graph("nasal_a.ron", &[("velum.area_cm2", "0.0")]), "glottis", "mic.radiated_pressure", 4000.0, 1.0);
    let vowel = ac_resonances(&load_graph("vowel_a_tract.ron", &[]), "glottis", "lips.radiated_pressure", 4000.0, 1.0);
    assert_eq!(closed.len(), vowel.len());
    for (a, b) in closed.iter().zip(&vowel) {
        assert!((a.f_hz - b.f_hz).abs() < 1e-6, "{} against {}", a.f_hz, b.f_hz);
    }
    let f1 = vowel[0].f_hz;
    let g = load_graph("nasal_a.ron", &[]);
    let open = ac_resonances(&g, "glottis", "mic.radiated_pressure", 4000.0, 1.0);
    let below = open.iter().filter(|r| r.f_hz > 500.0 && r.f_hz < f1).count();
    let above: Vec<f64> = open.iter().map(|r| r.f_hz).filter(|&f| f > f1 && f < 1100.0).collect();
    assert_eq!((below, above.len()), (1, 1), "poles near F1: {open:?}");
    assert!(rel(above[0], 966.0) < 0.10, "extra pole {} Hz", above[0]);
    let (f, db) = response_db(&Circuit::build(&g).unwrap(), "glottis", "mic.radiated_pressure", 1100.0, 1.0);
    let zero = dips(&f, &db, 600.0, above[0]);
    assert!(zero.iter().any(|&(fz, depth)| fz > 800.0 && fz < above[0] && depth > 3.0), "zero between the poles: {zero:?}");
}

#[test]
fn when_the_lips_close_in_ama_expect_the_nasal_murmur() {
    // At 0.3 s the lips are shut and the port is open (0.2 cm²). The issue
    // asks for the lowest resonance in 200-400 Hz and an antiresonance in
    // 700-1500 Hz (Fujimura 1962; Stevens 1998 pp. 485-497: murmur pole
    // 250-300 Hz, /m/ zero 1000-1200 Hz). Measured: 327.7 Hz and 936 Hz (a 15 dB dip).
    // The zero is the closed oral cavity's: it shorts the junction where its
    // input impedance vanishes, which the oral tract alone, closed at the
    // lips and driven at its back end, puts at 936 Hz too (checked to 1%,
    // the grid is 1 Hz).
    let g = load_graph("ama.ron", &[]);
    let mut c = Circuit::build(&g).unwrap();
    c.freeze_controls_at(0.3).unwrap();
    let (f, db) = response_db(&c, "glottis", "mic.radiated_pressure", 3000.0, 1.0);
    let res = phonate_analysis::resonances(&f, &db, 1.0);
    assert!(res[0].f_hz > 200.0 && res[0].f_hz < 400.0, "lowest murmur resonance {} Hz", res[0].f_hz);
    let zero = dips(&f, &db, 700.0, 1500.0).into_iter().filter(|d| d.1 > 10.0).map(|d| d.0).next().expect("an antiresonance");
    // The oral cavity as ama.ron has it at 0.3 s, alone.
    let text = std::fs::read_to_string(graph_path("ama.ron")).unwrap();
    let closed = text.split("(0.25, [").nth(1).unwrap().split(']').next().unwrap();
    let cavity = format!(
        r#"#![enable(implicit_some)]
(
    nodes: [
        (name: "glottis", kind: {{"flow_source": (waveform: Impulse(volume_cm3: 1.0))}}),
        (name: "oral", kind: {{"area_function": (areas_cm2: [{closed}], section_length_cm: 0.3968253968253968, wall: (mass_g_cm2: 1.5, resistance_dyn_s_cm3: 1060.0, stiffness_dyn_cm3: 33300.0))}}),
        (name: "lips", kind: {{"flanagan_radiation": (area_cm2: 5.0273)}}),
    ],
    connections: [["glottis.out", "oral.in"], ["oral.out", "lips.in"]],
    probes: [(name: "p", node: "oral", output: "pressure_in")],
)"#
    );
    let cc = Circuit::build(&graph_from_text(&cavity, &[])).unwrap();
    let (fc, zc) = response_db(&cc, "glottis", "oral.pressure_in", 1500.0, 1.0);
    let reference = dips(&fc, &zc, 700.0, 1500.0).into_iter().max_by(|a, b| a.1.total_cmp(&b.1)).unwrap().0;
    assert!(rel(zero, reference) < 0.01, "murmur zero {zero} Hz, closed oral cavity {reference} Hz");
}

#[test]
fn when_ama_runs_expect_silent_lips_and_a_voiced_nose_during_the_closure() {
    // From 0.25 s to 0.35 s the last oral section is closed: no flow passes
    // the lips (exactly 0: the closed row is U = 0 and its history is
    // dropped), while the voice goes on through the nose.
    let g = load_graph("ama.ron", &[]);
    let p = run_probes(&g);
    let fs = g.solver.sample_rate_hz;
    let closure = (0.2501 * fs) as usize..(0.35 * fs) as usize;
    let rms = |x: &[f64]| (x.iter().map(|v| v * v).sum::<f64>() / x.len() as f64).sqrt();
    assert!(p[2][closure.clone()].iter().all(|v| v.abs() < 1e-9), "lip flow during the closure");
    // Before 0.19 s the port is shut: the nose passes exactly nothing.
    assert!(p[3][..(0.19 * fs) as usize].iter().all(|&v| v == 0.0), "nose flow with the port shut");
    // Measured: 217 cm³/s rms through the nose in the murmur (the glottal
    // flow's 216: all of it leaves by the nose); 100 is a clear floor.
    assert!(rms(&p[3][closure.clone()]) > 100.0, "nose flow {}", rms(&p[3][closure]));
}
