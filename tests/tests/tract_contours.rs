//! The moving tract: area contours (`tract.areas_cm2`, `tract.areas_file`),
//! the end-area hand-off to the radiation load and the glottis, and the
//! numeric refactor of the compiled kernel. References: static graphs of
//! the same configuration (built from nothing but their own files), the
//! area table read here independently, and fresh faer factorizations.

use phonate_core::circuit::Circuit;
use phonate_core::transient::Transient;
use phonate_tests::*;

const TABLE: &str = "data/story1996_letalker_44sections.csv";

/// LeTalker's section length, c/(2·fs) (the tract's default for table columns).
const SECTION_CM: f64 = 35000.0 / (2.0 * 44100.0);

/// A column of the Story (1996) table, read here without phonate's parser:
/// the column whose header starts with `name(`.
fn table_column(name: &str) -> Vec<f64> {
    let text = std::fs::read_to_string(repo_root().join(TABLE)).unwrap();
    let mut lines = text.lines().filter(|l| !l.starts_with('#') && !l.trim().is_empty());
    let head: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = head.iter().position(|h| h.starts_with(&format!("{name}("))).unwrap_or_else(|| panic!("no column {name}"));
    lines.map(|l| l.split(',').nth(col).unwrap().trim().parse().unwrap()).collect()
}

/// diphthong_ai.ron with its controls replaced by `controls` (empty: none).
fn diphthong_with(controls: &str) -> String {
    let text = std::fs::read_to_string(graph_path("diphthong_ai.ron")).unwrap();
    let start = text.find("    controls: [").expect("diphthong_ai.ron has controls");
    let end = start + text[start..].find("\n    ],\n").unwrap() + "\n    ],\n".len();
    format!("{}{}{}", &text[..start], controls, &text[end..])
}

/// The tract of diphthong_ai.ron given as the inline areas `areas`, no contour.
fn static_tract(areas: &[f64]) -> String {
    let list: Vec<String> = areas.iter().map(|a| format!("{a:?}")).collect();
    diphthong_with("").replace(
        r#"areas_file: "../data/story1996_letalker_44sections.csv#aa","#,
        &format!("areas_cm2: [{}], section_length_cm: {SECTION_CM:?},", list.join(", ")),
    )
}

#[test]
fn when_an_area_morph_ends_expect_the_static_graph_of_its_final_shape() {
    // /ɑ/ → /i/ between 20 and 60 ms, then held: once the transient of the
    // change has decayed, the run is that of the static /i/ graph, same pulse
    // train. The slowest mode is the overdamped yielding wall's: per unit
    // area m·s² + b·s + k = 0 with 1.5, 1060, 33 300 gives s = −33.7 /s
    // (τ ≈ 30 ms; measured on the lip flow, with the tract's loading, 38 ms:
    // a factor 0.59 per 20 ms from 23% of the peak at the morph's end). The
    // difference then falls below 1e-6 of each probe's peak, the issue's
    // bound, about 0.47 s after the morph: compared from 0.7 s on.
    let morph = diphthong_with(&format!(
        "    controls: [(path: \"tract.areas_file\", points: [(0.02, \"../{TABLE}#aa\"), (0.06, \"../{TABLE}#ii\")])],\n"
    ));
    let long = |t: String| t.replace("duration_s: 0.4", "duration_s: 0.8");
    let a = run_probes(&graph_from_text(&long(morph), &[]));
    let b = run_probes(&graph_from_text(&long(static_tract(&table_column("ii"))), &[]));
    let fs = 44100.0;
    for (k, (x, y)) in a.iter().zip(&b).enumerate() {
        let peak = y.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let tail = (0.7 * fs) as usize;
        let worst = x[tail..].iter().zip(&y[tail..]).map(|(p, q)| (p - q).abs()).fold(0.0, f64::max);
        assert!(worst <= 1e-6 * peak, "probe {k}: |morph − static| = {worst:e} after 0.7 s, peak {peak:e}");
        // And the morph did change the tract's output (the test can fail);
        // probe 0 is the ideal flow source's own flow.
        let early = (0.05 * fs) as usize;
        let moved = x[..early].iter().zip(&y[..early]).map(|(p, q)| (p - q).abs()).fold(0.0, f64::max);
        assert!(k == 0 || moved > 1e-2 * peak, "probe {k}: the /ɑ/ part equals /i/");
        eprintln!("probe {k}: after 0.7 s |morph − static| / peak = {:e}", worst / peak);
    }
}

/// `phonate ac` resonances of a graph file (with extra arguments).
fn resonances(graph: &std::path::Path, extra: &[&str], out: &std::path::Path) -> Vec<(f64, f64)> {
    let mut args = vec!["ac", graph.to_str().unwrap(), "--out", out.to_str().unwrap()];
    args.extend_from_slice(extra);
    let (code, _, err) = cli(&args);
    assert_eq!(code, 0, "{err}");
    let j: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out.join("resonances.json")).unwrap()).unwrap();
    j["resonances"].as_array().unwrap().iter().map(|r| (r["f_hz"].as_f64().unwrap(), r["bandwidth_hz"].as_f64().unwrap())).collect()
}

#[test]
fn when_ac_at_freezes_the_diphthong_expect_the_resonances_of_the_static_interpolated_tract() {
    // At five instants (before, inside and after the 0.1-0.3 s morph) the
    // frozen graph is the static graph of the linearly interpolated areas
    // (computed here from the table), with the lips' load at the last of
    // them: the same element values, so the same resonances to 1e-9 (the
    // issue's bound; what is left is the rounding of a + w·(b − a)).
    let (aa, ii) = (table_column("aa"), table_column("ii"));
    let dir = scratch("tract-contours-frozen");
    for t in [0.05, 0.1, 0.17, 0.25, 0.35] {
        let w: f64 = ((t - 0.1) / 0.2f64).clamp(0.0, 1.0);
        let areas: Vec<f64> = aa.iter().zip(&ii).map(|(a, b)| a + w * (b - a)).collect();
        let file = dir.join(format!("static_{t}.ron"));
        std::fs::write(&file, static_tract(&areas)).unwrap();
        // The static file lives outside graphs/, but names no file.
        let frozen = resonances(&graph_path("diphthong_ai.ron"), &["--at", &t.to_string()], &dir.join(format!("at_{t}")));
        let reference = resonances(&file, &[], &dir.join(format!("static_out_{t}")));
        assert!(frozen.len() >= 4 && frozen.len() == reference.len(), "t = {t}: {frozen:?} vs {reference:?}");
        for ((f, b), (fr, br)) in frozen.iter().zip(&reference) {
            assert!(rel(*f, *fr) <= 1e-9 && rel(*b, *br) <= 1e-9, "t = {t}: ({f}, {b}) vs static ({fr}, {br})");
        }
    }
    // The two ends differ (the check can fail): F2 of /i/ is far above /ɑ/'s.
    let ends = [0.05, 0.35].map(|t| resonances(&graph_path("diphthong_ai.ron"), &["--at", &t.to_string()], &dir.join(format!("end_{t}"))));
    assert!(ends[1][1].0 > 1.5 * ends[0][1].0, "F2 {} → {} Hz", ends[0][1].0, ends[1][1].0);
}

#[test]
fn when_a_table_of_another_section_count_is_a_point_expect_it_resampled_along_the_length() {
    // A 22-section tract of twice the section length takes a 44-section
    // table as the mean of each pair of sections (each of its sections
    // covers exactly two of the table's): compared, frozen at the point,
    // with the static graph of those means (1e-9, as above).
    let ii = table_column("ii");
    let pairs: Vec<f64> = ii.chunks(2).map(|p| p[0] * 0.5 + p[1] * 0.5).collect();
    let uniform = vec![2.0; 22];
    let list = |a: &[f64]| a.iter().map(|v| format!("{v:?}")).collect::<Vec<_>>().join(", ");
    // The files sit in a scratch directory, so the table's path is absolute.
    let table = repo_root().join(TABLE).display().to_string();
    let control = format!("    controls: [(path: \"tract.areas_file\", points: [(0.0, \"{table}#ii\")])],\n");
    let moving = static_tract(&uniform)
        .replace(&format!("section_length_cm: {SECTION_CM:?}"), &format!("section_length_cm: {:?}", 2.0 * SECTION_CM))
        .replacen("    probes: [", &format!("{control}    probes: ["), 1);
    let fixed = moving.replace(&list(&uniform), &list(&pairs)).replace(&control, "");
    let dir = scratch("tract-contours-resample");
    let (fm, ff) = (dir.join("moving.ron"), dir.join("fixed.ron"));
    std::fs::write(&fm, &moving).unwrap();
    std::fs::write(&ff, &fixed).unwrap();
    let a = resonances(&fm, &["--at", "0"], &dir.join("a"));
    let b = resonances(&ff, &[], &dir.join("b"));
    assert!(a.len() >= 4 && a.len() == b.len(), "{a:?} vs {b:?}");
    for ((f, bw), (fr, br)) in a.iter().zip(&b) {
        assert!(rel(*f, *fr) <= 1e-9 && rel(*bw, *br) <= 1e-9, "({f}, {bw}) vs ({fr}, {br})");
    }
    // The rule itself: two 1 cm sections (1 and 3 cm²) onto three equal ones
    // give 1, the half-and-half mean 2, and 3; onto four, 1, 1, 3, 3.
    let r = phonate_nodes::tract::resample_areas(&[1.0, 1.0], &[1.0, 3.0], &[1.0, 1.0, 1.0]);
    assert!(r.iter().zip([1.0, 2.0, 3.0]).all(|(x, y)| (x - y).abs() < 1e-14), "{r:?}");
    let r = phonate_nodes::tract::resample_areas(&[1.0, 1.0], &[1.0, 3.0], &[0.5; 4]);
    assert!(r.iter().zip([1.0, 1.0, 3.0, 3.0]).all(|(x, y)| (x - y).abs() < 1e-14), "{r:?}");
}

#[test]
fn when_contours_are_removed_or_hold_expect_the_static_samples_bit_for_bit() {
    // diphthong_ai.ron without its contour is vowel_a_tract.ron; with a
    // contour that holds /ɑ/ it must be too: the parameter phase stamps and
    // factors only when a value changed.
    let stat = std::fs::read_to_string(graph_path("vowel_a_tract.ron")).unwrap().replace("duration_s: 0.5", "duration_s: 0.1");
    let reference = run_probes(&graph_from_text(&stat, &[]));
    let none = run_probes(&graph_from_text(&diphthong_with("").replace("duration_s: 0.4", "duration_s: 0.1"), &[]));
    assert_eq!(none, reference);
    let hold = diphthong_with(&format!("    controls: [(path: \"tract.areas_file\", points: [(0.0, \"../{TABLE}#aa\"), (0.05, \"../{TABLE}#aa\")])],\n"));
    let held = run_probes(&graph_from_text(&hold.replace("duration_s: 0.4", "duration_s: 0.1"), &[]));
    assert_eq!(held, reference);
}

#[test]
fn when_the_tract_moves_expect_the_lips_and_the_glottis_to_follow_its_end_areas() {
    // Frozen at the end of the morph, the radiation load's area is /i/'s
    // last section and a two-mass glottis' A_1 its first (the areas each
    // took from the tube at build).
    let ii = table_column("ii");
    let text = std::fs::read_to_string(graph_path("two_mass_a.ron")).unwrap().replacen(
        "    probes: [",
        &format!("    controls: [(path: \"tract.areas_file\", points: [(0.0, \"../{TABLE}#aa\"), (0.1, \"../{TABLE}#ii\")])],\n    probes: ["),
        1,
    );
    let g = graph_from_text(&text, &[]);
    let mut c = Circuit::build(&g).unwrap();
    c.freeze_controls_at(0.2).unwrap();
    let fact = |node: &str, key: &str| -> f64 {
        let e = c.element(c.element_index(node).unwrap());
        e.metadata().into_iter().find(|(k, _)| *k == key).unwrap_or_else(|| panic!("{node}.{key}")).1.parse().unwrap()
    };
    assert_eq!(fact("lips", "area_cm2"), ii[43]);
    assert_eq!(fact("glottis", "tract_inlet_area_cm2"), ii[0]);
}

#[test]
fn when_the_tract_moves_expect_a_rigid_orifice_to_follow_its_first_area() {
    // The rigid orifice takes its pressure-recovery area from the tube at
    // `out` as the two-mass glottis does: frozen after the morph it is /i/'s
    // first section, unless the graph gives `tract_area_cm2`, which then holds.
    let ii = table_column("ii");
    let inlet = |glottis: &str| -> f64 {
        // two_mass_a.ron with this glottis, the morph, and a probe it has.
        let mut t = std::fs::read_to_string(graph_path("two_mass_a.ron")).unwrap().replace(r#"{"two_mass": (tension_q: 1.0, rest_area_cm2: 0.05)}"#, glottis);
        let start = t.find("    probes: [").unwrap();
        let end = start + t[start..].find("\n    ],\n").unwrap() + "\n    ],\n".len();
        t.replace_range(
            start..end,
            &format!("    controls: [(path: \"tract.areas_file\", points: [(0.0, \"../{TABLE}#aa\"), (0.1, \"../{TABLE}#ii\")])],\n    probes: [(name: \"flow\", node: \"glottis\", output: \"flow\")],\n"),
        );
        let mut c = Circuit::build(&graph_from_text(&t, &[])).unwrap();
        c.freeze_controls_at(0.2).unwrap();
        let e = c.element(c.element_index("glottis").unwrap());
        e.metadata().into_iter().find(|(k, _)| *k == "tract_inlet_area_cm2").unwrap().1.parse().unwrap()
    };
    assert_eq!(inlet(r#"{"orifice": (area1_cm2: 0.05)}"#), ii[0]);
    assert_eq!(inlet(r#"{"orifice": (area1_cm2: 0.05, tract_area_cm2: 3.0)}"#), 3.0);
}

#[test]
fn when_the_tract_moves_expect_the_ribbon_to_follow_its_first_area() {
    // ribbon_a.ron with the /ɑ/ → /i/ morph: frozen after it, the ribbon's
    // pressure-recovery area is /i/'s first section (not /ɑ/'s).
    let ii = table_column("ii");
    let text = std::fs::read_to_string(graph_path("ribbon_a.ron")).unwrap().replacen(
        "    probes: [",
        &format!("    controls: [(path: \"tract.areas_file\", points: [(0.0, \"../{TABLE}#aa\"), (0.1, \"../{TABLE}#ii\")])],\n    probes: ["),
        1,
    );
    let mut c = Circuit::build(&graph_from_text(&text, &[])).unwrap();
    c.freeze_controls_at(0.2).unwrap();
    let e = c.element(c.element_index("glottis").unwrap());
    let area: f64 = e.metadata().into_iter().find(|(k, _)| *k == "tract_area_cm2").unwrap().1.parse().unwrap();
    assert_eq!(area, ii[0]);
}

#[test]
fn when_refactoring_numerically_expect_a_fresh_faer_factorization_on_every_graph() {
    // At ten random instants of every graph in graphs/ (contours frozen
    // there), the compiled kernel's numeric refactor of the step's matrix
    // solves as a fresh faer LU does to 1e-12 relative (the issue's bound:
    // both are backward stable, and these matrices are well conditioned
    // after the level order's diagonal pivots).
    let mut rng = phonate_rng::Xoshiro256::seed_from_u64(16);
    let mut names: Vec<String> = std::fs::read_dir(repo_root().join("graphs")).unwrap().map(|e| e.unwrap().file_name().into_string().unwrap()).filter(|n| n.ends_with(".ron")).collect();
    names.sort();
    let mut checked = 0;
    for name in &names {
        let g = load_graph(name, &[]);
        let mut t = Transient::new(Circuit::build(&g).unwrap()).unwrap();
        for _ in 0..3 {
            t.step().unwrap();
        }
        for k in 0..10 {
            let at = rng.next_f64() * g.solver.duration_s;
            let r = t.refactor_against_faer_at(at, k).unwrap();
            let r = r.unwrap_or_else(|| panic!("{name}: the compiled kernel does not hold the factors"));
            assert!(r <= 1e-12, "{name} at {at} s: kernel refactor vs faer {r:e}");
            checked += 1;
            t.step().unwrap();
        }
    }
    assert!(checked >= 100, "{checked} checks");
}


