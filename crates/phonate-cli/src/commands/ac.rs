//! `phonate ac GRAPH --out DIR`: transfer function, resonances and bandwidths.

use std::io::Write;
use std::path::PathBuf;

use clap::Args;
use serde_json::json;

use super::{load_graph, refuse_time_options, GraphArgs};
use crate::outdir::OutDir;
use crate::CliError;
use phonate_core::ac::AcPorts;
use phonate_core::circuit::Circuit;

use phonate_api::ac::{DEFAULT_INPUT, DEFAULT_OUTPUT};
// The analysis is the library's; the CLI writes response.csv and resonances.json.
pub use phonate_api::ac::{AcOutputData, MAX_FREQUENCIES};

#[derive(Args, Debug)]
pub struct AcArgs {
    #[command(flatten)]
    pub graph: GraphArgs,
    #[arg(long)]
    pub out: PathBuf,
    #[command(flatten)]
    pub ac: AcOptions,
    /// Freeze every contour (`controls:`, `--control`) at this time, s: the
    /// transfer function of that instant. Default 0, where a run starts.
    #[arg(long, value_name = "T_S")]
    pub at: Option<f64>,
}

/// What an AC analysis drives and measures, and its frequency grid (`ac`
/// and `compare`).
#[derive(Args, Debug, Clone)]
pub struct AcOptions {
    /// Node driven by the unit volume velocity (default `glottis`).
    #[arg(long)]
    pub input: Option<String>,
    /// Probe name or NODE.OUTPUT measured (default `lips.flow`).
    #[arg(long)]
    pub output: Option<String>,
    #[arg(long, default_value_t = 5000.0)]
    pub f_max_hz: f64,
    #[arg(long, default_value_t = 1.0)]
    pub df_hz: f64,
}

impl AcOptions {
    /// The driven node, with its default.
    pub fn input(&self) -> &str {
        self.input.as_deref().unwrap_or(DEFAULT_INPUT)
    }
    /// The measured output, with its default.
    pub fn output(&self) -> &str {
        self.output.as_deref().unwrap_or(DEFAULT_OUTPUT)
    }
}

/// Resolves `--input` and `--output` against a circuit.
pub fn resolve_ports(c: &Circuit, input: Option<&str>, output: Option<&str>) -> Result<AcPorts, CliError> {
    Ok(phonate_api::ac::resolve_ports(c, input, output)?)
}

/// The AC analysis on a uniform grid df..=f_max.
pub fn analyse(c: &Circuit, ports: &AcPorts, f_max_hz: f64, df_hz: f64) -> Result<AcOutputData, CliError> {
    Ok(phonate_api::ac::analyse(c, ports, f_max_hz, df_hz)?)
}

pub fn run(a: &AcArgs, out: &mut dyn Write) -> Result<(), CliError> {
    refuse_time_options("ac", &a.graph, "it solves the circuit in frequency (set the grid with --f-max-hz and --df-hz)")?;
    let g = load_graph(&a.graph)?;
    let at = a.at.unwrap_or(0.0);
    if !(at.is_finite() && at >= 0.0) {
        return Err(CliError::BadInput(format!("--at must be a time >= 0 s, got {at}")));
    }
    let od = OutDir::begin(&a.out)?;
    let r = phonate_api::ac::ac_at(&g, at, Some(a.ac.input()), Some(a.ac.output()), a.ac.f_max_hz, a.ac.df_hz)?;
    let mut csv = String::from("f_hz,magnitude_db,phase_rad\n");
    for i in 0..r.f_hz.len() {
        csv.push_str(&format!("{},{:.9},{:.9}\n", r.f_hz[i], r.magnitude_db[i], r.phase_rad[i]));
    }
    od.write("response.csv", csv.as_bytes())?;
    let res: Vec<_> = r.resonances.iter().map(|x| json!({"f_hz": x.f_hz, "bandwidth_hz": x.bandwidth_hz})).collect();
    od.write("resonances.json", serde_json::to_string_pretty(&json!({"resonances": res})).expect("a JSON value serializes").as_bytes())?;
    od.commit()?;
    let _ = writeln!(out, "{}: resonances {}", g.file, r.resonances.iter().map(|x| format!("{:.1} Hz (bw {:.1})", x.f_hz, x.bandwidth_hz)).collect::<Vec<_>>().join(", "));
    Ok(())
}
