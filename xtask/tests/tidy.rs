//! The repository rules of `cargo xtask tidy` hold.

#[test]
fn when_checking_repository_rules_expect_no_problem() {
    let problems = xtask::tidy::check(&xtask::repo_root());
    assert!(problems.is_empty(), "run `cargo xtask tidy`:\n{}", problems.join("\n"));
}

#[test]
fn when_scanning_sources_expect_this_crate_and_the_graphs_found() {
    let root = xtask::repo_root();
    let sources = xtask::tidy::rust_sources(&root);
    assert!(sources.iter().any(|p| p.ends_with("xtask/src/tidy.rs")));
    assert!(!sources.iter().any(|p| p.components().any(|c| c.as_os_str() == "target")));
    assert!(xtask::tidy::graph_files(&root).iter().any(|p| p.ends_with("graphs/vowel_a_tract.ron")));
}
