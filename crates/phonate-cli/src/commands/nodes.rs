//! `phonate nodes [--json]`: every registered node kind, from the parameter tables.

use std::io::Write;

use clap::Args;
use serde_json::json;

use crate::CliError;

#[derive(Args, Debug)]
pub struct NodesArgs {
    /// Machine-readable output.
    #[arg(long)]
    pub json: bool,
}

pub fn nodes_json() -> serde_json::Value {
    let kinds: Vec<serde_json::Value> = phonate_core::params::registered()
        .iter()
        .map(|k| {
            json!({
                "kind": k.kind,
                "summary": k.summary,
                "citation": k.citation,
                "ports": k.ports.iter().map(|p| json!({"name": p.name, "doc": p.doc})).collect::<Vec<_>>(),
                "fields": k.params.iter().map(|p| json!({"name": p.name, "unit": p.unit, "range": p.range, "default": p.default, "doc": p.doc})).collect::<Vec<_>>(),
                "example": k.example,
            })
        })
        .collect();
    json!({ "nodes": kinds })
}

pub fn run(a: &NodesArgs, out: &mut dyn Write) -> Result<(), CliError> {
    if a.json {
        let _ = writeln!(out, "{}", serde_json::to_string_pretty(&nodes_json()).unwrap());
        return Ok(());
    }
    for k in phonate_core::params::registered() {
        let _ = writeln!(out, "{}: {}", k.kind, k.summary);
        let _ = writeln!(out, "  source: {}", k.citation);
        let _ = writeln!(out, "  ports: {}", k.ports.iter().map(|p| p.name).collect::<Vec<_>>().join(", "));
        for p in k.params {
            let _ = writeln!(out, "  {:<22} {:<12} {:<14} default {:<10} {}", p.name, p.unit, p.range, p.default, p.doc);
        }
        let _ = writeln!(out, "  example: {}", k.example);
        let _ = writeln!(out);
    }
    Ok(())
}
