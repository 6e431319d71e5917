//! `phonate animate GRAPH --out DIR`: an animated GIF of the vocal folds of the
//! graph's kinematic glottis (Childers A10.8: "the animation of vocal fold
//! vibration"), with the projected/minimum area, contact area and EGG traces
//! and a cursor at each frame's time.
//!
//! Writes `DIR/folds.gif` (all frames), `DIR/folds_frame.png` (the frame of
//! widest minimum area) and `DIR/glottograms.csv` (the traces). The traces are
//! the glottis's own kinematic glottograms (they do not depend on the tract),
//! so no transient run is needed; the output is deterministic.

use std::io::Write;
use std::path::PathBuf;

use clap::Args;
use phonate_glottogram::{displacement_grid_cm, glottograms, FoldDisplacement, Sampling};
use phonate_nodes::glottis::ribbon::RibbonGlottisSpec;
use phonate_plot::folds::{fold_frame, fold_gif, FoldAnimation, Trace, TracePanel};

use super::{load_graph, refuse_time_options, GraphArgs};
use crate::outdir::OutDir;
use crate::output;
use crate::CliError;

#[derive(Args, Debug)]
pub struct AnimateArgs {
    #[command(flatten)]
    pub graph: GraphArgs,
    /// Output directory.
    #[arg(long)]
    pub out: PathBuf,
    /// Glottis node to animate (default: the only ribbon_glottis node).
    #[arg(long)]
    pub node: Option<String>,
    /// Frames per vibratory cycle.
    #[arg(long, default_value_t = 24)]
    pub frames_per_cycle: usize,
    /// Number of cycles.
    #[arg(long, default_value_t = 1)]
    pub cycles: usize,
    /// Image width, pixels at 100 dpi (scaled by --dpi).
    #[arg(long, default_value_t = 800)]
    pub width: u32,
    /// Image height, pixels at 100 dpi (scaled by --dpi).
    #[arg(long, default_value_t = 600)]
    pub height: u32,
    /// The still frame's format (folds_frame.png or .svg) and the resolution of both figures.
    #[command(flatten)]
    pub figure: super::plot::FigureArgs,
}

/// Largest image side: a frame is held as RGB in memory (8192² is 200 MB).
const MAX_SIDE_PX: u32 = 8192;
/// Most frames in one animation (every frame is rendered and kept in the GIF).
const MAX_FRAMES: usize = 10_000;

/// Samples of the traces per cycle (smooth curves at any F0).
const TRACE_SAMPLES_PER_CYCLE: usize = 400;

pub fn run(a: &AnimateArgs, out: &mut dyn Write) -> Result<(), CliError> {
    if a.frames_per_cycle < 2 || a.cycles < 1 {
        return Err(CliError::BadInput(format!("--frames-per-cycle must be >= 2 and --cycles >= 1, got {} and {}", a.frames_per_cycle, a.cycles)));
    }
    if a.width < 200 || a.height < 200 || a.width > MAX_SIDE_PX || a.height > MAX_SIDE_PX {
        return Err(CliError::BadInput(format!("--width and --height must be 200 to {MAX_SIDE_PX} pixels, got {} x {}", a.width, a.height)));
    }
    let scale = a.figure.dpi / phonate_plot::BASE_DPI;
    if (a.width.max(a.height) as f64 * scale) > MAX_SIDE_PX as f64 {
        return Err(CliError::BadInput(format!("--width {} x --height {} at --dpi {} is more than {MAX_SIDE_PX} pixels a side", a.width, a.height, a.figure.dpi)));
    }
    if a.frames_per_cycle.saturating_mul(a.cycles) > MAX_FRAMES {
        return Err(CliError::BadInput(format!("--frames-per-cycle {} × --cycles {} is more than {MAX_FRAMES} frames", a.frames_per_cycle, a.cycles)));
    }
    refuse_time_options("animate", &a.graph, "it draws the kinematic model over --cycles cycles of its own f0")?;
    let g = load_graph(&a.graph)?;
    let ribbons: Vec<_> = g.nodes.iter().filter(|n| n.info.kind == "ribbon_glottis").collect();
    let node = match &a.node {
        Some(name) => g.nodes.iter().find(|n| &n.name == name).ok_or_else(|| CliError::BadInput(format!("{}: no node named `{name}`", g.file)))?,
        None if ribbons.len() == 1 => ribbons[0],
        None if ribbons.is_empty() => return Err(CliError::BadInput(format!("{}: animate needs a ribbon_glottis node (mass models are not animated yet)", g.file))),
        None => return Err(CliError::BadInput(format!("{}: several ribbon_glottis nodes; choose one with --node", g.file))),
    };
    if node.info.kind != "ribbon_glottis" {
        return Err(CliError::BadInput(format!("{}: node `{}` is a {}, animate needs a ribbon_glottis", g.file, node.name, node.info.kind)));
    }
    let opts = ron::Options::default().with_default_extension(ron::extensions::Extensions::IMPLICIT_SOME);
    let spec: std::collections::BTreeMap<String, RibbonGlottisSpec> =
        opts.from_str(&node.ron).map_err(|e| CliError::BadInput(format!("{}: node `{}`: {e}", g.file, node.name)))?;
    let spec = spec.into_values().next().ok_or_else(|| CliError::BadInput(format!("{}: node `{}` has no spec", g.file, node.name)))?;
    let (kin, grid, contact, egg) = spec.glottograph().map_err(|p| {
        let msgs: Vec<String> = p.iter().map(|q| format!("{}: {}", q.field.as_deref().unwrap_or("-"), q.message)).collect();
        CliError::BadInput(format!("{}: node `{}`: {}", g.file, node.name, msgs.join("; ")))
    })?;

    let f0 = kin.f0_hz();
    let traces = glottograms(&kin, &grid, &contact, &egg, &Sampling::cycles(f0, a.cycles, TRACE_SAMPLES_PER_CYCLE));
    let n_frames = a.frames_per_cycle * a.cycles;
    let frame_t_s: Vec<f64> = (0..n_frames).map(|i| i as f64 / (a.frames_per_cycle as f64 * f0)).collect();
    let frames: Vec<Vec<f64>> = frame_t_s.iter().map(|&t| displacement_grid_cm(&kin, &grid, t)).collect();
    let (l, th) = (kin.length_cm(), kin.thickness_cm());
    let y_cm: Vec<f64> = (0..grid.n_length).map(|j| grid.y_cm(l, j)).collect();
    let z_cm: Vec<f64> = (0..grid.n_depth).map(|k| grid.z_cm(th, k)).collect();
    let title = format!("{} ({}): f = {f0} Hz", node.name, g.file.rsplit('/').next().unwrap_or(&g.file));
    let anim = FoldAnimation {
        title: &title,
        y_cm: &y_cm,
        z_cm: &z_cm,
        length_cm: l,
        thickness_cm: th,
        frames_xi_cm: &frames,
        frame_t_s: &frame_t_s,
        t_s: &traces.t_s,
        panels: vec![
            TracePanel { y_label: "cm²", traces: vec![Trace { label: "projected A", values: &traces.projected_area_cm2 }, Trace { label: "minimum A", values: &traces.minimum_area_cm2 }] },
            TracePanel { y_label: "cm²", traces: vec![Trace { label: "contact area A_c", values: &traces.contact_area_cm2 }] },
            TracePanel { y_label: "ratio", traces: vec![Trace { label: "EGG k₁/(A_c + k₂)", values: &traces.egg }] },
        ],
        lateral_scale: 4.0,
    };
    a.figure.canvas(std::path::Path::new("."), "folds_frame")?;
    let od = OutDir::begin(&a.out)?;
    let frame = a.figure.canvas(od.path(), "folds_frame")?;
    let gif = phonate_plot::Canvas { path: od.path().join("folds.gif"), format: phonate_plot::Format::Png, dpi: a.figure.dpi };
    let frame_name = format!("folds_frame.{}", frame.format.extension());
    // Frame delay: the cycle is slowed to last about one second per cycle.
    let delay_ms = (1000 / a.frames_per_cycle as u32).max(20);
    fold_gif(&gif, &anim, a.width, a.height, delay_ms).map_err(|e| od.failed(&format!("cannot write folds.gif: {e}")))?;
    let widest = (0..n_frames)
        .max_by(|&i, &j| phonate_glottogram::minimum_area_cm2(&kin, &grid, frame_t_s[i]).total_cmp(&phonate_glottogram::minimum_area_cm2(&kin, &grid, frame_t_s[j])))
        .unwrap_or(0);
    fold_frame(&frame, &anim, widest, a.width, a.height).map_err(|e| od.failed(&format!("cannot write {frame_name}: {e}")))?;
    let names = ["projected_area_cm2", "minimum_area_cm2", "contact_area_cm2", "egg_rel"].map(String::from);
    let cols = [traces.projected_area_cm2.clone(), traces.minimum_area_cm2.clone(), traces.contact_area_cm2.clone(), traces.egg.clone()];
    let mut csv = od.create("glottograms.csv")?;
    output::write_signals_csv(&mut csv, 1.0 / (f0 * TRACE_SAMPLES_PER_CYCLE as f64), &names, &cols).map_err(|e| od.failed(&format!("cannot write glottograms.csv: {e}")))?;
    drop(csv);
    let (gif, png) = (od.final_path("folds.gif"), od.final_path(&frame_name));
    od.commit()?;
    let _ = writeln!(out, "{}: {n_frames} frames of node `{}` -> {}, {}", g.file, node.name, gif.display(), png.display());
    Ok(())
}
