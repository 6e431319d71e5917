//! `phonate compare A.ron B.ron … --out DIR [--swap NODE=ITEM,ITEM,…]`: the same
//! analyses on each graph, overlaid.
//!
//! A swap item is a kind, `KIND`, or a kind with field assignments,
//! `KIND(FIELD: VALUE, …)`: the tag is replaced, then each assignment is applied
//! as `--set NODE.FIELD=VALUE` (so `variant: Titze1984(…)` removes the φ fields
//! of a ribbon, as `--set` does). Items are split on the commas outside
//! brackets (docs/compare.md).
//!
//! For each graph (or each swap item): the AC transfer function, its
//! resonances and bandwidths, and their differences from the first graph; for
//! every radiation load (a one-port node with `pressure` and `radiated_pressure`
//! outputs) its RMS deviation from the exact baffled piston over 0–5 kHz,
//! normalized by ρc/A; optionally (`--transient-s`) a short transient and the
//! spectrum of its first audio probe and, for a graph with a glottis, the
//! voice measures of `summary.json`. Writes `DIR/compare.json` and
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
    /// Run every graph once per item, with node NODE's kind tag replaced:
    /// NODE=ITEM,ITEM,… where ITEM is KIND or KIND(FIELD: VALUE, …), whose
    /// fields are applied as --set NODE.FIELD=VALUE (e.g.
    /// 'glottis=ribbon_glottis,ribbon_glottis(variant: Titze1984(qb: 0.0, qp: 0.2))');
    /// items split on commas outside brackets
    #[arg(long, value_name = "NODE=ITEM,ITEM,…")]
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
    swap: Option<(String, SwapItem)>,
    text: String,
}

/// One `--swap` item: the kind and its `(FIELD: VALUE, …)` assignments.
#[derive(Clone, Debug, PartialEq)]
struct SwapItem {
    /// The item as typed, for labels and messages.
    text: String,
    kind: String,
    fields: Vec<(String, String)>,
}

/// Splits `s` on the commas outside (), [], {} and string literals; None if a
/// bracket or a quote is unbalanced.
fn split_top_level(s: &str) -> Option<Vec<&str>> {
    let (mut depth, mut quoted, mut start, mut parts) = (0i32, false, 0, Vec::new());
    let mut chars = s.char_indices();
    while let Some((i, ch)) = chars.next() {
        match ch {
            '\\' if quoted => {
                chars.next();
            }
            '"' => quoted = !quoted,
            '(' | '[' | '{' if !quoted => depth += 1,
            ')' | ']' | '}' if !quoted => {
                depth -= 1;
                if depth < 0 {
                    return None;
                }
            }
            ',' if !quoted && depth == 0 => {
                parts.push(&s[start..i]);
                start = i + 1;
            }
            _ => {}
        }
    }
    (depth == 0 && !quoted).then(|| {
        parts.push(&s[start..]);
        parts
    })
}

/// Parses `KIND` or `KIND(FIELD: VALUE, …)`.
fn parse_item(item: &str) -> Result<SwapItem, String> {
    let text = item.trim().to_string();
    let Some(open) = text.find('(') else {
        return Ok(SwapItem { kind: text.clone(), text, fields: Vec::new() });
    };
    let kind = text[..open].trim().to_string();
    let inner = text[open + 1..].strip_suffix(')').ok_or("the fields must close the item: KIND(FIELD: VALUE, …)")?;
    if kind.is_empty() {
        return Err("no kind before `(`".into());
    }
    let parts = split_top_level(inner).ok_or("unbalanced brackets or quotes in the fields")?;
    let mut fields: Vec<(String, String)> = Vec::new();
    for part in parts {
        let (field, value) = part.split_once(':').ok_or_else(|| format!("`{}` is not FIELD: VALUE", part.trim()))?;
        let (field, value) = (field.trim(), value.trim());
        if field.is_empty() || !field.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') || value.is_empty() {
            return Err(format!("`{}` is not FIELD: VALUE", part.trim()));
        }
        if fields.iter().any(|(f, _)| f == field) {
            return Err(format!("field `{field}` is given twice"));
        }
        fields.push((field.to_string(), value.to_string()));
    }
    Ok(SwapItem { text, kind, fields })
}

/// Parses `NODE=ITEM,ITEM,…`.
fn parse_swap(s: &str) -> Result<(String, Vec<SwapItem>), CliError> {
    let bad = |why: &str| {
        CliError::BadInput(format!(
            "--swap `{s}`: {why}; expected NODE=KIND,KIND,…, each KIND alone or with fields, KIND(FIELD: VALUE, …) (e.g. lips=flanagan_radiation,stevens_radiation or 'glottis=ribbon_glottis,ribbon_glottis(variant: Titze1984(qb: 0.0, qp: 0.2))')"
        ))
    };
    let (node, items) = s.split_once('=').ok_or_else(|| bad("no `=`"))?;
    let parts = split_top_level(items).ok_or_else(|| bad("unbalanced brackets or quotes"))?;
    let items: Vec<SwapItem> = parts.iter().filter(|p| !p.trim().is_empty()).map(|p| parse_item(p).map_err(|m| bad(&format!("item `{}`: {m}", p.trim())))).collect::<Result<_, _>>()?;
    if node.trim().is_empty() || items.is_empty() {
        return Err(bad("no node or no item"));
    }
    Ok((node.trim().to_string(), items))
}

fn variants(a: &CompareArgs) -> Result<Vec<Variant>, CliError> {
    let swap = a.swap.as_deref().map(parse_swap).transpose()?;
    let mut out = Vec::new();
    for file in &a.graphs {
        let text = phonate_core::graph::read_input_text(file).map_err(|e| CliError::BadInput(format!("the graph: {e}")))?;
        let stem = file.file_stem().map_or_else(|| file.display().to_string(), |s| s.to_string_lossy().into_owned());
        match &swap {
            None => out.push(Variant { label: stem, file: file.clone(), swap: None, text }),
            Some((node, items)) => {
                for item in items {
                    let t = phonate_core::graph::swap_node_kind(&text, node, &item.kind).map_err(|m| CliError::BadInput(format!("{}: --swap {node}={}: {m}", file.display(), item.text)))?;
                    out.push(Variant { label: format!("{stem}[{node}={}]", item.text), file: file.clone(), swap: Some((node.clone(), item.clone())), text: t });
                }
            }
        }
    }
    Ok(out)
}

/// The `--set` assignments of a variant: the command line's, then its swap item's fields.
fn variant_sets(sets: &[(String, String)], v: &Variant) -> Vec<(String, String)> {
    let mut all = sets.to_vec();
    if let Some((node, item)) = &v.swap {
        all.extend(item.fields.iter().map(|(f, value)| (format!("{node}.{f}"), value.clone())));
    }
    all
}

/// A load error of a variant whose swap item set fields says so.
fn swap_load_error(v: &Variant, e: phonate_core::LoadError) -> CliError {
    match &v.swap {
        Some((node, item)) if !item.fields.is_empty() => {
            let sets: Vec<String> = item.fields.iter().map(|(f, value)| format!("--set {node}.{f}={value}")).collect();
            CliError::BadInput(format!("--swap {node}={} (its fields applied as {}):\n{e}", item.text, sets.join(" ")))
        }
        _ => e.into(),
    }
}

/// A radiated spectrum: probe name, f (Hz), magnitude (dB).
type Spectrum = (String, Vec<f64>, Vec<f64>);

/// The analyses of one variant: AC response, radiation loads, spectrum or a
/// note why none, and the transient's voice measures.
type VariantResult = (AcOutputData, Vec<LoadDeviation>, Option<Spectrum>, Option<String>, Option<Value>);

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

/// The voice measures of a transient as in summary.json, without the long
/// per-cycle and per-second lists.
fn transient_voice(g: &Graph, r: &super::run::RunOutput) -> Option<Value> {
    let mut v = super::run::voice_summary(g, r)?;
    if let Some(m) = v.as_object_mut() {
        m.remove("f0_track");
        m.remove("per_second");
    }
    Some(v)
}

/// The radiated spectrum of a short transient (Hann-windowed FFT of the second
/// half of the first audio probe, after the onset, in dB, up to `f_max_hz`)
/// and its voice measures.
fn transient_spectrum(g: &Graph, f_max_hz: f64) -> Result<(Option<Spectrum>, Option<Value>), CliError> {
    let r = super::run::simulate(g, false)?;
    let voice = transient_voice(g, &r);
    let Some((name, _, _, x)) = r.probes.iter().find(|p| p.2) else { return Ok((None, voice)) };
    let tail = &x[x.len() / 2..];
    if tail.len() < 16 {
        return Ok((None, voice));
    }
    let n_fft = phonate_analysis::spectrum::next_pow2(tail.len());
    let db = phonate_analysis::spectrum::magnitude_db_hann(tail, n_fft);
    let df = r.sample_rate_hz / n_fft as f64;
    let (f, db): (Vec<f64>, Vec<f64>) = db.iter().enumerate().map(|(k, v)| (k as f64 * df, *v)).filter(|(fk, _)| *fk <= f_max_hz).unzip();
    Ok((Some((name.clone(), f, db)), voice))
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

/// Loads one variant and runs its analyses; also gives its constants.
fn analyse_variant(a: &CompareArgs, v: &Variant, sets: &[(String, String)], controls: &[phonate_core::graph::ControlInput]) -> Result<(VariantResult, phonate_core::PhysicalConstants), CliError> {
    let duration = (a.transient_s > 0.0).then_some(a.transient_s);
    let opts = phonate_core::LoadOptions { controls: controls.to_vec(), ..load_options(variant_sets(sets, v), None, duration) };
    let base = v.file.parent().map(Path::to_path_buf).unwrap_or_default();
    let g = Graph::from_str(&v.file.display().to_string(), &v.text, &base, &opts).map_err(|e| swap_load_error(v, e))?;
    let c = Circuit::build(&g)?;
    let ports = resolve_ports(&c, Some(a.ac.input()), Some(a.ac.output()))?;
    let ac = analyse(&c, &ports, a.ac.f_max_hz, a.ac.df_hz)?;
    let dev = radiation_deviations(&g, &c)?;
    let capable = (0..c.element_names().len()).all(|i| c.element(i).transient_capable());
    let (spec, note, voice) = if a.transient_s == 0.0 {
        (None, None, None)
    } else if !capable {
        (None, Some("skipped: the graph has an AC-only node".to_string()), None)
    } else {
        let (spec, voice) = transient_spectrum(&g, a.ac.f_max_hz)?;
        (spec, None, voice)
    };
    Ok(((ac, dev, spec, note, voice), g.constants.clone()))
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
        let (r, k) = analyse_variant(a, v, &sets, &controls)?;
        constants.get_or_insert(k);
        results.push(r);
    }

    let first = &results[0].0.resonances;
    let mut graphs = Vec::new();
    let mut loads = Vec::new();
    for (v, (ac, dev, spec, note, voice)) in vars.iter().zip(&results) {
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
            "swap": v.swap.as_ref().map(swap_json),
            "resonances": res,
            "differences_from_first": diffs,
            "radiation_loads": dv,
        });
        if let Some(n) = note {
            entry["transient"] = json!(n);
        } else if let Some((probe, _, _)) = spec {
            entry["transient"] = json!({"probe": probe, "duration_s": a.transient_s});
        }
        if let Some(voice) = voice {
            entry["voice"] = voice.clone();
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

/// The `swap` entry of compare.json: node, kind and, when the item set any, its fields.
fn swap_json((node, item): &(String, SwapItem)) -> Value {
    let mut j = json!({"node": node, "kind": item.kind});
    if !item.fields.is_empty() {
        j["fields"] = Value::Object(item.fields.iter().map(|(f, v)| (f.clone(), json!(v))).collect());
    }
    j
}

/// One line per graph (its first resonances and radiation deviations), then the files written.
fn print_summary(vars: &[Variant], results: &[VariantResult], dir: &Path, figure: &str, out: &mut dyn Write) {
    for (v, (ac, dev, ..)) in vars.iter().zip(results) {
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
