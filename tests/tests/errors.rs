//! Bad input: every error class exits with code 2 and names file, line:column,
//! node and field; problems are reported all at once.

use phonate_tests::*;

fn check_text(name: &str, text: &str) -> (i32, String) {
    let dir = scratch(&format!("errors_{name}"));
    let p = dir.join("g.ron");
    std::fs::write(&p, text).unwrap();
    let (code, _, err) = cli(&["check", p.to_str().unwrap()]);
    (code, err)
}

/// A valid graph; tests corrupt one piece of it.
const GOOD: &str = r#"#![enable(implicit_some)]
(
    nodes: [
        (name: "glottis", kind: {"flow_source": (waveform: Impulse(volume_cm3: 1.0))}),
        (name: "tract", kind: {"area_function": (areas_cm2: [1.0, 2.0, 3.0], section_length_cm: 1.0)}),
        (name: "lips", kind: {"flanagan_radiation": ()}),
    ],
    connections: [["glottis.out", "tract.in"], ["tract.out", "lips.in"]],
    probes: [(name: "u", node: "lips", output: "flow")],
)"#;

fn expect_bad(name: &str, text: &str, pieces: &[&str]) {
    let (code, err) = check_text(name, text);
    assert_eq!(code, 2, "{name}: {err}");
    for p in pieces {
        assert!(err.contains(p), "{name}: expected `{p}` in:\n{err}");
    }
    assert!(!err.contains("panicked"));
}

/// Runs phonate with `args`: it must exit with `code` and name `piece` on stderr.
fn expect_exit(args: &[&str], code: i32, piece: &str) {
    let (got, _, err) = cli(args);
    assert_eq!(got, code, "{args:?}: {err}");
    assert!(err.contains(piece), "{args:?}: expected `{piece}` in:\n{err}");
}

#[test]
fn when_graph_is_valid_expect_exit_zero() {
    let (code, err) = check_text("good", GOOD);
    assert_eq!(code, 0, "{err}");
}

#[test]
fn when_node_kind_unknown_expect_line_column_and_known_kinds() {
    let t = GOOD.replace(r#"{"flanagan_radiation": ()}"#, r#"{"flanagan_radation": ()}"#);
    let (_, err) = check_text("kind_once", &t);
    assert!(!err.contains("did not load"), "one problem, one message: {err}");
    expect_bad("kind", &t, &["g.ron:6:30:", "node `lips`", "unknown node kind `flanagan_radation`", "known kinds:", "flanagan_radiation", "area_function"]);
}

#[test]
fn when_field_unknown_expect_line_column_node_and_field() {
    let t = GOOD.replace("section_length_cm: 1.0", "section_length: 1.0");
    expect_bad("unknown_field", &t, &["g.ron:5:", "node `tract`", "section_length"]);
}

#[test]
fn when_field_missing_expect_node_and_field_named() {
    let t = GOOD.replace("(volume_cm3: 1.0)", "()");
    expect_bad("missing", &t, &["g.ron:4:", "node `glottis`", "volume_cm3"]);
}

#[test]
fn when_values_out_of_range_expect_every_one_reported() {
    // Two problems in one node and a non-finite value in another, all at once.
    let t = GOOD
        .replace("areas_cm2: [1.0, 2.0, 3.0], section_length_cm: 1.0", "areas_cm2: [1.0, -0.5, 3.0], section_length_cm: -1.0")
        .replace(r#"{"flanagan_radiation": ()}"#, r#"{"flanagan_radiation": (mic_distance_cm: inf)}"#);
    expect_bad("range", &t, &["g.ron:5:50: node `tract`: field `areas_cm2`: section 1: area must be >= 0 (0 closes the section), got -0.5", "g.ron:5:79: node `tract`: field `section_length_cm`: must be > 0, got -1", "node `lips`: field `mic_distance_cm`: must be finite"]);
}

#[test]
fn when_resistance_negative_expect_error() {
    let t = GOOD.replace(r#"(name: "lips", kind: {"flanagan_radiation": ()}),"#, r#"(name: "lips", kind: {"flanagan_radiation": ()}),
        (name: "leak", kind: {"resistance": (resistance_dyn_s_cm5: -5.0)}),"#)
        .replace(r#"["tract.out", "lips.in"]"#, r#"["tract.out", "lips.in", "leak.a"], ["leak.b", "ground"]"#);
    expect_bad("negative_r", &t, &["g.ron:7:", "node `leak`", "field `resistance_dyn_s_cm5`", "must be > 0, got -5"]);
}

#[test]
fn when_port_dangling_expect_error_naming_the_port() {
    let t = GOOD.replace(r#", ["tract.out", "lips.in"]"#, "");
    expect_bad("dangling", &t, &["port `tract.out` is not connected", "port `lips.in` is not connected", "g.ron:5:", "g.ron:6:"]);
}

#[test]
fn when_port_doubly_connected_expect_error() {
    let t = GOOD.replace(r#"["tract.out", "lips.in"]"#, r#"["tract.out", "lips.in"], ["lips.in", "ground"]"#);
    expect_bad("double", &t, &["g.ron:8:", "port `lips.in` is connected in two connections"]);
}

#[test]
fn when_node_has_no_path_to_reference_expect_error() {
    // A flow source into a closed end: nothing conducts to the atmosphere.
    let t = r#"(
    nodes: [
        (name: "glottis", kind: {"flow_source": (waveform: Impulse(volume_cm3: 1.0))}),
        (name: "end", kind: {"closed_end": ()}),
    ],
    connections: [["glottis.out", "end.in"]],
)"#;
    expect_bad("floating", t, &["g.ron:6:20:", "no path to the pressure reference", "glottis.out", "end.in"]);
}

#[test]
fn when_probe_target_unknown_expect_error() {
    let t = GOOD.replace(r#"(name: "u", node: "lips", output: "flow")"#, r#"(name: "u", node: "lip", output: "flow"), (name: "v", node: "lips", output: "velocity")"#);
    expect_bad("probe", &t, &["g.ron:9:", "unknown node `lip`", "node `lips` has no output `velocity`; outputs: flow, radiated_pressure, pressure"]);
}

#[test]
fn when_ron_syntax_broken_expect_line_column() {
    let t = GOOD.replace("section_length_cm: 1.0)}),", "section_length_cm: 1.0}),");
    expect_bad("syntax", &t, &["g.ron:5:"]);
}

#[test]
fn when_set_names_unknown_field_expect_valid_fields_listed() {
    let (code, _, err) = cli(&["check", graph_path("vowel_a_tract.ron").to_str().unwrap(), "--set", "tract.area_file=\"x.csv\""]);
    assert_eq!(code, 2);
    assert!(err.contains("has no field `area_file`; valid fields: areas_cm2, section_length_cm, areas_file"), "{err}");
    let (code, _, err) = cli(&["check", graph_path("vowel_a_tract.ron").to_str().unwrap(), "--set", "trakt.areas_file=\"x.csv\""]);
    assert_eq!(code, 2);
    assert!(err.contains("no node `trakt`; nodes: glottis, lips, tract"), "{err}");
}

#[test]
fn when_set_replaces_tract_geometry_expect_new_file_and_lip_area_used() {
    // `--set tract.areas_file=...` replaces whatever geometry the tract had, on
    // every example graph, and the lips follow the new last area.
    let dir = scratch("set_geometry");
    std::fs::write(dir.join("v.csv"), "# two-tube /a/\nlength_cm,area_cm2\n8.0,1.0\n9.0,7.0\n").unwrap();
    let v = format!("\"{}\"", dir.join("v.csv").display());
    let mut graphs: Vec<String> = std::fs::read_dir(repo_root().join("graphs")).unwrap().filter_map(|e| e.ok()).map(|e| e.file_name().to_string_lossy().into_owned()).filter(|n| n.ends_with(".ron")).collect();
    graphs.sort();
    assert!(graphs.len() >= 8);
    // A branched tract (nasal_a, ama) has no one node `tract` to replace.
    graphs.retain(|g| std::fs::read_to_string(graph_path(g)).unwrap().contains(r#"(name: "tract""#));
    for graph in graphs.iter().map(String::as_str) {
        let out = dir.join(graph);
        let (code, _, err) = cli(&["run", graph_path(graph).to_str().unwrap(), "--out", out.to_str().unwrap(), "--duration-s", "0.01", "--set", &format!("tract.areas_file={v}")]);
        assert_eq!(code, 0, "{err}");
        let s: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
        assert!(s["nodes"]["tract"]["geometry_source"].as_str().unwrap().ends_with("v.csv"));
        assert_eq!(s["nodes"]["tract"]["n_sections"], 2);
        assert_eq!(s["nodes"]["lips"]["area_cm2"], 7);
    }
}

#[test]
fn when_simulation_input_bad_at_run_expect_exit_two_not_panic() {
    let (code, _, err) = cli(&["run", graph_path("vowel_a_tract.ron").to_str().unwrap(), "--out", scratch("bad_rate").to_str().unwrap(), "--sample-rate-hz=-5"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("sample_rate_hz") && err.contains("must be > 0"), "{err}");
}

#[test]
fn when_run_would_have_no_steps_or_too_many_expect_exit_two_naming_duration() {
    // 1 ns at 44.1 kHz rounds to 0 steps: a run that would write empty outputs.
    let t = GOOD.replace("(\n    nodes:", "(\n    solver: (sample_rate_hz: 44100.0, duration_s: 1e-9),\n    nodes:");
    expect_bad("no_steps", &t, &["g.ron:3:", "node `solver`", "field `duration_s`", "0 steps", "one step is 2.2675736961451248e-5 s"]);
    // 0.03 s at 1e308 Hz is 3e306 steps: once a capacity-overflow panic.
    let t = GOOD.replace("(\n    nodes:", "(\n    solver: (sample_rate_hz: 1e308, duration_s: 0.03),\n    nodes:");
    expect_bad("too_many_steps", &t, &["g.ron:3:", "field `duration_s`", "3e306 steps", "more than the 4294967296"]);
}

#[test]
fn when_area_table_is_ragged_or_column_ambiguous_expect_exit_two_naming_file_and_line() {
    let dir = scratch("area_table");
    let run = |name: &str, csv: &str, column: &str| {
        let p = dir.join(name);
        std::fs::write(&p, csv).unwrap();
        let v = format!("\"{}{column}\"", p.display());
        let (code, _, err) = cli(&["check", graph_path("vowel_a_tract.ron").to_str().unwrap(), "--set", &format!("tract.areas_file={v}")]);
        assert_eq!(code, 2, "{name}: {err}");
        assert!(err.contains("node `tract`") && err.contains("field `areas_file`") && err.contains(name), "{name}: {err}");
        err
    };
    // A row with a value more than the header: once silently dropped.
    let err = run("ragged.csv", "length_cm,area_cm2\n8.0,1.0\n9.0,7.0,3.0\n", "");
    assert!(err.contains("ragged.csv:3: 3 values, but the header has 2 columns"), "{err}");
    // Two columns answering to `aa`: once the first was taken.
    let err = run("twice.csv", "section,aa(ɑ),aa(a)\n1,1.0,2.0\n2,3.0,4.0\n", "#aa");
    assert!(err.contains("`aa` names more than one column: `aa(ɑ)` (column 2), `aa(a)` (column 3)"), "{err}");
    // The tube's error alone: the lips, which take their area from it, once
    // added that no tube was connected.
    let err = run("empty.csv", "", "");
    assert!(err.contains("empty.csv: empty file") && !err.contains("node `lips`"), "{err}");
}

#[test]
fn when_set_value_has_wrong_type_expect_field_and_assignment_named() {
    let g = graph_path("two_mass_a.ron");
    expect_exit(&["check", g.to_str().unwrap(), "--set", "glottis.mass1_g=(1)"], 2, "error: --set glottis.mass1_g=(1): node `glottis`: field `mass1_g`: `(1)` is not a valid `mass1_g` for `two_mass` (Expected float); expected in g");
    // A --set has no place in the file: the assignment is the location.
    expect_exit(&["check", g.to_str().unwrap(), "--set", "glottis.q=1"], 2, "error: --set glottis.q=1: node `glottis`: field `q`: ");
}

#[test]
fn when_ac_grid_is_too_fine_expect_exit_two_not_an_allocation_abort() {
    // 1e12 Hz in steps of 1 mHz is 1e15 frequencies: once an abort (exit 134).
    let out = scratch("ac_grid");
    expect_exit(&["ac", graph_path("vowel_a_tract.ron").to_str().unwrap(), "--out", out.to_str().unwrap(), "--f-max-hz", "1e12", "--df-hz", "1e-3"], 2, "1e15 frequencies, more than 1000000");
}

#[test]
fn when_plot_or_animate_options_are_out_of_range_expect_exit_two_before_any_run() {
    let (g, r) = (graph_path("vowel_a_tract.ron"), graph_path("ribbon_a.ron"));
    let dir = scratch("view_options");
    let (g, r, dir) = (g.to_str().unwrap(), r.to_str().unwrap(), dir.to_str().unwrap());
    // A window longer than the 0.5 s run was silently shortened to the run.
    expect_exit(&["plot", g, "--out", dir, "--window-ms", "600"], 2, "--window-ms 600 is 26460 samples; it must be 2 to 22050 (the run is 500 ms at 44100 Hz)");
    // Frames and image sizes that once ran unbounded or aborted allocating.
    expect_exit(&["animate", r, "--out", dir, "--frames-per-cycle", "1000000"], 2, "more than 10000 frames");
    expect_exit(&["animate", r, "--out", dir, "--width", "100000"], 2, "must be 200 to 8192 pixels, got 100000 x 600");
}

#[test]
fn when_ac_response_overflows_expect_exit_one_naming_the_frequency_not_a_time() {
    // A last section (and so a lip area) of 1e308 cm² takes the response out of floating-point range.
    let out = scratch("ac_overflow");
    expect_exit(&["ac", graph_path("uniform_tube.ron").to_str().unwrap(), "--out", out.to_str().unwrap(), "--set", "tract.areas_cm2=[5.0, 1e308]"], 1, "AC analysis at 1 Hz: the response is not finite");
}

#[test]
fn when_out_names_an_existing_file_expect_exit_two_before_running() {
    let file = scratch("out_is_file").join("f");
    std::fs::write(&file, "").unwrap();
    expect_exit(&["run", graph_path("vowel_a_tract.ron").to_str().unwrap(), "--out", file.to_str().unwrap()], 2, "is an existing file, not a directory");
}

#[test]
fn when_time_options_given_to_a_command_that_runs_nothing_in_time_expect_exit_two() {
    // ac and animate used to accept and ignore them.
    let (ac_out, animate_out) = (scratch("ac_time"), scratch("animate_time"));
    expect_exit(&["ac", graph_path("vowel_a_tract.ron").to_str().unwrap(), "--out", ac_out.to_str().unwrap(), "--duration-s", "1"], 2, "ac does not use --duration-s");
    expect_exit(&["animate", graph_path("ribbon_a.ron").to_str().unwrap(), "--out", animate_out.to_str().unwrap(), "--sample-rate-hz", "8000"], 2, "animate does not use --sample-rate-hz");
}

#[test]
fn when_graph_has_no_nodes_expect_exit_two_located_for_check_and_run() {
    // It used to run and write a CSV holding only `t_s`.
    let text = "(\n    nodes: [],\n    connections: [],\n)";
    expect_bad("empty_graph", text, &["g.ron:2:5:", "the graph has no nodes"]);
    let dir = scratch("errors_empty_graph_run");
    let p = dir.join("g.ron");
    std::fs::write(&p, text).unwrap();
    let out = dir.join("out");
    expect_exit(&["run", p.to_str().unwrap(), "--out", out.to_str().unwrap()], 2, "the graph has no nodes");
    assert!(!out.join("signals.csv").exists());
}

/// Messages speak the graph's language: the kind's tag, never the Rust type
/// behind it (`FlanaganRadiationSpec`), the field a type error falls in, and
/// no advice meant for developers (`ron::Options::recursion_limit`). Each
/// case printed those before (issue 19 item 8).
#[test]
fn when_a_node_body_is_malformed_expect_the_kind_tag_and_field_not_rust_names() {
    let lips = r#"{"flanagan_radiation": ()}"#;
    for (name, kind, pieces) in [
        ("not_a_struct", r#"{"flanagan_radiation": 5.0}"#, &["node `lips`", "Expected opening `(` for `flanagan_radiation`"][..]),
        ("not_a_number", r#"{"flanagan_radiation": (mic_distance_cm: "far")}"#, &["node `lips`: field `mic_distance_cm`: Expected a number"][..]),
        ("missing_field", r#"{"tube_section": (length_cm: 1.0)}"#, &["missing field `area_cm2` in `tube_section`"][..]),
        ("not_a_variant", r#"{"flow_source": (waveform: 3)}"#, &["field `waveform`: expected a name here"][..]),
    ] {
        let text = GOOD.replace(lips, kind);
        assert_ne!(text, GOOD);
        let (code, err) = check_text(&format!("vocabulary_{name}"), &text);
        assert_eq!(code, 2, "{name}: {err}");
        for p in pieces {
            assert!(err.contains(p), "{name}: expected `{p}` in:\n{err}");
        }
        for internal in ["Spec`", "ron::", "r#"] {
            assert!(!err.contains(internal), "{name}: `{internal}` in:\n{err}");
        }
    }
    // 200 nested lists pass ron's limit of 128 levels.
    let deep = GOOD.replace("areas_cm2: [1.0, 2.0, 3.0]", &format!("areas_cm2: {}{}", "[".repeat(200), "]".repeat(200)));
    let (code, err) = check_text("vocabulary_deep", &deep);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("nested too deeply") && !err.contains("recursion_limit") && !err.contains("serde_stacker"), "{err}");
}

/// GOOD with one control (the tract has 3 sections, hard walls).
fn with_control(control: &str) -> String {
    GOOD.replacen("    probes: [", &format!("    controls: [{control}],\n    probes: ["), 1)
}

#[test]
fn when_a_tract_contour_value_is_bad_expect_exit_two_located_at_its_point() {
    // Each bad point is reported at line 9 (the controls line) with the
    // node, the field and what is wrong; nothing runs.
    // The graph is written to a scratch directory: the table's path is absolute.
    let table = repo_root().join("data/story1996_letalker_44sections.csv").display().to_string();
    let cases: [(&str, String, &[&str]); 6] = [
        ("wrong_length", r#"(path: "tract.areas_cm2", points: [(0.0, [1.0, 2.0, 3.0]), (0.1, [1.0, 2.0])])"#.into(), &["g.ron:9:", "node `tract`", "field `areas_cm2`", "point 2: 2 areas, but the tract has 3 sections", "fixed for the run"]),
        ("negative_area", r#"(path: "tract.areas_cm2", points: [(0.0, [1.0, -2.0, 3.0])])"#.into(), &["g.ron:9:", "field `areas_cm2`", "point 1:", "section 1: area must be >= 0 (0 closes the section), got -2"]),
        ("missing_table", r#"(path: "tract.areas_file", points: [(0.0, "no_such_table.csv#aa")])"#.into(), &["g.ron:9:", "field `areas_file`", "point 1: cannot read", "no_such_table.csv"]),
        ("missing_column", format!(r#"(path: "tract.areas_file", points: [(0.0, "{table}#zz")])"#), &["g.ron:9:", "field `areas_file`", "no column `zz`; columns:"]),
        ("hard_walls", r#"(path: "tract.wall", points: [(0.0, (mass_g_cm2: 1.5, resistance_dyn_s_cm3: 1000.0))])"#.into(), &["g.ron:9:", "field `wall`", "built with hard walls"]),
        ("shapes_the_system", r#"(path: "tract.topology", points: [(0.0, T)])"#.into(), &["g.ron:9:", "field `topology`", "cannot follow a contour: a field that shapes the system"]),
    ];
    for (name, control, pieces) in cases {
        expect_bad(&format!("contour_{name}"), &with_control(&control), pieces);
    }
    // A table of another section count is resampled, not refused.
    let (code, err) = check_text("contour_resampled", &with_control(&format!(r#"(path: "tract.areas_file", points: [(0.0, "{table}#ii")])"#)));
    assert_eq!(code, 0, "{err}");
}

/// A tract that fails to build cannot read its table points: its own
/// problem is reported, and the contour adds no panic (found by the fuzz
/// target: a mutated diphthong_ai.ron panicked on a zero-width contour).
#[test]
fn when_a_tract_fails_to_build_and_has_a_table_contour_expect_exit_two_not_a_panic() {
    let table = repo_root().join("data/story1996_letalker_44sections.csv").display().to_string();
    let text = with_control(&format!(r#"(path: "tract.areas_file", points: [(0.0, "{table}#ii")])"#)).replace("section_length_cm: 1.0", "section_length_cm: -1.0");
    expect_bad("contour_on_unbuilt_tract", &text, &["node `tract`", "section_length_cm"]);
}

/// A negative velopharyngeal port area (issue 20): in the file it is
/// located at the node's line, in a contour at the controls line, and with
/// `--set` named by the option; nothing runs. Zero is a closed port and loads.
#[test]
fn when_a_port_area_is_negative_expect_exit_two_located() {
    let graph = std::fs::read_to_string(graph_path("nasal_a.ron")).unwrap();
    let table = repo_root().join("data").display().to_string();
    // Absolute table paths: the graph is checked from a scratch directory.
    let graph = graph.replace("../data", &table);
    let in_file = graph.replace("area_cm2: 0.3)", "area_cm2: -0.3)");
    let line = graph.lines().position(|l| l.contains(r#"(name: "velum""#)).unwrap() + 1;
    expect_bad("port_area_file", &in_file, &[&format!("g.ron:{line}:"), "node `velum`", "field `area_cm2`", "must be >= 0, got -0.3"]);
    let contour = graph.replacen("    probes: [", "    controls: [(path: \"velum.area_cm2\", points: [(0.0, 0.3), (0.1, -0.2)])],\n    probes: [", 1);
    let controls_line = contour.lines().position(|l| l.contains("controls: [")).unwrap() + 1;
    expect_bad("port_area_contour", &contour, &[&format!("g.ron:{controls_line}:"), "node `velum`", "field `area_cm2`", "point 2", "-0.2"]);
    let nasal = graph_path("nasal_a.ron");
    expect_exit(&["check", nasal.to_str().unwrap(), "--set", "velum.area_cm2=-1.0"], 2, "area_cm2");
    let (code, _, err) = cli(&["check", nasal.to_str().unwrap(), "--set", "velum.area_cm2=0.0"]);
    assert_eq!(code, 0, "a closed port loads: {err}");
}

/// Zero areas a ladder cannot hold (issue 20): two neighbouring closed
/// sections leave the node between them without air, and a closed T section
/// its midpoint; both exit 2 at the tract's field, in the file and in a
/// contour. One closed section in the Π form loads.
#[test]
fn when_closed_sections_leave_a_node_without_air_expect_exit_two_located() {
    let two = GOOD.replace("areas_cm2: [1.0, 2.0, 3.0]", "areas_cm2: [1.0, 0.0, 0.0]");
    expect_bad("zero_pair", &two, &["g.ron:5:50: node `tract`: field `areas_cm2`", "sections 1 and 2: both 0 cm^2", "holds no air"]);
    let t_form = GOOD.replace("section_length_cm: 1.0", "section_length_cm: 1.0, topology: T").replace("[1.0, 2.0, 3.0]", "[1.0, 0.0, 3.0]");
    expect_bad("zero_t", &t_form, &["node `tract`", "field `areas_cm2`", "section 1: a zero area needs topology Pi"]);
    expect_bad("zero_pair_contour", &with_control(r#"(path: "tract.areas_cm2", points: [(0.0, [1.0, 2.0, 3.0]), (0.1, [0.0, 0.0, 3.0])])"#), &["g.ron:9:", "field `areas_cm2`", "point 2", "sections 0 and 1: both 0 cm^2"]);
    let (code, err) = check_text("zero_one", &GOOD.replace("[1.0, 2.0, 3.0]", "[1.0, 0.0, 3.0]"));
    assert_eq!(code, 0, "{err}");
}

/// A contour that closes the last section under a radiation load that takes
/// its area from it would leave the lip junction without any element: the
/// run stops with exit 2 naming the load and the tube (issue 20).
#[test]
fn when_a_contour_closes_the_end_a_load_follows_expect_exit_two_naming_both() {
    let text = with_control(r#"(path: "tract.areas_cm2", points: [(0.0, [1.0, 2.0, 3.0]), (0.001, [1.0, 2.0, 0.0])])"#);
    let dir = scratch("errors_closed_end");
    let p = dir.join("g.ron");
    std::fs::write(&p, &text).unwrap();
    let out = dir.join("out");
    expect_exit(&["run", p.to_str().unwrap(), "--out", out.to_str().unwrap(), "--duration-s", "0.01"], 2, "node `lips`: port `in` takes its area from `tract`, which a contour closed to 0 cm^2");
}

/// fricative_s.ron with its relative data paths made absolute, so a variant
/// of it can be checked from a scratch directory.
fn fricative_text() -> String {
    let data = repo_root().join("data").display().to_string();
    std::fs::read_to_string(graph_path("fricative_s.ron")).unwrap().replace("../data", &data)
}

#[test]
fn when_a_noise_node_has_no_flow_through_it_expect_exit_two_naming_node_and_junction() {
    // A second noise node hung from the lips' junction into a closed end:
    // nothing else at `noise2.out` conducts, so no flow can run through it.
    let text = fricative_text()
        .replace(
            r#"(name: "lips", kind: {"flanagan_radiation": (mic_distance_cm: 25.0)}),"#,
            r#"(name: "lips", kind: {"flanagan_radiation": (mic_distance_cm: 25.0)}),
        (name: "end", kind: {"closed_end": ()}),
        (name: "noise2", kind: {"turbulence_noise": (constriction_area_cm2: 0.1)}),"#,
        )
        .replace(r#"["tract.out", "lips.in"],"#, r#"["tract.out", "lips.in", "noise2.in"], ["noise2.out", "end.in"],"#);
    // The node's line (32 of the file, where noise2 is declared) and its column.
    expect_bad("noise_without_flow", &text, &["g.ron:32:", "node `noise2`", "no flow can run through the noise source", "`noise2.out`"]);
    // The same node in series with the flow loads.
    let (code, err) = check_text("noise_with_flow", &fricative_text());
    assert_eq!(code, 0, "{err}");
}

#[test]
fn when_a_noise_seed_is_outside_u64_expect_exit_two_located_at_the_field() {
    // seed is a u64: −1 and 2^64 are refused at the field, in the file and on the command line.
    for bad in ["-1", "18446744073709551616"] {
        let text = fricative_text().replace("seed: 1)", &format!("seed: {bad})"));
        expect_bad(&format!("seed_{}", bad.len()), &text, &["g.ron:28:", "node `noise`", "field `seed`", "out of bounds"]);
        let set = format!("noise.seed={bad}");
        expect_exit(&["check", graph_path("fricative_s.ron").to_str().unwrap(), "--set", &set], 2, "field `seed`");
    }
    // The largest u64 is a seed.
    let text = fricative_text().replace("seed: 1)", "seed: 18446744073709551615)");
    let (code, err) = check_text("seed_max", &text);
    assert_eq!(code, 0, "{err}");
}

/// Perturbation generators (`generators:` of a control): each bad one is
/// reported at its place on line 9 with the node and the field, and nothing runs.
#[test]
fn when_a_generator_is_on_a_non_numeric_field_or_out_of_range_expect_exit_two_located() {
    let cases: [(&str, &str, &[&str]); 6] = [
        // A field of three areas: generators scale one number.
        ("generator_on_areas", r#"(path: "tract.areas_cm2", generators: [Shimmer(percent: 1.0, seed: 1, period_s: 0.01)])"#, &["g.ron:9:", "node `tract`", "field `areas_cm2`", "multiply a field of one number; `areas_cm2` takes 3 numbers"]),
        // A waveform is a choice of form: no contour, no generator.
        ("generator_on_waveform", r#"(path: "glottis.waveform", generators: [Flutter(amplitude_percent: 25.0)])"#, &["g.ron:9:", "node `glottis`", "field `waveform`", "cannot follow a contour"]),
        // Column 63: the generator itself (15 columns of `    controls: [` and 47 of the control before it).
        ("negative_percent", r#"(path: "glottis.amplitude_scale", generators: [Shimmer(percent: -1.0, seed: 1, period_s: 0.01)])"#, &["g.ron:9:63:", "field `amplitude_scale`", "Shimmer: `percent` must be from 0 to 10, got -1"]),
        ("jitter_without_cycle", r#"(path: "glottis.amplitude_scale", generators: [Jitter(percent: 1.0, seed: 1)])"#, &["g.ron:9:", "Jitter on `amplitude_scale` (-) needs `period_s`"]),
        ("two_shimmers", r#"(path: "glottis.amplitude_scale", generators: [Shimmer(percent: 1.0, seed: 1, period_s: 0.01), Shimmer(percent: 2.0, seed: 2, period_s: 0.01)])"#, &["g.ron:9:", "a second Shimmer on `amplitude_scale`"]),
        ("unknown_generator", r#"(path: "glottis.amplitude_scale", generators: [Wobble(percent: 1.0)])"#, &["g.ron:9:", "a generator is Flutter(amplitude_percent: …)", "Wobble"]),
    ];
    for (name, control, pieces) in cases {
        expect_bad(&format!("generator_{name}"), &with_control(control), pieces);
    }
    // Generators without points multiply the field's own value: a valid graph.
    let (code, err) = check_text("generator_ok", &with_control(r#"(path: "glottis.amplitude_scale", generators: [Shimmer(percent: 1.0, seed: 1, period_s: 0.01)])"#));
    assert_eq!(code, 0, "{err}");
}
