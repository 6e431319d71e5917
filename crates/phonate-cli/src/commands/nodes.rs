//! `phonate nodes [--json | --markdown]`: every registered node kind, from the
//! parameter tables. `--markdown` is `docs/nodes.md` (`cargo xtask docs` writes
//! it; a test checks that the committed file is up to date).

use std::io::Write;

use clap::Args;
use phonate_core::element::OutputInfo;
// The JSON list and the example facts are the library's (Python's `phonate.nodes()` is the same list).
pub use phonate_api::nodes::{example_facts, nodes_json, ExampleFacts};

use crate::CliError;

#[derive(Args, Debug)]
pub struct NodesArgs {
    /// Machine-readable output.
    #[arg(long, conflicts_with = "markdown")]
    pub json: bool,
    /// The reference page docs/nodes.md.
    #[arg(long)]
    pub markdown: bool,
}

fn runtime(f: &ExampleFacts) -> &'static str {
    match (f.nonlinear, f.transient_capable) {
        (_, false) => "AC only (no time-domain form)",
        (true, true) => "nonlinear: loaded at every Newton iteration; transient and AC (linearized at rest)",
        (false, true) => "linear: constant G and C stamps; transient and AC",
    }
}

fn output_list(outs: &[OutputInfo]) -> String {
    outs.iter().map(|o| format!("`{}` ({}{})", o.name, o.unit, if o.audio { ", audio" } else { "" })).collect::<Vec<_>>().join(", ")
}

/// The typical range as text (empty when the kind declares none).
fn typical(p: &phonate_core::ParamInfo) -> String {
    p.typical.map_or(String::new(), |(lo, hi)| format!("{lo} to {hi}"))
}

fn cell(s: &str) -> String {
    s.replace('|', "\\|").replace('\n', " ")
}

/// The reference page of every registered kind (docs/nodes.md), from the same
/// tables as `phonate nodes`.
pub fn markdown() -> String {
    let kinds = phonate_core::params::registered();
    let mut s = String::new();
    s.push_str("# Node kinds\n\n");
    s.push_str("<!-- Generated from the node parameter tables by `cargo xtask docs` (= `phonate nodes --markdown`); do not edit by hand. -->\n\n");
    s.push_str(&format!(
        "Every node kind registered in the `phonate` binary ({} kinds), from the same tables as `phonate nodes`. Field names carry their units (CGS); `required` fields have no default. Each example is checked by the conformance gate (`tests/tests/conformance.rs`).\n\n",
        kinds.len()
    ));
    s.push_str("| kind | ports | summary |\n|---|---|---|\n");
    for k in &kinds {
        s.push_str(&format!("| [`{}`](#{}) | {} | {} |\n", k.kind, k.kind, k.ports.iter().map(|p| p.name).collect::<Vec<_>>().join(", "), cell(k.summary)));
    }
    for k in &kinds {
        s.push_str(&format!("\n## `{}`\n\n{}.\n\nSource: {}.\n\n", k.kind, k.summary.trim_end_matches('.'), k.citation.trim_end_matches('.')));
        if let Some(f) = example_facts(k) {
            s.push_str(&format!("Runtime: {}.\n\n", runtime(&f)));
            if !f.outputs.is_empty() {
                s.push_str(&format!("Outputs (for probes): {}.\n\n", output_list(&f.outputs)));
            }
        }
        s.push_str("| port | conducts to ground | description |\n|---|---|---|\n");
        for p in k.ports {
            s.push_str(&format!("| `{}` | {} | {} |\n", p.name, if p.grounded { "yes" } else { "no" }, cell(p.doc)));
        }
        if k.params.is_empty() {
            s.push_str("\nNo fields.\n");
        } else {
            s.push_str("\n| field | unit | range | typical | default | contour | description |\n|---|---|---|---|---|---|---|\n");
            for p in k.params {
                let varies = if p.varies { "yes" } else { "" };
                s.push_str(&format!("| `{}` | {} | {} | {} | {} | {} | {} |\n", p.name, cell(p.unit), cell(p.range), typical(p), cell(p.default), varies, cell(p.doc)));
            }
        }
        s.push_str(&format!("\nExample:\n\n```ron\n{}\n```\n", k.example.trim()));
    }
    s
}

pub fn run(a: &NodesArgs, out: &mut dyn Write) -> Result<(), CliError> {
    if a.json {
        let _ = writeln!(out, "{}", serde_json::to_string_pretty(&nodes_json()).unwrap());
        return Ok(());
    }
    if a.markdown {
        let _ = write!(out, "{}", markdown());
        return Ok(());
    }
    for k in phonate_core::params::registered() {
        let _ = writeln!(out, "{}: {}", k.kind, k.summary);
        let _ = writeln!(out, "  source: {}", k.citation);
        let _ = writeln!(out, "  ports: {}", k.ports.iter().map(|p| p.name).collect::<Vec<_>>().join(", "));
        if let Some(f) = example_facts(&k) {
            let _ = writeln!(out, "  runtime: {}", runtime(&f));
            if !f.outputs.is_empty() {
                let _ = writeln!(out, "  outputs: {}", output_list(&f.outputs).replace('`', ""));
            }
        }
        for p in k.params {
            let varies = if p.varies { " (may follow a contour)" } else { "" };
            let typical = p.typical.map_or(String::new(), |_| format!(" (typical {}; outside it loads with a warning)", typical(p)));
            let _ = writeln!(out, "  {:<22} {:<12} {:<14} default {:<10} {}{varies}{typical}", p.name, p.unit, p.range, p.default, p.doc);
        }
        let _ = writeln!(out, "  example: {}", k.example);
        let _ = writeln!(out);
    }
    Ok(())
}
