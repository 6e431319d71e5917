//! Validation grows linearly with the size of the graph: a graph of 100 000
//! duplicated connections is refused by `check` with one located message per
//! duplicate (locating each used to rescan the text before it, which made
//! this take minutes; it now takes under a second in release).

use phonate_tests::*;

#[test]
fn when_a_connection_is_repeated_100_000_times_expect_each_repeat_reported_with_its_line() {
    let text = std::fs::read_to_string(graph_path("vowel_a_tract.ron")).unwrap().replace("../data/", &format!("{}/data/", repo_root().display()));
    let first = "        [\"tract.out\", \"lips.in\"],\n";
    assert!(text.contains(first));
    let n = 100_000;
    let text = text.replacen(first, &format!("{first}{}", "        [\"glottis.out\", \"tract.in\"],\n".repeat(n)), 1);
    let p = scratch("validation_scale").join("g.ron");
    std::fs::write(&p, &text).unwrap();
    let (code, _, err) = cli(&["check", p.to_str().unwrap()]);
    assert_eq!(code, 2);
    assert_eq!(err.matches("port `glottis.out` is connected in two connections").count(), n, "{}", &err[..err.len().min(2000)]);
    assert_eq!(err.matches("port `tract.in` is connected in two connections").count(), n);
    // The last repeat is located on its own line (the original connection is line 21, the repeats follow).
    let last_line = text[..text.rfind("[\"glottis.out\"").unwrap()].matches('\n').count() + 1;
    assert!(err.contains(&format!("g.ron:{last_line}:10: node `glottis`")), "last repeat not at line {last_line}");
}
