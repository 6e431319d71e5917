//! Issue 19 item 6: a system that is singular whatever its values (two ideal
//! pressure sources on one junction, a pressure source into an open end or
//! into ground) is refused by `check` and `run` with exit 2, naming the
//! user's nodes and the node's line:column, before anything is simulated;
//! failures while running name junctions by the ports that meet there.
//! Before this, these graphs passed `check` and failed at run time with a
//! NaN in "node `junction`".

use phonate_tests::*;

/// A pressure source and PARTNER on one junction with a resistance to ground.
/// In modified nodal analysis (Ho, Ruehli & Brennan 1975) an ideal pressure
/// source's row reads p_j = P and an open end's p_j = 0: with two such rows
/// and one junction pressure, the matrix is singular for every value.
const GRAPH: &str = r#"(
    solver: (sample_rate_hz: 44100.0, duration_s: 0.001),
    nodes: [
        (name: "lungs", kind: {"pressure_source": (pressure_cmh2o: 8.0)}),
        (name: "other", kind: PARTNER),
        (name: "r", kind: {"resistance": (resistance_dyn_s_cm5: 10.0)}),
    ],
    connections: [
        ["lungs.out", "other.PORT", "r.a"],
        ["r.b", "ground"],
    ],
    probes: [(name: "f", node: "r", output: "flow")],
)"#;

fn check(name: &str, text: &str) -> (i32, String, std::path::PathBuf) {
    let dir = scratch(&format!("structural_{name}"));
    let p = dir.join("g.ron");
    std::fs::write(&p, text).unwrap();
    let (code, _, err) = cli(&["check", p.to_str().unwrap()]);
    (code, err, p)
}

/// Two ideal constraints on one junction: 3 unknowns (the junction pressure
/// and the two flows) in 3 equations, of which the two constraint rows
/// involve only the junction pressure, so by Hall's condition the structural
/// rank is 2. The message counts exactly that: 2 equations, 1 unknown.
#[test]
fn when_two_ideal_constraints_hold_one_junction_expect_exit_two_naming_both_nodes() {
    for (case, partner, port, other_eq) in [
        ("two_sources", r#"{"pressure_source": (pressure_cmh2o: 6.0)}"#, "out", "the `u_source` equation of `other`"),
        ("source_open_end", r#"{"open_end": ()}"#, "in", "the `u` equation of `other`"),
    ] {
        let text = GRAPH.replace("PARTNER", partner).replace("PORT", port);
        let (code, err, g) = check(case, &text);
        assert_eq!(code, 2, "{case}: {err}");
        for piece in [
            "2 equations",
            other_eq,
            "the `u_source` equation of `lungs`",
            "determine only 1 unknown",
            &format!("the pressure at the junction of `lungs.out`, `other.{port}` and `r.a`"),
        ] {
            assert!(err.contains(piece), "{case}: expected `{piece}` in:\n{err}");
        }
        // The node `other` is declared on line 5; its kind starts at column 31.
        assert!(err.contains("g.ron:5:31: node `other`"), "{case}: {err}");
        assert!(!err.contains("junction`"), "{case}: an internal name leaked: {err}");
        // `run` refuses it the same way, before writing anything.
        let out = g.parent().unwrap().join("out");
        let (code, _, err) = cli(&["run", g.to_str().unwrap(), "--out", out.to_str().unwrap()]);
        assert_eq!(code, 2, "{case}: {err}");
        assert!(err.contains("2 equations"), "{case}: {err}");
        assert!(!out.exists(), "{case}: run wrote {out:?}");
    }
}

/// A pressure source whose port is on ground: its row p_ground = P has no
/// unknown at all (ground is not an unknown), a zero row.
#[test]
fn when_a_pressure_source_is_grounded_expect_exit_two_naming_it() {
    let text = GRAPH.replace("PARTNER", r#"{"resistance": (resistance_dyn_s_cm5: 5.0)}"#).replace(
        r#"["lungs.out", "other.PORT", "r.a"],"#,
        r#"["lungs.out", "ground"], ["other.a", "r.a"], ["other.b", "ground"],"#,
    );
    let (code, err, _) = check("grounded", &text);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("g.ron:4:31: node `lungs`") && err.contains("the `u_source` equation of `lungs` involves no unknown"), "{err}");
}

/// Every bundled graph is structurally sound (they all run).
#[test]
fn when_checking_bundled_graphs_expect_no_structural_fault() {
    for e in std::fs::read_dir(repo_root().join("graphs")).unwrap() {
        let p = e.unwrap().path();
        if p.extension().is_some_and(|x| x == "ron") {
            let (code, out, err) = cli(&["check", p.to_str().unwrap()]);
            assert_eq!(code, 0, "{p:?}: {err}");
            assert!(out.contains(": ok:"), "{p:?}: {out}");
        }
    }
}

/// A linear graph checks divergence in its history pass (issue 22): with
/// the pulse train's flow scaled by 1e300, the first step with flow (t = dt
/// = 1/44100 s: a Rosenberg pulse is 0 at t = 0) drives the glottis-side
/// junction past 1e12 of its scale, and the run stops there, naming it.
#[test]
fn when_a_linear_graph_diverges_expect_the_first_step_with_flow_and_its_junction_named() {
    let dir = scratch("structural_diverge_linear");
    let g = graph_path("vowel_a_tract.ron");
    let out = dir.join("out");
    let (code, _, err) = cli(&["run", g.to_str().unwrap(), "--out", out.to_str().unwrap(), "--duration-s", "0.01", "--set", "glottis.amplitude_scale=1e300"]);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("diverged: the pressure at the junction of `glottis.out` and `tract.in`"), "{err}");
    assert!(err.contains("at t = 0.000023 s"), "{err}");
    assert!(!out.exists(), "nothing written");
}

/// A lung pressure of 1e306 cm H2O is 9.8e308 dyn/cm², beyond f64's largest
/// value (1.8e308): the junction the source holds becomes infinite at the
/// first step. The failure names that junction by its ports.
#[test]
fn when_a_junction_pressure_diverges_expect_the_ports_that_meet_there_named() {
    let dir = scratch("structural_diverge");
    let g = graph_path("two_mass_a.ron");
    let (code, _, err) = cli(&[
        "run",
        g.to_str().unwrap(),
        "--out",
        dir.join("out").to_str().unwrap(),
        "--duration-s",
        "0.001",
        "--set",
        "lungs.pressure_cmh2o=1e306",
        "--set",
        "lungs.onset_s=0.0",
    ]);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("at the junction of `lungs.out` and `trachea.in`"), "{err}");
    assert!(!err.contains("node `junction`"), "{err}");
}
