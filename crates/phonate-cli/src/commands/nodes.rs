//! `phonate nodes [--json | --markdown]`: every registered node kind, from the
//! parameter tables. `--markdown` is `docs/nodes.md` (`cargo xtask docs` writes
//! it; a test checks that the committed file is up to date).

use std::io::Write;

use clap::Args;
use phonate_core::element::{Element, OutputInfo};
use phonate_core::spec::BuildCtx;
use phonate_core::{NodeInfo, NodeSpec, PhysicalConstants};
use serde_json::json;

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

/// What building a kind's example tells about it (outputs, linearity).
pub struct ExampleFacts {
    pub outputs: Vec<OutputInfo>,
    pub nonlinear: bool,
    pub transient_capable: bool,
}

/// Builds the example of `info` alone (with a 3 cm² tube across every port if it
/// needs an adjacent area); None if it does not build.
pub fn example_facts(info: &NodeInfo) -> Option<ExampleFacts> {
    let opts = ron::Options::default().with_default_extension(ron::extensions::Extensions::IMPLICIT_SOME);
    let spec: Box<dyn NodeSpec> = opts.from_str(info.example).ok()?;
    let constants = PhysicalConstants::default();
    let build = |areas: &[Option<f64>]| -> Option<Box<dyn Element>> {
        spec.build(&BuildCtx::new(&constants, std::path::Path::new("."), 44100.0, info.kind, areas)).ok()
    };
    let el = build(&vec![None; info.ports.len()]).or_else(|| build(&vec![Some(3.0); info.ports.len()]))?;
    Some(ExampleFacts { outputs: el.outputs(), nonlinear: el.is_nonlinear(), transient_capable: el.transient_capable() })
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

pub fn nodes_json() -> serde_json::Value {
    let kinds: Vec<serde_json::Value> = phonate_core::params::registered()
        .iter()
        .map(|k| {
            let facts = example_facts(k);
            json!({
                "kind": k.kind,
                "summary": k.summary,
                "citation": k.citation,
                "ports": k.ports.iter().map(|p| json!({"name": p.name, "doc": p.doc, "grounded": p.grounded})).collect::<Vec<_>>(),
                "fields": k.params.iter().map(|p| json!({"name": p.name, "unit": p.unit, "range": p.range, "default": p.default, "doc": p.doc, "varies": p.varies, "typical": p.typical.map(|(lo, hi)| json!([lo, hi]))})).collect::<Vec<_>>(),
                "outputs": facts.as_ref().map(|f| f.outputs.iter().map(|o| json!({"name": o.name, "unit": o.unit, "audio": o.audio})).collect::<Vec<_>>()),
                "nonlinear": facts.as_ref().map(|f| f.nonlinear),
                "transient_capable": facts.as_ref().map(|f| f.transient_capable),
                "example": k.example,
            })
        })
        .collect();
    json!({ "nodes": kinds })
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
