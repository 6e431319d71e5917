//! The stock binary, given a graph with a kind it does not contain (the
//! custom-node example's resonator), says how a custom kind gets in: it is
//! linked into a binary, not loaded at run time.

use std::process::Command;

#[test]
fn when_stock_binary_meets_a_custom_kind_expect_exit_two_saying_how_kinds_are_linked() {
    let repo = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).parent().and_then(std::path::Path::parent).unwrap();
    let graph = repo.join("examples/custom-node/graphs/side_branch.ron");
    let out = Command::new(env!("CARGO_BIN_EXE_phonate")).arg("check").arg(&graph).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    for part in ["side_branch.ron:", "unknown node kind `helmholtz_resonator`", "known kinds:", "linked, not loaded", "phonate_cli::main_with", "examples/custom-node"] {
        assert!(err.contains(part), "`{part}` missing from:\n{err}");
    }
}
