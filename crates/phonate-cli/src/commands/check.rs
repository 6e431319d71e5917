//! `phonate check GRAPH`: validates a graph and reports every problem at once.

use std::io::Write;

use clap::Args;

use super::{load_graph, GraphArgs};
use crate::CliError;

#[derive(Args, Debug)]
pub struct CheckArgs {
    #[command(flatten)]
    pub graph: GraphArgs,
}

/// Prints every warning of the load as `warning: …` on `err` (stderr).
pub fn print_warnings(g: &phonate_core::Graph, err: &mut dyn Write) {
    for w in g.warnings() {
        let _ = writeln!(err, "warning: {w}");
    }
}

/// Loads and assembles the graph (the structural check runs in the
/// assembly), then prints its warnings and a one-line summary.
pub fn run(a: &CheckArgs, out: &mut dyn Write, err: &mut dyn Write) -> Result<(), CliError> {
    let g = load_graph(&a.graph)?;
    let c = phonate_core::circuit::Circuit::build(&g)?;
    print_warnings(&g, err);
    let _ = writeln!(out, "{}: ok: {} nodes, {} junctions, {} unknowns, {} nonzeros, {} probes{}", g.file, g.nodes.len(), g.junctions.len(), c.n_unknowns(), c.nnz(), g.probes.len(), match g.warnings().len() { 0 => String::new(), n => format!(", {n} warning{}", if n == 1 { "" } else { "s" }) });
    Ok(())
}
