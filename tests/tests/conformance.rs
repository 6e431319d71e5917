//! The registry gate: every registered node kind passes every conformance
//! check of phonate-testkit on its own RON example. A kind added later (a new
//! glottis, a radiation load) is picked up automatically; the failure message
//! names each kind and check that fails.

use phonate_testkit::{check_all, Config};
use phonate_tests::repo_root;

phonate_testkit::install_counting_allocator!();

#[test]
fn when_checking_every_registered_kind_expect_all_conformance_checks_pass() {
    phonate_nodes::link();
    // Examples resolve relative paths against graphs/, as a graph file would.
    let cfg = Config { base_dir: repo_root().join("graphs"), ..Config::default() };
    let kinds = phonate_core::params::registered();
    assert!(kinds.len() >= 11, "expected the standard kinds, found {}", kinds.len());
    let mut failures = Vec::new();
    for info in &kinds {
        let report = check_all(info, &cfg, Some(&phonate_testkit::counting::allocations_on_this_thread));
        print!("{report}");
        failures.extend(report.failures().into_iter().map(|e| e.to_string()));
    }
    assert!(failures.is_empty(), "{} conformance failure(s):\n{}", failures.len(), failures.join("\n"));
}
