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

pub fn run(a: &CheckArgs, out: &mut dyn Write) -> Result<(), CliError> {
    let g = load_graph(&a.graph)?;
    let c = phonate_core::circuit::Circuit::build(&g)?;
    let _ = writeln!(out, "{}: ok: {} nodes, {} junctions, {} unknowns, {} nonzeros, {} probes", g.file, g.nodes.len(), g.junctions.len(), c.n_unknowns(), c.nnz(), g.probes.len());
    Ok(())
}
