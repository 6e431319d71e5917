//! `phonate compare A.ron B.ron … --out DIR [--swap NODE=KIND,KIND,…]`: the same
//! analyses on each graph, overlaid.
//!
//! For each graph (or each swapped kind): the AC transfer function, its
//! resonances and bandwidths, and their differences from the first graph; for
//! every radiation load (a one-port node with `pressure` and `radiated_pressure`
//! outputs) its RMS deviation from the exact baffled piston over 0–5 kHz,
//! normalized by ρc/A; optionally (`--transient-s`) a short transient and the
//! spectrum of its first audio probe. Writes `DIR/compare.json` and
//! `DIR/compare.png`.

use std::io::Write;
use std::path::{Path, PathBuf};

use clap::Args;
use serde_json::{json, Value};

use super::ac::{analyse, resolve_ports, AcOptions, AcOutputData};
use super::{load_options, parse_controls, parse_sets};
use crate::outdir::OutDir;
use crate::CliError;
use phonate_core::ac::{self as core_ac, AcPorts};
use phonate_core::circuit::Circuit;
use phonate_core::{Graph, LoadOptions};
use phonate_nodes::radiation::piston::baffled_piston_impedance;
use phonate_nodes::radiation::sphere::sphere_piston_impedance;
use phonate_plot::compare::{compare_figure, Curve};

#[derive(Args, Debug)]
pub struct CompareArgs {
    /// Graph files (.ron); the first is the reference for the differences.
    #[arg(required = true)]
    pub graphs: Vec<PathBuf>,
    /// Output directory.
    #[arg(long)]
    pub out: PathBuf,
    /// Run every graph once per kind, with node NODE's kind tag replaced: NODE=KIND,KIND,…
    #[arg(long, value_name = "NODE=KIND,KIND,…")]
    pub swap: Option<String>,
    /// Edit a node field in every graph: NODE.FIELD=RON_VALUE (repeatable).
    #[arg(long = "set", value_name = "NODE.FIELD=RON_VALUE")]
    pub sets: Vec<String>,
    /// Let a node field follow a contour from a CSV file of `t_s,value` lines (repeatable).
    #[arg(long = "control", value_name = "NODE.FIELD=FILE.csv")]
    pub controls: Vec<String>,
    #[command(flatten)]
    pub ac: AcOptions,
    /// Also run a transient of this many seconds and overlay the spectra of the
    /// first audio probe (0: no transient). AC-only graphs are skipped.
    #[arg(long, default_value_t = 0.0)]
    pub transient_s: f64,
    #[command(flatten)]
    pub figure: super::plot::FigureArgs,
}

/// Upper limit of the radiation-load deviation, Hz (the 0–5 kHz).
const DEVIATION_F_MAX_HZ: f64 = 5000.0;

/// One graph to analyse: a file, possibly with one node's kind swapped.
struct Variant {
    label: String,
    file: PathBuf,
    swap: Option<(String, String)>,
    text: String,
}

/// Parses `NODE=KIND,KIND,…`.
fn parse_swap(s: &str) -> Result<(String, Vec<String>), CliError> {
    let bad = || CliError::BadInput(format!("--swap `{s}`: expected NODE=KIND,KIND,… (e.g. lips=flanagan_radiation,stevens_radiation)"));
    let (node, kinds) = s.split_once('=').ok_or_else(bad)?;
    let kinds: Vec<String> = kinds.split(',').map(|k| k.trim().to_string()).filter(|k| !k.is_empty()).collect();
    if node.trim().is_empty() || kinds.is_empty() {
        return Err(bad());
    }
    Ok((node.trim().to_string(), kinds))
}

fn variants(a: &CompareArgs) -> Result<Vec<Variant>, CliError> {
    let swap = a.swap.as_deref().map(parse_swap).transpose()?;
    let mut out = Vec::new();
    for file in &a.graphs {
        let text = phonate_core::graph::read_input_text(file).map_err(|e| CliError::BadInput(format!("the graph: {e}")))?;
        let stem = file.file_stem().map_or_else(|| file.display().to_string(), |s| s.to_string_lossy().into_owned());
        match &swap {
            None => out.push(Variant { label: stem, file: file.clone(), swap: None, text }),
            Some((node, kinds)) => {
                for kind in kinds {
                    let t = phonate_core::graph::swap_node_kind(&text, node, kind).map_err(|m| CliError::BadInput(format!("{}: --swap {node}={kind}: {m}", file.display())))?;
                    out.push(Variant { label: format!("{stem}[{node}={kind}]"), file: file.clone(), swap: Some((node.clone(), kind.clone())), text: t });
                }
            }
        }
    }
    Ok(out)
}

/// A radiated spectrum: probe name, f (Hz), magnitude (dB).
type Spectrum = (String, Vec<f64>, Vec<f64>);

/// The analyses of one variant: AC response, radiation loads, spectrum or a note why none.
type VariantResult = (AcOutputData, Vec<LoadDeviation>, Option<Spectrum>, Option<String>);

/// A radiation load of a graph and its deviation from the exact piston.
struct LoadDeviation {
    node: String,
    kind: String,
    area_cm2: f64,
    rms: f64,
    /// R·A/(ρc) at 1..=5000 Hz, for the plot.
    resistance_normalized: Vec<f64>,
}

/// Z(f) = p/U of one node, through the AC solver: the node alone, driven by a
/// unit flow, with its mouth area written out (it no longer sees the tube).
fn node_impedance(g: &Graph, node: usize, area_cm2: f64, f_hz: &[f64]) -> Result<Vec<phonate_core::element::Complex>, CliError> {
    let n = &g.nodes[node];
    let kind = phonate_core::graph::set_field(&n.ron, "area_cm2", &format!("{area_cm2:?}"), &[]).map_err(CliError::Failure)?;
    let constants = ron::to_string(&g.constants).map_err(|e| CliError::Failure(e.to_string()))?;
    let text = format!(
        "(constants: {constants}, nodes: [(name: \"src\", kind: {{\"flow_source\": (waveform: Impulse(volume_cm3: 1.0))}}), (name: \"load\", kind: {kind})], connections: [[\"src.out\", \"load.in\"]])"
    );
    let mini = Graph::from_str(&format!("{} (node {} alone)", g.file, n.name), &text, &g.base_dir, &LoadOptions::default())?;
    let c = Circuit::build(&mini)?;
    let load = c.element_index("load").expect("the mini graph has it");
    let output = c.element(load).outputs().iter().position(|o| o.name == "pressure").expect("checked by the caller");
    let ports = AcPorts { input_element: c.element_index("src").expect("the mini graph has it"), output_element: load, output };
    Ok(core_ac::transfer(&c, &ports, f_hz)?)
}

/// The radiation loads of a graph (one port, `pressure` and `radiated_pressure`
/// outputs, an `area_cm2` in their metadata) and their RMS deviation
/// |Z − Z_piston|/(ρc/A) over 1 Hz steps up to 5 kHz.
fn radiation_deviations(g: &Graph, c: &Circuit) -> Result<Vec<LoadDeviation>, CliError> {
    let mut out = Vec::new();
    for (i, n) in g.nodes.iter().enumerate() {
        let Some(e) = c.element_index(&n.name) else { continue };
        let el = c.element(e);
        let outs = el.outputs();
        let is_radiation = n.info.ports.len() == 1 && outs.iter().any(|o| o.name == "pressure") && outs.iter().any(|o| o.name == "radiated_pressure");
        let area = el.metadata().iter().find(|(k, _)| *k == "area_cm2").and_then(|(_, v)| v.parse::<f64>().ok());
        let (true, Some(area)) = (is_radiation, area) else { continue };
        let f: Vec<f64> = (1..=DEVIATION_F_MAX_HZ as usize).map(|k| k as f64).collect();
        let z = node_impedance(g, i, area, &f)?;
        let z0 = g.constants.rho_c() / area;
        let resistance_normalized = z.iter().map(|zi| zi.re / z0).collect();
        let sum: f64 = f
            .iter()
            .zip(&z)
            .map(|(&fi, zi)| {
                let ex = baffled_piston_impedance(&g.constants, area, fi);
                ((zi.re - ex.re).hypot(zi.im - ex.im) / z0).powi(2)
            })
            .sum();
        out.push(LoadDeviation { node: n.name.clone(), kind: n.info.kind.to_string(), area_cm2: area, rms: (sum / f.len() as f64).sqrt(), resistance_normalized });
    }
    Ok(out)
}

/// The radiated spectrum of a short transient: Hann-windowed FFT of the second
/// half of the first audio probe (after the onset), in dB, up to `f_max_hz`.
fn transient_spectrum(g: &Graph, f_max_hz: f64) -> Result<Option<Spectrum>, CliError> {
    let r = super::run::simulate(g, false)?;
    let Some((name, _, _, x)) = r.probes.iter().find(|p| p.2) else { return Ok(None) };
    let tail = &x[x.len() / 2..];
    if tail.len() < 16 {
        return Ok(None);
    }
    let n_fft = phonate_analysis::spectrum::next_pow2(tail.len());
    let db = phonate_analysis::spectrum::magnitude_db_hann(tail, n_fft);
    let df = r.sample_rate_hz / n_fft as f64;
    let (f, db): (Vec<f64>, Vec<f64>) = db.iter().enumerate().map(|(k, v)| (k as f64 * df, *v)).filter(|(fk, _)| *fk <= f_max_hz).unzip();
    Ok(Some((name.clone(), f, db)))
}

/// The transfer function in words: "lip volume velocity / glottal volume
/// velocity" for the defaults (a unit volume velocity drives the input).
fn transfer_name(input: &str, output: &str) -> String {
    let out = match output.split_once('.') {
        Some(("lips", "flow")) => "lip volume velocity".to_string(),
        Some((node, "flow")) => format!("{node} volume velocity"),
        Some((node, "pressure" | "radiated_pressure")) => format!("{node} {}", output.rsplit('.').next().unwrap_or("").replace('_', " ")),
        _ => output.to_string(),
    };
    let inp = if input == "glottis" { "glottal volume velocity".to_string() } else { format!("{input} volume velocity") };
    format!("{out} / {inp}")
}

pub fn run(a: &CompareArgs, out: &mut dyn Write) -> Result<(), CliError> {
    if !(a.transient_s.is_finite() && a.transient_s >= 0.0) {
        return Err(CliError::BadInput(format!("--transient-s must be >= 0, got {}", a.transient_s)));
    }
    let sets = parse_sets(&a.sets)?;
    let controls = parse_controls(&a.controls)?;
    let vars = variants(a)?;
    // A bad --format or --dpi before any analysis.
    a.figure.canvas(Path::new("."), "compare")?;
    let od = OutDir::begin(&a.out)?;
    let mut results: Vec<VariantResult> = Vec::new();
    let mut constants = None;
    for v in &vars {
        let duration = (a.transient_s > 0.0).then_some(a.transient_s);
        let opts = phonate_core::LoadOptions { controls: controls.clone(), ..load_options(sets.clone(), None, duration) };
        let base = v.file.parent().map(Path::to_path_buf).unwrap_or_default();
        let g = Graph::from_str(&v.file.display().to_string(), &v.text, &base, &opts)?;
        let c = Circuit::build(&g)?;
        constants.get_or_insert_with(|| g.constants.clone());
        let ports = resolve_ports(&c, Some(a.ac.input()), Some(a.ac.output()))?;
        let ac = analyse(&c, &ports, a.ac.f_max_hz, a.ac.df_hz)?;
        let dev = radiation_deviations(&g, &c)?;
        let capable = (0..c.element_names().len()).all(|i| c.element(i).transient_capable());
        let (spec, note) = if a.transient_s == 0.0 {
            (None, None)
        } else if !capable {
            (None, Some("skipped: the graph has an AC-only node".to_string()))
        } else {
            (transient_spectrum(&g, a.ac.f_max_hz)?, None)
        };
        results.push((ac, dev, spec, note));
    }

    let first = &results[0].0.resonances;
    let mut graphs = Vec::new();
    let mut loads = Vec::new();
    for (v, (ac, dev, spec, note)) in vars.iter().zip(&results) {
        let res: Vec<Value> = ac.resonances.iter().map(|r| json!({"f_hz": r.f_hz, "bandwidth_hz": r.bandwidth_hz})).collect();
        let diffs: Vec<Value> = ac
            .resonances
            .iter()
            .zip(first.iter())
            .enumerate()
            .map(|(i, (r, r0))| {
                json!({
                    "resonance": format!("F{}", i + 1),
                    "f_hz": r.f_hz - r0.f_hz,
                    "f_relative": (r.f_hz - r0.f_hz) / r0.f_hz,
                    "bandwidth_hz": r.bandwidth_hz - r0.bandwidth_hz,
                    "bandwidth_relative": (r.bandwidth_hz - r0.bandwidth_hz) / r0.bandwidth_hz,
                })
            })
            .collect();
        let dv: Vec<Value> = dev
            .iter()
            .map(|d| json!({"node": d.node, "kind": d.kind, "area_cm2": d.area_cm2, "rms_deviation_from_baffled_piston": d.rms}))
            .collect();
        for d in dev {
            loads.push(json!({"graph": v.label, "node": d.node, "kind": d.kind, "area_cm2": d.area_cm2, "rms_deviation_from_baffled_piston": d.rms}));
        }
        let mut entry = json!({
            "label": v.label,
            "file": v.file.display().to_string(),
            "swap": v.swap.as_ref().map(|(n, k)| json!({"node": n, "kind": k})),
            "resonances": res,
            "differences_from_first": diffs,
            "radiation_loads": dv,
        });
        if let Some(n) = note {
            entry["transient"] = json!(n);
        } else if let Some((probe, _, _)) = spec {
            entry["transient"] = json!({"probe": probe, "duration_s": a.transient_s});
        }
        graphs.push(entry);
    }
    let doc = json!({
        "f_max_hz": a.ac.f_max_hz,
        "df_hz": a.ac.df_hz,
        "input": a.ac.input(),
        "output": a.ac.output(),
        "deviation": "RMS over 1..=5000 Hz (1 Hz steps) of |Z_load - Z_exact_baffled_piston| / (rho c / A)",
        "graphs": graphs,
        "radiation_loads": loads,
    });
    od.write("compare.json", serde_json::to_string_pretty(&doc).expect("a JSON value serializes").as_bytes())?;
    let transfer: Vec<Curve> = vars.iter().zip(&results).map(|(v, r)| Curve { label: v.label.clone(), f_hz: r.0.f_hz.clone(), y_db: r.0.magnitude_db.clone() }).collect();
    let spectra: Vec<Curve> = vars.iter().zip(&results).filter_map(|(v, r)| r.2.as_ref().map(|(_, f, db)| Curve { label: v.label.clone(), f_hz: f.clone(), y_db: db.clone() })).collect();
    // Radiation resistance of each load, with the exact baffled piston and the
    // piston in a 9 cm sphere (tabulated for 1–8 cm²) at the first load's area.
    // The panel honours --f-max-hz (the deviation itself is over 0–5 kHz).
    let f_plot_max = a.ac.f_max_hz.min(DEVIATION_F_MAX_HZ);
    let f_dev: Vec<f64> = (1..=f_plot_max as usize).map(|k| k as f64).collect();
    let mut resistance: Vec<Curve> = Vec::new();
    for (v, r) in vars.iter().zip(&results) {
        for d in &r.1 {
            resistance.push(Curve { label: format!("{} {}", v.label, d.node), f_hz: f_dev.clone(), y_db: d.resistance_normalized[..f_dev.len()].to_vec() });
        }
    }
    if let (Some(d), Some(k)) = (results.iter().flat_map(|r| r.1.iter()).next(), &constants) {
        let z0 = k.rho_c() / d.area_cm2;
        let exact = f_dev.iter().map(|&f| baffled_piston_impedance(k, d.area_cm2, f).re / z0).collect();
        resistance.push(Curve { label: format!("exact baffled piston, A = {:.2} cm²", d.area_cm2), f_hz: f_dev.clone(), y_db: exact });
        let sphere: Vec<(f64, f64)> = f_dev.iter().filter_map(|&f| sphere_piston_impedance(k, d.area_cm2, f).map(|z| (f, z.re / z0))).collect();
        if !sphere.is_empty() {
            let (f, y) = sphere.into_iter().unzip();
            resistance.push(Curve { label: "piston in a 9 cm sphere (table)".into(), f_hz: f, y_db: y });
        }
    }
    let ratio = transfer_name(a.ac.input(), a.ac.output());
    // The title says which transfer function; the axis names its symbol.
    let transfer_label = "|H| (dB)";
    let title = format!("phonate compare: H = {ratio}");
    let canvas = a.figure.canvas(od.path(), "compare")?;
    let name = format!("compare.{}", canvas.format.extension());
    compare_figure(&canvas, &title, transfer_label, &transfer, &spectra, &resistance).map_err(|e| od.failed(&format!("cannot write {name}: {e}")))?;
    od.commit()?;
    print_summary(&vars, &results, &a.out, &name, out);
    Ok(())
}

/// One line per graph (its first resonances and radiation deviations), then the files written.
fn print_summary(vars: &[Variant], results: &[VariantResult], dir: &Path, figure: &str, out: &mut dyn Write) {
    for (v, (ac, dev, _, _)) in vars.iter().zip(results) {
        let _ = writeln!(
            out,
            "{}: {}{}",
            v.label,
            ac.resonances.iter().take(4).map(|r| format!("{:.1} Hz (bw {:.1})", r.f_hz, r.bandwidth_hz)).collect::<Vec<_>>().join(", "),
            dev.iter().map(|d| format!("; {} {} RMS dev {:.4} ρc/A", d.node, d.kind, d.rms)).collect::<String>()
        );
    }
    let _ = writeln!(out, "wrote {} and {}", dir.join("compare.json").display(), dir.join(figure).display());
}
