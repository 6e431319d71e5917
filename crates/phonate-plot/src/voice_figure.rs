//! The voiced-sound figure of Childers Fig. A10.29: glottal area, glottal flow and
//! speech waveform against time, and a wideband spectrogram, stacked in one PNG.

use std::path::Path;

use plotters::prelude::*;

use crate::{ensure_font, tick_label, tick_step, PlotError, CAPTION_PX, LABEL_PX, TITLE_PX};

/// A time series to draw in a waveform panel.
pub struct Trace<'a> {
    pub label: &'a str,
    pub y: &'a [f64],
}

/// The data of the figure: waveforms share `t_ms`; the spectrogram is
/// `db[frame][bin]` at `spec_times_ms[frame]` and `spec_freqs_hz[bin]`.
pub struct VoiceFigure<'a> {
    pub title: &'a str,
    pub t_ms: &'a [f64],
    pub area_cm2: Vec<Trace<'a>>,
    pub flow_cm3_s: &'a [f64],
    pub speech: &'a [f64],
    pub speech_label: &'a str,
    pub spec_times_ms: &'a [f64],
    pub spec_freqs_hz: &'a [f64],
    pub spec_db: &'a [Vec<f64>],
    /// Dynamic range of the spectrogram below its maximum, dB.
    pub spec_range_db: f64,
}

/// A waveform panel: y-axis label and (legend label, samples) series.
type WavePanel<'a> = (&'a str, Vec<(&'a str, &'a [f64])>);

fn bounds(v: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = v.filter(|x| x.is_finite()).fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| (a.min(x), b.max(x)));
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    let pad = 0.05 * (hi - lo).max(1e-12);
    (lo - pad, hi + pad)
}

/// Draws the figure into a PNG of `width` × `height` pixels.
pub fn voice_figure_png(path: &Path, f: &VoiceFigure, width: u32, height: u32) -> Result<(), PlotError> {
    ensure_font();
    let root = BitMapBackend::new(path, (width, height)).into_drawing_area();
    root.fill(&WHITE).map_err(PlotError::from_any)?;
    let root = root.titled(f.title, ("sans-serif", CAPTION_PX)).map_err(PlotError::from_any)?;
    let rows = root.split_evenly((4, 1));
    let (t0, t1) = (f.t_ms.first().copied().unwrap_or(0.0), f.t_ms.last().copied().unwrap_or(1.0).max(f.t_ms.first().copied().unwrap_or(0.0) + 1e-9));
    let colors = [BLUE, RED, RGBColor(0, 140, 0)];
    let panels: [WavePanel; 3] = [
        ("glottal area (cm²)", f.area_cm2.iter().map(|t| (t.label, t.y)).collect()),
        ("glottal flow (cm³/s)", vec![("U_g", f.flow_cm3_s)]),
        (f.speech_label, vec![("speech", f.speech)]),
    ];
    for (area, (y_label, series)) in rows.iter().zip(panels.iter()) {
        let (y0, y1) = bounds(series.iter().flat_map(|s| s.1.iter().copied()));
        let mut chart = ChartBuilder::on(area).margin(8).margin_right(COLOUR_BAR_PX).x_label_area_size(48).y_label_area_size(84).build_cartesian_2d(t0..t1, y0..y1).map_err(PlotError::from_any)?;
        let (x_step, y_step) = (tick_step(t0, t1), tick_step(y0, y1));
        let (fx, fy) = (move |v: &f64| tick_label(*v, x_step), move |v: &f64| tick_label(*v, y_step));
        chart
            .configure_mesh()
            .x_desc("time (ms)")
            .y_desc(*y_label)
            .label_style(("sans-serif", LABEL_PX))
            .axis_desc_style(("sans-serif", TITLE_PX))
            .x_label_formatter(&fx)
            .y_label_formatter(&fy)
            .draw()
            .map_err(PlotError::from_any)?;
        for (k, (label, y)) in series.iter().enumerate() {
            let c = colors[k % colors.len()];
            let drawn = chart.draw_series(LineSeries::new(f.t_ms.iter().zip(y.iter()).map(|(&a, &b)| (a, b)), c.stroke_width(1))).map_err(PlotError::from_any)?;
            if series.len() > 1 {
                drawn.label(*label).legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], c));
            }
        }
        if series.len() > 1 {
            chart.configure_series_labels().background_style(WHITE.mix(0.8)).border_style(BLACK).label_font(("sans-serif", LABEL_PX)).draw().map_err(PlotError::from_any)?;
        }
    }
    spectrogram_panel(&rows[3], f)?;
    root.present().map_err(PlotError::from_any)?;
    Ok(())
}

/// Width kept right of every panel for the spectrogram's colour scale, px.
const COLOUR_BAR_PX: u32 = 150;

/// Viridis (matplotlib's perceptually uniform map) at `v` in 0..=1.
pub fn viridis(v: f64) -> RGBColor {
    use plotters::style::colors::colormaps::{ColorMap, ViridisRGB};
    ViridisRGB.get_color(v.clamp(0.0, 1.0))
}

/// The wideband spectrogram from t = 0 with its colour scale (dB re its maximum).
fn spectrogram_panel<DB: DrawingBackend>(area: &DrawingArea<DB, plotters::coord::Shift>, f: &VoiceFigure) -> Result<(), PlotError> {
    let (main, bar) = area.split_horizontally(area.dim_in_pixel().0 - COLOUR_BAR_PX);
    let s1 = f.spec_times_ms.last().copied().unwrap_or(1.0).max(1e-9);
    let f_max = f.spec_freqs_hz.last().copied().unwrap_or(5000.0);
    let mut chart = ChartBuilder::on(&main).margin(8).x_label_area_size(48).y_label_area_size(84).build_cartesian_2d(0.0..s1, 0.0..f_max).map_err(PlotError::from_any)?;
    let (x_step, y_step) = (tick_step(0.0, s1), tick_step(0.0, f_max));
    let (fx, fy) = (move |v: &f64| tick_label(*v, x_step), move |v: &f64| tick_label(*v, y_step));
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc("time (ms)")
        .y_desc("frequency (Hz)")
        .label_style(("sans-serif", LABEL_PX))
        .axis_desc_style(("sans-serif", TITLE_PX))
        .x_label_formatter(&fx)
        .y_label_formatter(&fy)
        .draw()
        .map_err(PlotError::from_any)?;
    let max_db = f.spec_db.iter().flatten().copied().filter(|v| v.is_finite()).fold(f64::NEG_INFINITY, f64::max);
    let dt = if f.spec_times_ms.len() > 1 { f.spec_times_ms[1] - f.spec_times_ms[0] } else { 1.0 };
    let dfq = if f.spec_freqs_hz.len() > 1 { f.spec_freqs_hz[1] - f.spec_freqs_hz[0] } else { 1.0 };
    let range = f.spec_range_db;
    // Frames are centred on their times; the first (t = 0) is drawn from 0.
    let cells = f.spec_db.iter().zip(f.spec_times_ms).flat_map(|(frame, &t)| {
        frame.iter().zip(f.spec_freqs_hz).map(move |(&db, &fr)| {
            let level = 1.0 - ((max_db - db) / range).clamp(0.0, 1.0);
            Rectangle::new([((t - 0.5 * dt).max(0.0), (fr - 0.5 * dfq).max(0.0)), (t + 0.5 * dt, (fr + 0.5 * dfq).min(f_max))], viridis(level).filled())
        })
    });
    chart.draw_series(cells).map_err(PlotError::from_any)?;
    // The colour scale: 0 dB (the maximum) at the top to −range at the bottom.
    let mut scale = ChartBuilder::on(&bar)
        .caption("dB re max", ("sans-serif", LABEL_PX))
        .margin_top(8)
        .margin_bottom(56)
        .margin_left(8)
        .right_y_label_area_size(56)
        .build_cartesian_2d(0.0..1.0, -range..0.0)
        .map_err(PlotError::from_any)?;
    let fdb = move |v: &f64| tick_label(*v, tick_step(-range, 0.0));
    scale
        .configure_mesh()
        .disable_mesh()
        .disable_x_axis()
        .label_style(("sans-serif", LABEL_PX))
        .axis_desc_style(("sans-serif", TITLE_PX))
        .y_label_formatter(&fdb)
        .draw()
        .map_err(PlotError::from_any)?;
    let steps = 100;
    scale
        .draw_series((0..steps).map(|i| {
            let (a, b) = (-range + range * i as f64 / steps as f64, -range + range * (i + 1) as f64 / steps as f64);
            Rectangle::new([(0.0, a), (1.0, b)], viridis((i as f64 + 0.5) / steps as f64).filled())
        }))
        .map_err(PlotError::from_any)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn when_drawing_synthetic_voice_expect_png_file() {
        let t: Vec<f64> = (0..400).map(|i| i as f64 * 0.05).collect();
        let y: Vec<f64> = t.iter().map(|x| (x * 0.8).sin().max(0.0)).collect();
        let db = vec![vec![0.0, -10.0, -20.0]; 10];
        let times: Vec<f64> = (0..10).map(|i| i as f64 * 2.0).collect();
        let freqs = vec![0.0, 2500.0, 5000.0];
        let fig = VoiceFigure {
            title: "test",
            t_ms: &t,
            area_cm2: vec![Trace { label: "A_g1", y: &y }, Trace { label: "A_g2", y: &y }],
            flow_cm3_s: &y,
            speech: &y,
            speech_label: "p (dyn/cm²)",
            spec_times_ms: &times,
            spec_freqs_hz: &freqs,
            spec_db: &db,
            spec_range_db: 50.0,
        };
        let dir = std::env::temp_dir().join("phonate_voice_figure_test");
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("voice.png");
        voice_figure_png(&p, &fig, 800, 900).unwrap();
        assert_eq!(&std::fs::read(&p).unwrap()[..4], &[0x89, b'P', b'N', b'G']);
    }
}
