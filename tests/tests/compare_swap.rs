//! `phonate compare --swap NODE=KIND(FIELD: VALUE, …)`: a swap item that sets
//! fields reaches a variant, here the Titze (1984) ribbon of
//! `graphs/ribbon_titze_a.ron` from `graphs/ribbon_a.ron`.

use phonate_tests::{cli, repo_root, scratch};

/// The Titze (1984) item that turns ribbon_a's glottis into ribbon_titze_a's
/// (the two graphs differ in these three fields; `variant` removes the φ fields).
const TITZE_ITEM: &str = "ribbon_glottis(variant: Titze1984(qb: 0.0, qp: 0.2), qs: 0.0, xi_m_cm: 0.12)";

fn json(path: &std::path::Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

#[test]
fn when_swap_item_sets_the_titze_variant_expect_the_voice_of_ribbon_titze_a() {
    let r = repo_root();
    let dir = scratch("compare-swap-titze");
    let swap = format!("glottis=ribbon_glottis,{TITZE_ITEM}");
    // 0.3 s: ribbon_titze_a's own duration, so both measure the same steady half.
    let (code, out, err) = cli(&["compare", r.join("graphs/ribbon_a.ron").to_str().unwrap(), "--swap", &swap, "--transient-s", "0.3", "--out", dir.to_str().unwrap()]);
    assert_eq!(code, 0, "{out}{err}");
    let j = json(&dir.join("compare.json"));
    let g = j["graphs"].as_array().unwrap();
    assert_eq!(g.len(), 2, "one entry per item (the comma inside the item does not split it)");
    // The labels and the swap entry name the variant.
    assert_eq!(g[1]["label"], format!("ribbon_a[glottis={TITZE_ITEM}]"));
    assert!(out.contains(&format!("ribbon_a[glottis={TITZE_ITEM}]:")), "{out}");
    assert_eq!(g[1]["swap"]["kind"], "ribbon_glottis");
    assert_eq!(g[1]["swap"]["fields"]["variant"], "Titze1984(qb: 0.0, qp: 0.2)");
    assert!(g[0]["swap"].get("fields").is_none(), "a plain kind item has no fields: {}", g[0]["swap"]);

    // The reference: a direct run of graphs/ribbon_titze_a.ron.
    let direct = scratch("compare-swap-titze-direct");
    let (code, _, err) = cli(&["run", r.join("graphs/ribbon_titze_a.ron").to_str().unwrap(), "--out", direct.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    let want = json(&direct.join("summary.json"))["voice"].clone();
    for key in ["f0_hz", "open_quotient", "speed_quotient", "peak_flow_cm3_s", "max_flow_declination", "min_flow_cm3_s"] {
        let (got, want) = (g[1]["voice"][key].as_f64().unwrap(), want[key].as_f64().unwrap());
        // The same circuit at the same rate and duration (only the node text's
        // field order differs), so the same samples: equal to rounding.
        assert!((got - want).abs() <= 1e-12 * want.abs(), "{key}: compare {got} against run {want}");
    }
    // And the variant took effect: the Childers-Wu entry's pulse differs
    // (open quotient 0.314 against 0.289, speed quotient 1.65 against 2.07).
    let sq = |i: usize| g[i]["voice"]["speed_quotient"].as_f64().unwrap();
    assert!((sq(0) - sq(1)).abs() > 0.3, "{} vs {}", sq(0), sq(1));
}

#[test]
fn when_swap_item_is_malformed_or_sets_a_bad_field_expect_exit_2_and_a_clear_message() {
    let g = repo_root().join("graphs/ribbon_a.ron");
    let dir = scratch("compare-swap-bad");
    for (swap, pieces) in [
        ("glottis=ribbon_glottis(variant: Titze1984(qb: 0.0, qp: 0.2)", &["unbalanced brackets", "KIND(FIELD: VALUE, …)"][..]),
        ("glottis=ribbon_glottis(qs 0.0)", &["item `ribbon_glottis(qs 0.0)`", "`qs 0.0` is not FIELD: VALUE"][..]),
        ("glottis=ribbon_glottis(qs: 0.0, qs: 0.1)", &["field `qs` is given twice"][..]),
        ("glottis=ribbon_glottis(qs: 0.0)x", &["the fields must close the item"][..]),
        ("glottis=(qs: 0.0)", &["no kind before `(`"][..]),
        (
            "glottis=ribbon_glottis(bogus_field: 1.0)",
            &["--swap glottis=ribbon_glottis(bogus_field: 1.0) (its fields applied as --set glottis.bogus_field=1.0)", "node `glottis`", "has no field `bogus_field`; valid fields:", "variant"][..],
        ),
        ("glottis=ribbon_glottis(variant: Titze1985)", &["--swap glottis=ribbon_glottis(variant: Titze1985)", "node `glottis`", "field `variant`"][..]),
        ("glottis=bogus_glottis(qs: 0.0)", &["--swap glottis=bogus_glottis(qs: 0.0)", "unknown node kind `bogus_glottis`"][..]),
    ] {
        let (code, _, err) = cli(&["compare", g.to_str().unwrap(), "--swap", swap, "--out", dir.to_str().unwrap()]);
        assert_eq!(code, 2, "{swap}: {err}");
        for p in pieces {
            assert!(err.contains(p), "{swap}: `{p}` missing from:\n{err}");
        }
    }
}
