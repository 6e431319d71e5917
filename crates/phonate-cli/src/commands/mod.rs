//! Subcommands of `phonate` (the contract is in DESIGN.md).

pub mod ac;
pub mod animate;
pub mod check;
pub mod compare;
pub mod fit;
pub mod netlist;
pub mod nodes;
pub mod plot;
pub mod run;
pub mod sweep;
pub mod sweep_merge;
pub mod sweep_rows;

use std::io::Write;
use std::path::PathBuf;

use clap::{Args, Parser, Subcommand};

use crate::CliError;

#[derive(Parser, Debug)]
#[command(name = "phonate", version, about = "Physics-based simulation of voice production (Childers A10 vocal fold models)")]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

/// Options shared by every command that loads a graph.
#[derive(Args, Debug, Clone, Default)]
pub struct GraphArgs {
    /// The graph file (.ron).
    pub graph: PathBuf,
    /// Edit a node field: NODE.FIELD=RON_VALUE (repeatable). A relative path in
    /// the value resolves against the working directory (inside the graph file,
    /// against the file's directory).
    #[arg(long = "set", value_name = "NODE.FIELD=RON_VALUE")]
    pub sets: Vec<String>,
    /// Let a node field follow a contour read from a CSV file of `t_s,value`
    /// lines (optional header; linear between the points, held outside them);
    /// repeatable. The field must be one its kind lets vary (`phonate nodes`).
    #[arg(long = "control", value_name = "NODE.FIELD=FILE.csv")]
    pub controls: Vec<String>,
    /// Override the graph's duration, s.
    #[arg(long)]
    pub duration_s: Option<f64>,
    /// Override the graph's sample rate, Hz.
    #[arg(long)]
    pub sample_rate_hz: Option<f64>,
}

#[derive(Subcommand, Debug)]
pub enum Command {
    /// Run a transient simulation: signals.csv, WAVs, summary.json.
    Run(run::RunArgs),
    /// AC analysis: response.csv and resonances.json.
    Ac(ac::AcArgs),
    /// Validate a graph and report every problem.
    Check(check::CheckArgs),
    /// Print the linear part of a graph as an ngspice netlist.
    Netlist(netlist::NetlistArgs),
    /// List every registered node kind.
    Nodes(nodes::NodesArgs),
    /// Animate the vocal folds of a kinematic glottis: GIF, PNG frame, glottograms.
    Animate(animate::AnimateArgs),
    /// Run the same analyses on several graphs (or node kinds) and overlay them.
    Compare(compare::CompareArgs),
    /// Run a graph over a grid of field values in parallel: sweep.csv.
    Sweep(sweep::SweepArgs),
    /// Join the sweep.csv files of a sharded sweep's directories into the one a single sweep writes.
    SweepMerge(sweep_merge::SweepMergeArgs),
    /// Run a voiced graph and draw glottal area, flow, speech, a spectrogram (Fig. A10.29) and the long-term spectrum.
    Plot(plot::PlotArgs),
    /// Fit the ribbon model to a measured glottal area (and EGG) by simulated annealing.
    Fit(fit::FitArgs),
}

pub fn dispatch(cli: Cli, out: &mut dyn Write, err: &mut dyn Write) -> Result<(), CliError> {
    match cli.command {
        Command::Run(a) => run::run(&a, out, err),
        Command::Ac(a) => ac::run(&a, out),
        Command::Check(a) => check::run(&a, out, err),
        Command::Netlist(a) => netlist::run(&a, out, err),
        Command::Nodes(a) => nodes::run(&a, out),
        Command::Animate(a) => animate::run(&a, out),
        Command::Compare(a) => compare::run(&a, out),
        Command::Sweep(a) => sweep::run(&a, out, err),
        Command::SweepMerge(a) => sweep_merge::run(&a, out),
        Command::Plot(a) => plot::run(&a, out, err),
        Command::Fit(a) => fit::run(&a, out),
    }
}

/// Turns `--set` strings into (path, RON value) pairs. The value passes
/// through as written: the core applies it to the node's RON text, and the
/// node kind reads what it means (a path, a `TABLE.csv#column`).
pub fn parse_sets(sets: &[String]) -> Result<Vec<(String, String)>, CliError> {
    sets.iter()
        .map(|s| {
            let (k, v) = s.split_once('=').ok_or_else(|| CliError::BadInput(format!("--set `{s}`: expected NODE.FIELD=RON_VALUE")))?;
            Ok((k.trim().to_string(), v.trim().to_string()))
        })
        .collect()
}

/// Load options for `sets`: relative paths in them resolve against the
/// working directory, where the user typed them.
pub fn load_options(sets: Vec<(String, String)>, sample_rate_hz: Option<f64>, duration_s: Option<f64>) -> phonate_core::LoadOptions {
    phonate_api::load::options(sets, sample_rate_hz, duration_s)
}

/// Reads each `--control NODE.FIELD=FILE.csv` into a contour (linear between
/// its points); the graph's load checks the path, the times and the values.
pub fn parse_controls(controls: &[String]) -> Result<Vec<phonate_core::graph::ControlInput>, CliError> {
    controls
        .iter()
        .map(|s| {
            let (path, file) = s.split_once('=').ok_or_else(|| CliError::BadInput(format!("--control `{s}`: expected NODE.FIELD=FILE.csv")))?;
            Ok(phonate_api::load::control_from_file(path.trim(), std::path::Path::new(file.trim()))?)
        })
        .collect()
}

/// Loads a graph with the shared options.
pub fn load_graph(a: &GraphArgs) -> Result<phonate_core::Graph, CliError> {
    let mut opts = load_options(parse_sets(&a.sets)?, a.sample_rate_hz, a.duration_s);
    opts.controls = parse_controls(&a.controls)?;
    Ok(phonate_api::load(&phonate_api::Source::File(a.graph.clone()), &opts)?)
}

/// Refuses --duration-s and --sample-rate-hz for a command that runs nothing
/// in time, rather than ignoring them; `why` says what the command uses instead.
pub fn refuse_time_options(command: &str, g: &GraphArgs, why: &str) -> Result<(), CliError> {
    let given: Vec<&str> = [("--duration-s", g.duration_s.is_some()), ("--sample-rate-hz", g.sample_rate_hz.is_some())].iter().filter(|(_, on)| *on).map(|(n, _)| *n).collect();
    if given.is_empty() {
        return Ok(());
    }
    Err(CliError::BadInput(format!("{command} does not use {}: {why}", given.join(" or "))))
}
