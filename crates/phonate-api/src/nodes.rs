//! The registered node kinds as `phonate nodes --json` lists them (and
//! Python's `phonate.nodes()`): fields, units, defaults, ranges, ports,
//! outputs and a one-line description, from the parameter tables.

use phonate_core::element::{Element, OutputInfo};
use phonate_core::spec::BuildCtx;
use phonate_core::{NodeInfo, NodeSpec, PhysicalConstants};
use serde_json::json;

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

/// `phonate nodes --json`: `{"nodes": [one object per registered kind]}`.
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

