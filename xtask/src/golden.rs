//! Golden summaries of every graph in `graphs/`: probe RMS of a transient run,
//! AC resonances and bandwidths (glottis → lips.flow), and the voice measures
//! (F0, quotients) when `summary.json` has them, rounded so that the files only
//! change when the physics does. `cargo xtask golden` writes them to
//! `tests/golden/<graph>.json`; `xtask/tests/golden.rs` compares fresh
//! summaries against the committed files.

use std::path::Path;

use anyhow::{Context, Result};
use phonate_cli::commands::{ac, run};
use phonate_core::circuit::Circuit;
use phonate_core::{Graph, LoadOptions};
use serde_json::{json, Map, Value};

/// Longest simulated time per graph, s: long enough for several pitch periods
/// and for the tract's impulse response to decay, short enough for a test.
pub const MAX_DURATION_S: f64 = 0.2;
/// AC grid of the golden resonances, Hz.
pub const AC_F_MAX_HZ: f64 = 5000.0;
pub const AC_DF_HZ: f64 = 1.0;

/// The command that refreshes the golden files.
pub const GOLDEN_COMMAND: &str = "cargo xtask golden";

/// Rounds to `digits` significant digits.
pub fn round_sig(v: f64, digits: i32) -> f64 {
    if v == 0.0 || !v.is_finite() {
        return v;
    }
    // Through decimal text, so the JSON shows 114.3 and not 114.30000000000001.
    format!("{:.*e}", (digits - 1).max(0) as usize, v).parse().unwrap_or(v)
}

/// Rounds to one decimal (0.1 Hz), through decimal text.
fn round_tenth(v: f64) -> f64 {
    if !v.is_finite() {
        return v;
    }
    format!("{v:.1}").parse().unwrap_or(v)
}

/// The golden summary of one graph file.
pub fn summary(path: &Path) -> Result<Value> {
    phonate_nodes::link();
    let text = std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    let name = path.file_name().and_then(|n| n.to_str()).unwrap_or_default().to_string();
    let base = path.parent().unwrap_or(Path::new("."));
    let probe = Graph::from_str(&name, &text, base, &LoadOptions::default()).map_err(|e| anyhow::anyhow!("{e}"))?;
    let duration = probe.solver.duration_s.min(MAX_DURATION_S);
    let g = Graph::from_str(&name, &text, base, &LoadOptions { duration_s: Some(duration), ..Default::default() }).map_err(|e| anyhow::anyhow!("{e}"))?;
    let r = run::simulate(&g, false).map_err(|e| anyhow::anyhow!("{}: {}", name, e.message()))?;
    let full = run::summary_json(&r, run::summary_extra(&g, &r));
    let mut probes = Map::new();
    for (pname, unit, _, x) in &r.probes {
        let rms = (x.iter().map(|v| v * v).sum::<f64>() / x.len().max(1) as f64).sqrt();
        probes.insert(pname.clone(), json!({"unit": unit, "rms": round_sig(rms, 4)}));
    }
    let c = Circuit::build(&g).map_err(|e| anyhow::anyhow!("{e}"))?;
    let ac_value = match ac::resolve_ports(&c, None, None) {
        Ok(ports) => {
            let a = ac::analyse(&c, &ports, AC_F_MAX_HZ, AC_DF_HZ).map_err(|e| anyhow::anyhow!("{}: AC: {}", name, e.message()))?;
            let res: Vec<Value> = a.resonances.iter().map(|x| json!({"f_hz": round_tenth(x.f_hz), "bandwidth_hz": round_tenth(x.bandwidth_hz)})).collect();
            json!({"input": "glottis", "output": "lips.flow", "f_max_hz": AC_F_MAX_HZ, "resonances": res})
        }
        // No `glottis` node or no `lips.flow` output: no default AC analysis.
        Err(_) => Value::Null,
    };
    let mut out = json!({
        "graph": name,
        "refresh": GOLDEN_COMMAND,
        "sample_rate_hz": r.sample_rate_hz,
        "duration_s": r.duration_s,
        "steps": r.steps,
        "probes": probes,
        "ac": ac_value,
    });
    if let Some(voice) = full.get("voice").and_then(Value::as_object) {
        // The per-cycle F0 track is a signal, not a summary, and the per-second
        // measures repeat the measures on parts of the run: the goldens keep the measures.
        // Jitter and shimmer of a constant graph are rounding-level noise: tests/tests/perturbation.rs checks them.
        let rounded: Map<String, Value> = voice.iter().filter(|(k, _)| !matches!(k.as_str(), "f0_track" | "per_second" | "perturbation")).map(|(k, v)| (k.clone(), v.as_f64().map_or(v.clone(), |x| json!(round_sig(x, 4))))).collect();
        out["voice"] = Value::Object(rounded);
    }
    Ok(out)
}

/// Golden file of a graph: `tests/golden/<stem>.json`.
pub fn golden_path(graph: &Path) -> std::path::PathBuf {
    let stem = graph.file_stem().and_then(|s| s.to_str()).unwrap_or_default();
    crate::repo_root().join("tests").join("golden").join(format!("{stem}.json"))
}

/// Compares a fresh summary with a golden one; returns every difference.
/// Tolerances: probe RMS 1e-3 relative (4 significant digits round by at most
/// 5e-4); resonance frequencies and bandwidths 0.15 Hz (rounding to 0.1 Hz moves
/// a value by at most 0.05 Hz, the rest is room for floating-point noise on
/// another machine); voice measures 1e-3 relative (4 significant digits).
pub fn compare(fresh: &Value, golden: &Value) -> Vec<String> {
    let mut d = Vec::new();
    let name = fresh["graph"].as_str().unwrap_or("?");
    for key in ["sample_rate_hz", "steps"] {
        if fresh[key] != golden[key] {
            d.push(format!("{name}: {key} {} (golden {})", fresh[key], golden[key]));
        }
    }
    let rel = |a: f64, b: f64| if a == b { 0.0 } else { (a - b).abs() / a.abs().max(b.abs()) };
    let (fp, gp) = (fresh["probes"].as_object(), golden["probes"].as_object());
    match (fp, gp) {
        (Some(fp), Some(gp)) => {
            let (fk, gk): (Vec<&String>, Vec<&String>) = (fp.keys().collect(), gp.keys().collect());
            if fk != gk {
                d.push(format!("{name}: probes {fk:?} (golden {gk:?})"));
            }
            for (k, v) in fp {
                let (a, b) = (v["rms"].as_f64().unwrap_or(f64::NAN), gp.get(k).and_then(|g| g["rms"].as_f64()).unwrap_or(f64::NAN));
                if !(rel(a, b) <= 1e-3) {
                    d.push(format!("{name}: probe `{k}` RMS {a:e} (golden {b:e})"));
                }
            }
        }
        _ => d.push(format!("{name}: probes missing")),
    }
    let (fr, gr) = (fresh["ac"]["resonances"].as_array(), golden["ac"]["resonances"].as_array());
    match (fr, gr) {
        (None, None) => {}
        (Some(fr), Some(gr)) if fr.len() == gr.len() => {
            for (i, (a, b)) in fr.iter().zip(gr).enumerate() {
                for key in ["f_hz", "bandwidth_hz"] {
                    let (x, y) = (a[key].as_f64().unwrap_or(f64::NAN), b[key].as_f64().unwrap_or(f64::NAN));
                    if !((x - y).abs() <= 0.15) {
                        d.push(format!("{name}: resonance {} {key} {x} (golden {y})", i + 1));
                    }
                }
            }
        }
        _ => d.push(format!("{name}: AC resonances {} (golden {})", fresh["ac"], golden["ac"])),
    }
    if let Some(fv) = fresh["voice"].as_object() {
        for (k, v) in fv {
            let (a, b) = (v.as_f64(), golden["voice"][k].as_f64());
            if let (Some(a), Some(b)) = (a, b) {
                if !(rel(a, b) <= 1e-3) {
                    d.push(format!("{name}: voice {k} {a} (golden {b})"));
                }
            } else if golden["voice"][k] != *v {
                d.push(format!("{name}: voice {k} {v} (golden {})", golden["voice"][k]));
            }
        }
    } else if !golden["voice"].is_null() {
        d.push(format!("{name}: voice measures missing (golden {})", golden["voice"]));
    }
    d
}

/// Writes the golden file of every graph; returns the files written.
pub fn refresh() -> Result<Vec<std::path::PathBuf>> {
    let mut written = Vec::new();
    for g in crate::example_graphs() {
        let s = summary(&g)?;
        let p = golden_path(&g);
        std::fs::create_dir_all(p.parent().unwrap())?;
        std::fs::write(&p, serde_json::to_string_pretty(&s)? + "\n").with_context(|| format!("writing {}", p.display()))?;
        written.push(p);
    }
    Ok(written)
}
