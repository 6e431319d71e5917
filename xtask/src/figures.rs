//! Documentation figures: the AC response (glottis → lips.flow, dB) of every
//! graph in `graphs/` with a default AC analysis, as `docs/figures/<graph>_ac.png`.

use std::path::PathBuf;

use anyhow::Result;
use phonate_cli::commands::ac;
use phonate_core::circuit::Circuit;
use phonate_core::{Graph, LoadOptions};
use phonate_plot::lines::{stacked_png, Panel, Series};

/// Writes the figures; returns the files written.
pub fn refresh() -> Result<Vec<PathBuf>> {
    phonate_nodes::link();
    let dir = crate::repo_root().join("docs").join("figures");
    std::fs::create_dir_all(&dir)?;
    let mut written = Vec::new();
    for path in crate::example_graphs() {
        let g = Graph::load(&path, &LoadOptions::default()).map_err(|e| anyhow::anyhow!("{e}"))?;
        let c = Circuit::build(&g).map_err(|e| anyhow::anyhow!("{e}"))?;
        let Ok(ports) = ac::resolve_ports(&c, None, None) else { continue };
        let r = ac::analyse(&c, &ports, 5000.0, 2.0).map_err(|e| anyhow::anyhow!("{}", e.message()))?;
        let stem = path.file_stem().and_then(|s| s.to_str()).unwrap_or("graph");
        let out = dir.join(format!("{stem}_ac.png"));
        let formants: Vec<String> = r.resonances.iter().take(4).map(|x| format!("{:.0}", x.f_hz)).collect();
        let title = format!("{stem}.ron: lip flow per unit glottal flow (resonances {} Hz)", formants.join(", "));
        let panel = Panel { y_label: "|U_lips / U_glottis| (dB)", series: vec![Series { label: stem, x: &r.f_hz, y: &r.magnitude_db }] };
        stacked_png(&out, &title, "frequency (Hz)", &[panel], 900, 420).map_err(|e| anyhow::anyhow!("{e}"))?;
        written.push(out);
    }
    Ok(written)
}
