//! summary.json's per-node facts are typed: numbers are JSON numbers,
//! booleans JSON booleans, lists of numbers arrays, the rest strings.

use phonate_cli::commands::run::typed_fact;
use phonate_tests::{cli, graph_path, scratch};
use serde_json::{json, Value};

#[test]
fn when_vowel_a_tract_runs_expect_numeric_facts_as_json_numbers() {
    let out = scratch("summary_facts_vowel_a");
    let (code, _, err) = cli(&["run", graph_path("vowel_a_tract.ron").to_str().unwrap(), "--out", out.to_str().unwrap(), "--duration-s", "0.05"]);
    assert_eq!(code, 0, "{err}");
    let s: Value = serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let (tract, lips) = (&s["nodes"]["tract"], &s["nodes"]["lips"]);
    assert!(lips["area_cm2"].is_f64() || lips["area_cm2"].is_i64(), "lips area_cm2: {}", lips["area_cm2"]);
    assert!(lips["area_cm2"].as_f64().unwrap() > 0.0);
    assert!(lips["r_dyn_s_cm5"].is_number() && lips["l_g_cm4"].is_number(), "{lips}");
    assert!(tract["n_sections"].is_u64(), "n_sections: {}", tract["n_sections"]);
    assert!(tract["length_cm"].as_f64().unwrap() > 10.0, "length_cm: {}", tract["length_cm"]);
    assert!(tract["geometry_source"].is_string());
}

#[test]
fn when_fact_reads_as_bool_or_list_expect_that_json_type() {
    assert_eq!(typed_fact("true"), json!(true));
    assert_eq!(typed_fact("false"), json!(false));
    assert_eq!(typed_fact("5.0273"), json!(5.0273));
    assert_eq!(typed_fact("44"), json!(44));
    assert_eq!(typed_fact("[0.125, 0.025]"), json!([0.125, 0.025]));
    assert_eq!(typed_fact("[]"), json!([]));
    // Not numbers: stay strings.
    assert_eq!(typed_fact("4 x 8"), json!("4 x 8"));
    assert_eq!(typed_fact("NaN"), json!("NaN"));
    assert_eq!(typed_fact("data/a.csv#ii"), json!("data/a.csv#ii"));
    assert_eq!(typed_fact("[a, 1]"), json!("[a, 1]"));
}
