//! `phonate netlist GRAPH`: the linear part of the graph as an ngspice netlist.

use std::io::Write;

use clap::Args;

use super::{load_graph, GraphArgs};
use crate::CliError;

#[derive(Args, Debug)]
pub struct NetlistArgs {
    #[command(flatten)]
    pub graph: GraphArgs,
    /// Highest AC frequency, Hz.
    #[arg(long, default_value_t = 5000.0)]
    pub f_max_hz: f64,
    /// Number of AC points.
    #[arg(long, default_value_t = 5000)]
    pub ac_points: usize,
}

pub fn run(a: &NetlistArgs, out: &mut dyn Write) -> Result<(), CliError> {
    let g = load_graph(&a.graph)?;
    let c = phonate_core::circuit::Circuit::build(&g)?;
    let opts = phonate_core::netlist::NetlistOptions { ac_f_max_hz: a.f_max_hz, ac_points: a.ac_points, outputs: Vec::new() };
    let n = phonate_core::netlist::netlist(&c, &opts);
    let _ = write!(out, "{}", n.text);
    let _ = writeln!(out, "* measures: {}", n.measures.iter().map(|(k, v)| format!("{k}={v}")).collect::<Vec<_>>().join(" "));
    Ok(())
}
