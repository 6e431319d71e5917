//! "Did you mean": a misspelled node kind, field (in the file and in `--set`),
//! node name (in connections, probes, `--set`), port or output gets the
//! nearest valid name appended to its message, and a name near nothing gets none.

use phonate_tests::*;

/// vowel_a_tract.ron with `from` replaced by `to`, checked with `extra` arguments.
fn check_broken(name: &str, from: &str, to: &str, extra: &[&str]) -> (i32, String) {
    let text = std::fs::read_to_string(graph_path("vowel_a_tract.ron")).unwrap();
    assert!(text.contains(from), "{from} not in the graph");
    let text = text.replacen(from, to, 1).replace("../data/", &format!("{}/data/", repo_root().display()));
    let p = scratch(&format!("suggest_{name}")).join("g.ron");
    std::fs::write(&p, text).unwrap();
    let mut args = vec!["check", p.to_str().unwrap()];
    args.extend_from_slice(extra);
    let (code, _, err) = cli(&args);
    (code, err)
}

fn expect_hint(name: &str, from: &str, to: &str, extra: &[&str], pieces: &[&str]) {
    let (code, err) = check_broken(name, from, to, extra);
    assert_eq!(code, 2, "{name}: {err}");
    for p in pieces {
        assert!(err.contains(p), "{name}: expected `{p}` in:\n{err}");
    }
}

#[test]
fn when_graph_is_unbroken_expect_check_passes() {
    let (code, err) = check_broken("unbroken", "tract", "tract", &[]);
    assert_eq!(code, 0, "{err}");
}

#[test]
fn when_node_kind_misspelled_expect_the_kind_suggested() {
    expect_hint("kind", "\"flanagan_radiation\"", "\"flanagan_radation\"", &[], &["unknown node kind `flanagan_radation`", "; did you mean `flanagan_radiation`?"]);
}

#[test]
fn when_field_misspelled_in_a_node_body_expect_the_field_suggested() {
    expect_hint("body_field", "mic_distance_cm:", "mic_distanse_cm:", &[], &["mic_distanse_cm", "; did you mean `mic_distance_cm`?"]);
}

#[test]
fn when_field_misspelled_in_set_expect_the_field_suggested() {
    expect_hint("set_field", "tract", "tract", &["--set", "lips.mic_distance=30.0"], &["has no field `mic_distance`", "; did you mean `mic_distance_cm`?"]);
}

#[test]
fn when_node_misspelled_in_set_expect_the_node_suggested() {
    expect_hint("set_node", "tract", "tract", &["--set", "lisp.mic_distance_cm=30.0"], &["no node `lisp`", "; did you mean `lips`?"]);
}

#[test]
fn when_node_misspelled_in_a_connection_expect_the_node_suggested() {
    expect_hint("conn_node", "\"tract.out\"", "\"tarct.out\"", &[], &["unknown node `tarct`", "; did you mean `tract`?"]);
}

#[test]
fn when_port_misspelled_expect_the_port_suggested() {
    expect_hint("port", "\"lips.in\"", "\"lips.inn\"", &[], &["has no port `inn`", "; did you mean `in`?"]);
}

#[test]
fn when_node_misspelled_in_a_probe_expect_the_node_suggested() {
    expect_hint("probe_node", "node: \"glottis\"", "node: \"glotis\"", &[], &["unknown node `glotis`", "; did you mean `glottis`?"]);
}

#[test]
fn when_output_misspelled_in_a_probe_expect_the_output_suggested() {
    expect_hint("probe_output", "\"radiated_pressure\"", "\"radiated_presure\"", &[], &["no output `radiated_presure`", "; did you mean `radiated_pressure`?"]);
}

#[test]
fn when_name_is_near_nothing_expect_no_suggestion() {
    let (code, err) = check_broken("far", "\"tract.out\"", "\"zzzzzzzz.out\"", &[]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("unknown node `zzzzzzzz`") && !err.contains("did you mean"), "{err}");
}

#[test]
fn when_variant_misspelled_in_a_node_body_expect_the_variant_suggested() {
    expect_hint("variant", "PulseTrain(", "PulseTrian(", &[], &["PulseTrian", "; did you mean `PulseTrain`?"]);
}

/// f0_glide.ron with its tension contour's path replaced.
fn check_control_path(name: &str, path: &str) -> (i32, String) {
    let text = std::fs::read_to_string(graph_path("f0_glide.ron")).unwrap();
    let from = "(path: \"glottis.tension_q\"";
    assert!(text.contains(from));
    let text = text.replacen(from, &format!("(path: \"{path}\""), 1).replace("../data/", &format!("{}/data/", repo_root().display()));
    let p = scratch(&format!("suggest_control_{name}")).join("g.ron");
    std::fs::write(&p, text).unwrap();
    let (code, _, err) = cli(&["check", p.to_str().unwrap()]);
    (code, err)
}

/// A `controls:` path gets the same hints as `--set`: the nearest node and
/// field, and for a field that cannot follow a contour the fields that can
/// (two_mass declares `varies` on its masses, rest areas and tension Q).
#[test]
fn when_a_control_path_is_misspelled_or_fixed_expect_the_hint_or_the_fields_that_can_vary() {
    for (name, path, pieces) in [
        ("node", "glotis.tension_q", &["no node `glotis`", "; did you mean `glottis`?"][..]),
        ("field", "glottis.tension", &["has no field `tension`", "; did you mean `tension_q`?"][..]),
        ("fixed", "glottis.length_cm", &["`length_cm` cannot follow a contour", "fields of `two_mass` that can: ", "tension_q"][..]),
    ] {
        let (code, err) = check_control_path(name, path);
        assert_eq!(code, 2, "{name}: {err}");
        for p in pieces {
            assert!(err.contains(p), "{name}: expected `{p}` in:\n{err}");
        }
    }
}
