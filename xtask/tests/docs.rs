//! docs/nodes.md is generated from the node registry; it must match what
//! `cargo xtask docs` would write now, and cover every registered kind.

#[test]
fn when_regenerating_nodes_markdown_expect_committed_file_identical() {
    let fresh = xtask::nodes_markdown();
    let committed = std::fs::read_to_string(xtask::nodes_md_path()).unwrap_or_default();
    if fresh != committed {
        let line = fresh.lines().zip(committed.lines()).position(|(a, b)| a != b).map_or(fresh.lines().count().min(committed.lines().count()) + 1, |i| i + 1);
        panic!("docs/nodes.md is stale (first difference at line {line}); regenerate it with `{}` and commit it", xtask::DOCS_COMMAND);
    }
}

#[test]
fn when_listing_registered_kinds_expect_each_with_a_section_and_example() {
    let md = xtask::nodes_markdown();
    for k in phonate_core::params::registered() {
        assert!(md.contains(&format!("\n## `{}`\n", k.kind)), "no section for `{}`", k.kind);
        assert!(md.contains(k.example.trim()), "no example for `{}`", k.kind);
        for p in k.params {
            assert!(md.contains(&format!("| `{}` |", p.name)), "`{}` lacks field `{}`", k.kind, p.name);
        }
    }
}
