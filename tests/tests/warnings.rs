//! Issue 19 item 8: values outside the physiological range a kind declares
//! (`#[param(typical = between(…))]`) and unlikely solver settings load with
//! a located warning on stderr and in summary.json's `warnings`, never a
//! refusal. Before this, an area of 500 cm² or a sample rate of 44.1 Hz
//! (22 steps) ran without a word.

use phonate_tests::*;

/// A 3-section tract whose middle AREA is replaced; 8 kHz, 20 ms (160 steps,
/// above the 100-step warning).
const GRAPH: &str = r#"#![enable(implicit_some)]
(
    solver: (sample_rate_hz: 8000.0, duration_s: 0.02),
    nodes: [
        (name: "glottis", kind: {"flow_source": (waveform: Impulse(volume_cm3: 1.0))}),
        (name: "tract", kind: {"area_function": (areas_cm2: [1.0, AREA, 3.0], section_length_cm: 1.0)}),
        (name: "lips", kind: {"flanagan_radiation": ()}),
    ],
    connections: [["glottis.out", "tract.in"], ["tract.out", "lips.in"]],
    probes: [(name: "speech", node: "lips", output: "radiated_pressure")],
)"#;

fn write(name: &str, area: &str) -> (std::path::PathBuf, std::path::PathBuf) {
    let dir = scratch(&format!("warnings_{name}"));
    let p = dir.join("g.ron");
    std::fs::write(&p, GRAPH.replace("AREA", area)).unwrap();
    (p, dir)
}

fn summary_warnings(out: &std::path::Path) -> Vec<String> {
    let s: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    s["warnings"].as_array().expect("summary.json has a `warnings` array").iter().map(|w| w.as_str().unwrap().to_string()).collect()
}

/// 500 cm² is 25 times Fant's (1960) largest quantised tract area, 16 cm²
/// (REFERENCE.md §8), outside the declared 0 to 20: accepted, warned at the
/// field (line 6, column 50 is `areas_cm2`), in check and in run.
#[test]
fn when_a_tract_area_is_500_cm2_expect_a_located_warning_and_exit_zero() {
    let (g, dir) = write("area", "500.0");
    let expected = "g.ron:6:50: node `tract`: field `areas_cm2`: 1 of 3 values is outside the typical range 0 to 20 cm^2 (the first: element 1, 500 cm^2)";
    let (code, out, err) = cli(&["check", g.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    assert!(err.lines().any(|l| l.starts_with("warning: ") && l.contains(expected)), "{err}");
    assert!(out.contains("1 warning"), "{out}");
    let o = dir.join("out");
    let (code, _, err) = cli(&["run", g.to_str().unwrap(), "--out", o.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    assert!(err.lines().any(|l| l.starts_with("warning: ") && l.contains(expected)), "{err}");
    let w = summary_warnings(&o);
    assert_eq!(w.len(), 1, "{w:?}");
    assert!(w[0].contains(expected), "{w:?}");
}

/// The same range holds for the areas of a table the graph names: the
/// warning is at `areas_file` (line 6, column 50).
#[test]
fn when_an_area_table_holds_500_cm2_expect_a_warning_at_areas_file() {
    let dir = scratch("warnings_table");
    std::fs::write(dir.join("areas.csv"), "# a test table\nsection,area_cm2\n1,1.0\n2,500.0\n3,3.0\n4,600.0\n").unwrap();
    let p = dir.join("g.ron");
    std::fs::write(&p, GRAPH.replace("areas_cm2: [1.0, AREA, 3.0], section_length_cm: 1.0", "areas_file: \"areas.csv#area_cm2\"")).unwrap();
    let expected = "g.ron:6:50: node `tract`: field `areas_file`: 2 of 4 areas of the table are outside the typical range 0 to 20 cm^2 (the first: section 2, 500 cm^2)";
    let (code, _, err) = cli(&["check", p.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    assert!(err.lines().any(|l| l.starts_with("warning: ") && l.contains(expected)), "{err}");
}

/// A typical graph: no warning, and summary.json's `warnings` is empty.
#[test]
fn when_values_are_typical_expect_no_warning_and_an_empty_list() {
    let (g, dir) = write("none", "2.0");
    let o = dir.join("out");
    let (code, _, err) = cli(&["run", g.to_str().unwrap(), "--out", o.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    assert!(!err.contains("warning"), "{err}");
    assert!(summary_warnings(&o).is_empty());
}

/// 44.1 Hz for 0.5 s is 0.5 · 44.1 = 22.05 → 22 steps, and its Nyquist
/// limit 22.05 Hz: both warnings, located at the command-line options.
#[test]
fn when_the_sample_rate_is_44_hz_expect_rate_and_step_warnings() {
    let (g, _) = write("rate", "2.0");
    let (code, _, err) = cli(&["check", g.to_str().unwrap(), "--sample-rate-hz", "44.1", "--duration-s", "0.5"]);
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("warning: --sample-rate-hz: 44.1 Hz is below 8000 Hz: the tract's resonances above 22.05 Hz alias"), "{err}");
    assert!(err.contains("warning: --duration-s: 0.5 s at 44.1 Hz is 22 steps, fewer than 100"), "{err}");
}

/// A value given with --set is warned at the --set: a microphone at 1e-308
/// cm is inside the mouth, where the far-field formula does not hold.
#[test]
fn when_a_set_value_is_atypical_expect_the_warning_at_the_set() {
    let (g, _) = write("set", "2.0");
    let (code, _, err) = cli(&["check", g.to_str().unwrap(), "--set", "lips.mic_distance_cm=1e-308"]);
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("warning: --set lips.mic_distance_cm=1e-308: node `lips`: field `mic_distance_cm`: 1e-308 cm is outside the typical range 1 to 1000 cm"), "{err}");
}

/// Every bundled graph is typical (their values come from the cited papers).
#[test]
fn when_checking_bundled_graphs_expect_no_warning() {
    for e in std::fs::read_dir(repo_root().join("graphs")).unwrap() {
        let p = e.unwrap().path();
        if p.extension().is_some_and(|x| x == "ron") {
            let (code, _, err) = cli(&["check", p.to_str().unwrap()]);
            assert_eq!(code, 0, "{p:?}: {err}");
            assert!(!err.contains("warning"), "{p:?}: {err}");
        }
    }
}

/// `phonate nodes --json` carries the declared range: area_function's areas
/// are typical from 0 to 20 cm², the lung pressure from 0 to 40 cm H2O.
#[test]
fn when_listing_nodes_expect_the_typical_ranges() {
    let (code, out, _) = cli(&["nodes", "--json"]);
    assert_eq!(code, 0);
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    let field = |kind: &str, name: &str| -> serde_json::Value {
        let k = v["nodes"].as_array().unwrap().iter().find(|k| k["kind"] == kind).unwrap();
        k["fields"].as_array().unwrap().iter().find(|f| f["name"] == name).unwrap()["typical"].clone()
    };
    assert_eq!(field("area_function", "areas_cm2"), serde_json::json!([0.0, 20.0]));
    assert_eq!(field("pressure_source", "pressure_cmh2o"), serde_json::json!([0.0, 40.0]));
    assert_eq!(field("area_function", "section_length_cm"), serde_json::Value::Null);
}
