//! The tasks behind `cargo xtask` as library functions, so the tests of this
//! crate check exactly what the commands write: `docs/nodes.md`
//! ([`nodes_markdown`]), golden summaries ([`golden`]), repository rules
//! ([`tidy`]) and documentation figures ([`figures`]).

pub mod figures;
pub mod golden;
pub mod tidy;

use std::path::{Path, PathBuf};

/// The repository root (xtask lives in `xtask/`).
pub fn repo_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().expect("xtask is one level below the root").to_path_buf()
}

/// The committed reference page of node kinds.
pub fn nodes_md_path() -> PathBuf {
    repo_root().join("docs").join("nodes.md")
}

/// `docs/nodes.md` as generated now from the registry of the `phonate` binary.
pub fn nodes_markdown() -> String {
    phonate_nodes::link();
    phonate_cli::commands::nodes::markdown()
}

/// The command that regenerates `docs/nodes.md`.
pub const DOCS_COMMAND: &str = "cargo xtask docs";

/// Every `*.ron` graph in `graphs/`, sorted.
pub fn example_graphs() -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(repo_root().join("graphs"))
        .map(|d| d.filter_map(|e| e.ok().map(|e| e.path())).filter(|p| p.extension().and_then(|e| e.to_str()) == Some("ron")).collect())
        .unwrap_or_default();
    v.sort();
    v
}
