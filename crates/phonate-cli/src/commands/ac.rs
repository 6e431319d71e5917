//! `phonate ac GRAPH --out DIR`: transfer function, resonances and bandwidths.

use std::io::Write;
use std::path::PathBuf;

use clap::Args;
use serde_json::json;

use super::{load_graph, refuse_time_options, GraphArgs};
use crate::outdir::OutDir;
use crate::CliError;
use phonate_core::ac::{self, AcPorts};
use phonate_core::circuit::Circuit;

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

const DEFAULT_INPUT: &str = "glottis";
const DEFAULT_OUTPUT: &str = "lips.flow";

/// An AC response and its resonances.
pub struct AcOutputData {
    pub f_hz: Vec<f64>,
    pub magnitude_db: Vec<f64>,
    pub phase_rad: Vec<f64>,
    pub resonances: Vec<phonate_analysis::Resonance>,
}

/// Resolves `--input` and `--output` against a circuit.
pub fn resolve_ports(c: &Circuit, input: Option<&str>, output: Option<&str>) -> Result<AcPorts, CliError> {
    let input = input.unwrap_or(DEFAULT_INPUT);
    let input_element = c.element_index(input).ok_or_else(|| CliError::BadInput(format!("--input: no node `{input}`; nodes: {}", c.element_names().join(", "))))?;
    let output = output.unwrap_or(DEFAULT_OUTPUT);
    let (oe, oi) = if let Some(p) = c.probes.iter().find(|p| p.name == output) {
        (p.element, p.output)
    } else {
        let (node, out) = output.split_once('.').ok_or_else(|| CliError::BadInput(format!("--output `{output}`: not a probe name nor NODE.OUTPUT")))?;
        let e = c.element_index(node).ok_or_else(|| CliError::BadInput(format!("--output: no node `{node}`; nodes: {}", c.element_names().join(", "))))?;
        let outs = c.element(e).outputs();
        let i = outs
            .iter()
            .position(|o| o.name == out)
            .ok_or_else(|| CliError::BadInput(format!("--output: node `{node}` has no output `{out}`; outputs: {}", outs.iter().map(|o| o.name).collect::<Vec<_>>().join(", "))))?;
        (e, i)
    };
    Ok(AcPorts { input_element, output_element: oe, output: oi })
}

/// The most frequencies one AC analysis evaluates.
pub const MAX_FREQUENCIES: usize = 1_000_000;

/// The AC analysis on a uniform grid df..=f_max.
pub fn analyse(c: &Circuit, ports: &AcPorts, f_max_hz: f64, df_hz: f64) -> Result<AcOutputData, CliError> {
    if !(f_max_hz > 0.0 && df_hz > 0.0 && df_hz < f_max_hz) {
        return Err(CliError::BadInput(format!("need 0 < df-hz < f-max-hz, got {df_hz}, {f_max_hz}")));
    }
    // One complex sparse factorization per frequency: a million is minutes.
    let points = (f_max_hz / df_hz).floor();
    if points > MAX_FREQUENCIES as f64 {
        return Err(CliError::BadInput(format!("--f-max-hz {f_max_hz} / --df-hz {df_hz} is {points:e} frequencies, more than {MAX_FREQUENCIES}; raise df-hz")));
    }
    let n = points as usize;
    let f: Vec<f64> = (1..=n).map(|i| i as f64 * df_hz).collect();
    let h = ac::transfer(c, ports, &f)?;
    let magnitude_db: Vec<f64> = h.iter().map(|z| 10.0 * (z.re * z.re + z.im * z.im).max(1e-300).log10()).collect();
    let phase_rad = h.iter().map(|z| z.im.atan2(z.re)).collect();
    let resonances = phonate_analysis::resonances(&f, &magnitude_db, 1.0);
    Ok(AcOutputData { f_hz: f, magnitude_db, phase_rad, resonances })
}

pub fn run(a: &AcArgs, out: &mut dyn Write) -> Result<(), CliError> {
    refuse_time_options("ac", &a.graph, "it solves the circuit in frequency (set the grid with --f-max-hz and --df-hz)")?;
    let g = load_graph(&a.graph)?;
    let at = a.at.unwrap_or(0.0);
    if !(at.is_finite() && at >= 0.0) {
        return Err(CliError::BadInput(format!("--at must be a time >= 0 s, got {at}")));
    }
    let od = OutDir::begin(&a.out)?;
    let mut c = Circuit::build(&g)?;
    c.freeze_controls_at(at)?;
    let ports = resolve_ports(&c, Some(a.ac.input()), Some(a.ac.output()))?;
    let r = analyse(&c, &ports, a.ac.f_max_hz, a.ac.df_hz)?;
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
