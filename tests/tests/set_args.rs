//! `--set` arguments as a shell delivers them: a bare string value (the
//! quotes eaten) works, and a value the field does not take is reported at
//! the `--set` argument, with ranges sent to `sweep`.

use phonate_tests::{cli, graph_path, repo_root, scratch};

/// The README's table, absolute (a test's working directory is tests/).
fn table() -> String {
    repo_root().join("data/story1996_letalker_44sections.csv").display().to_string()
}

/// Probe samples of a run (signals.csv) with one `--set`.
fn run_with(name: &str, set: &str) -> (i32, String, String) {
    let out = scratch(name);
    let (code, _, err) = cli(&["run", graph_path("vowel_a_tract.ron").to_str().unwrap(), "--out", out.to_str().unwrap(), "--duration-s", "0.02", "--set", set]);
    let csv = if code == 0 { std::fs::read_to_string(out.join("signals.csv")).unwrap() } else { String::new() };
    (code, csv, err)
}

#[test]
fn when_string_field_set_bare_expect_same_run_as_quoted() {
    let (qc, quoted, qerr) = run_with("set_args_quoted", &format!("tract.areas_file=\"{}#ii\"", table()));
    assert_eq!(qc, 0, "{qerr}");
    let (bc, bare, berr) = run_with("set_args_bare", &format!("tract.areas_file={}#ii", table()));
    assert_eq!(bc, 0, "{berr}");
    assert!(quoted.lines().count() > 100);
    assert_eq!(bare, quoted, "the bare path must give the same samples as the quoted one");
}

#[test]
fn when_string_field_set_bare_expect_same_ac_as_quoted() {
    let ac = |set: &str| {
        let out = scratch(if set.contains('"') { "set_args_ac_q" } else { "set_args_ac_b" });
        let (code, _, err) = cli(&["ac", graph_path("vowel_a_tract.ron").to_str().unwrap(), "--out", out.to_str().unwrap(), "--set", set]);
        assert_eq!(code, 0, "{err}");
        let mut files: Vec<_> = std::fs::read_dir(&out).unwrap().map(|e| e.unwrap().path()).filter(|p| p.extension().is_some_and(|x| x == "csv")).collect();
        files.sort();
        files.iter().map(|f| std::fs::read_to_string(f).unwrap()).collect::<Vec<_>>()
    };
    let q = ac(&format!("tract.areas_file=\"{}#ii\"", table()));
    assert!(!q.is_empty());
    assert_eq!(ac(&format!("tract.areas_file={}#ii", table())), q);
}

#[test]
fn when_range_given_to_run_set_expect_exit_2_pointing_at_sweep() {
    let out = scratch("set_args_range");
    let (code, _, err) =
        cli(&["run", graph_path("one_mass_a.ron").to_str().unwrap(), "--out", out.to_str().unwrap(), "--duration-s", "0.01", "--set", "glottis.tension_q=1:2:0.5"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("sweep"), "{err}");
    assert!(err.contains("--set glottis.tension_q=1:2:0.5"), "{err}");
    assert!(!err.contains("one_mass_a.ron:"), "the message points at the argument, not into the graph: {err}");
}

#[test]
fn when_garbage_value_set_expect_the_argument_named_with_what_was_expected() {
    let out = scratch("set_args_garbage");
    let (code, _, err) = cli(&["run", graph_path("one_mass_a.ron").to_str().unwrap(), "--out", out.to_str().unwrap(), "--duration-s", "0.01", "--set", "glottis.tension_q=fast"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("--set glottis.tension_q=fast"), "{err}");
    assert!(err.contains("expected"), "{err}");
    assert!(!err.contains("one_mass_a.ron:"), "{err}");
}
