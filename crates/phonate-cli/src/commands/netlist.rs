//! `phonate netlist GRAPH`: the graph as an ngspice netlist. A graph with a
//! part that has no linear SPICE form (a glottis) or a field that follows a
//! contour is refused (exit 2, each gap named on stderr) unless
//! `--allow-partial` asks for the incomplete netlist (exit 0, same warnings).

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
    /// Write the netlist even when parts of the graph have no SPICE form
    /// (they are left out, and named on stderr).
    #[arg(long)]
    pub allow_partial: bool,
}

pub fn run(a: &NetlistArgs, out: &mut dyn Write, err: &mut dyn Write) -> Result<(), CliError> {
    let g = load_graph(&a.graph)?;
    let c = phonate_core::circuit::Circuit::build(&g)?;
    let opts = phonate_core::netlist::NetlistOptions { ac_f_max_hz: a.f_max_hz, ac_points: a.ac_points, outputs: Vec::new() };
    let n = phonate_core::netlist::netlist(&c, &opts);
    let gaps = n.gaps();
    let file = a.graph.graph.display();
    if !gaps.is_empty() && !a.allow_partial {
        let list: String = gaps.iter().map(|m| format!("\n  {m}")).collect();
        return Err(CliError::BadInput(format!("{file}: the netlist would not be the circuit phonate runs:{list}\n(--allow-partial writes it anyway)")));
    }
    for m in &gaps {
        let _ = writeln!(err, "warning: {file}: {m}");
    }
    let _ = write!(out, "{}", n.text);
    let _ = writeln!(out, "* measures: {}", n.measures.iter().map(|(k, v)| format!("{k}={v}")).collect::<Vec<_>>().join(" "));
    Ok(())
}
