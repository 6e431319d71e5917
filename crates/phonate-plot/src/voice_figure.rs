//! The voiced-sound figure of Childers Fig. A10.29: glottal area, glottal flow and
//! speech waveform against time, and a wideband spectrogram, stacked in one
//! figure; below the waveforms the F0 contour of the whole run (one point per
//! cycle), and over the spectrogram the formant tracks of a moving tract.

use plotters::coord::Shift;
use plotters::prelude::*;

use crate::{ensure_font, legend_strip, render, tick_label, tick_step, Canvas, PlotError, CAPTION_PX, LABEL_PX, STRIP_PX, TITLE_PX};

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
    /// The F0 contour, (t_ms, f0_hz) per cycle over the whole run (no panel when empty).
    pub f0_track: &'a [(f64, f64)],
    /// Formant tracks over the spectrogram: (t_ms, resonance frequencies in
    /// Hz, lowest first) per frame (none drawn when empty).
    pub formants: &'a [(f64, Vec<f64>)],
    /// The long-term spectrum of the speech, (f_hz, dB re its maximum) per
    /// bin to f_s/2, so noise above the spectrogram's 5 kHz shows (no panel when empty).
    pub spectrum: &'a [(f64, f64)],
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

/// Draws the figure, `width` × `height` px at the base resolution.
pub fn voice_figure(canvas: &Canvas, f: &VoiceFigure, width: u32, height: u32) -> Result<(), PlotError> {
    ensure_font();
    render!(canvas, (width, height), draw_voice(canvas, f))
}

/// Wider gaps between cycles of the F0 track are voicing breaks (not joined), ms.
const F0_GAP_MS: f64 = 30.0;

fn draw_voice<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, c: &Canvas, f: &VoiceFigure) -> Result<(), PlotError> {
    root.fill(&WHITE).map_err(PlotError::from_any)?;
    let root = root.titled(f.title, ("sans-serif", c.font(CAPTION_PX))).map_err(PlotError::from_any)?;
    let with_f0 = !f.f0_track.is_empty();
    let with_spectrum = !f.spectrum.is_empty();
    let rows = root.split_evenly((4 + usize::from(with_f0) + usize::from(with_spectrum), 1));
    let (t0, t1) = (f.t_ms.first().copied().unwrap_or(0.0), f.t_ms.last().copied().unwrap_or(1.0).max(f.t_ms.first().copied().unwrap_or(0.0) + 1e-9));
    let colors = [BLUE, RED, RGBColor(0, 140, 0)];
    let panels: [WavePanel; 3] = [
        ("glottal area (cm²)", f.area_cm2.iter().map(|t| (t.label, t.y)).collect()),
        ("glottal flow (cm³/s)", vec![("U_g", f.flow_cm3_s)]),
        (f.speech_label, vec![("speech", f.speech)]),
    ];
    for (area, (y_label, series)) in rows.iter().zip(panels.iter()) {
        let (plot, strip) = area.split_horizontally(area.dim_in_pixel().0.saturating_sub(c.px(STRIP_PX)));
        let (y0, y1) = bounds(series.iter().flat_map(|s| s.1.iter().copied()));
        let mut chart = ChartBuilder::on(&plot).margin(c.px(8)).x_label_area_size(c.px(48)).y_label_area_size(c.px(84)).build_cartesian_2d(t0..t1, y0..y1).map_err(PlotError::from_any)?;
        mesh(&mut chart, c, "time (ms)", y_label, (t0, t1), (y0, y1))?;
        let mut entries = Vec::new();
        for (k, (label, y)) in series.iter().enumerate() {
            let col = colors[k % colors.len()];
            chart.draw_series(LineSeries::new(f.t_ms.iter().zip(y.iter()).map(|(&a, &b)| (a, b)), col.stroke_width(c.px(1)))).map_err(PlotError::from_any)?;
            entries.push((*label, col));
        }
        if series.len() > 1 {
            legend_strip(&strip, c, &entries)?;
        }
    }
    if with_f0 {
        f0_panel(&rows[3], c, f)?;
    }
    let last = rows.len() - 1 - usize::from(with_spectrum);
    spectrogram_panel(&rows[last], c, f)?;
    if with_spectrum {
        spectrum_panel(&rows[last + 1], c, f)?;
    }
    Ok(())
}

/// The long-term spectrum of the speech, dB re its maximum, to f_s/2 (60 dB shown).
fn spectrum_panel<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, c: &Canvas, f: &VoiceFigure) -> Result<(), PlotError> {
    let (plot, _) = area.split_horizontally(area.dim_in_pixel().0.saturating_sub(c.px(STRIP_PX)));
    let f_max = f.spectrum.last().map_or(1.0, |p| p.0).max(1e-9);
    let (y0, y1) = (-80.0, 5.0);
    let mut chart = ChartBuilder::on(&plot).margin(c.px(8)).x_label_area_size(c.px(48)).y_label_area_size(c.px(84)).build_cartesian_2d(0.0..f_max, y0..y1).map_err(PlotError::from_any)?;
    mesh(&mut chart, c, "frequency (Hz)", "spectrum (dB re max)", (0.0, f_max), (y0, y1))?;
    let pts = f.spectrum.iter().map(|&(fr, db)| (fr, db.max(y0)));
    chart.draw_series(LineSeries::new(pts, BLUE.stroke_width(c.px(1)))).map_err(PlotError::from_any)?;
    Ok(())
}

/// The axes of a panel: labels, plain tick labels, the figure's text sizes.
fn mesh<DB: DrawingBackend>(chart: &mut ChartContext<DB, Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>>, c: &Canvas, x_desc: &str, y_desc: &str, x: (f64, f64), y: (f64, f64)) -> Result<(), PlotError> {
    let (x_step, y_step) = (tick_step(x.0, x.1), tick_step(y.0, y.1));
    let (fx, fy) = (move |v: &f64| tick_label(*v, x_step), move |v: &f64| tick_label(*v, y_step));
    chart
        .configure_mesh()
        .x_desc(x_desc)
        .y_desc(y_desc)
        .label_style(("sans-serif", c.font(LABEL_PX)))
        .axis_desc_style(("sans-serif", c.font(TITLE_PX)))
        .x_label_formatter(&fx)
        .y_label_formatter(&fy)
        .draw()
        .map_err(PlotError::from_any)
}

/// The F0 contour over the whole run, on the spectrogram's time axis: one
/// point per cycle, joined except across voicing breaks.
fn f0_panel<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, c: &Canvas, f: &VoiceFigure) -> Result<(), PlotError> {
    let (plot, _) = area.split_horizontally(area.dim_in_pixel().0.saturating_sub(c.px(STRIP_PX)));
    let s1 = f.spec_times_ms.last().copied().unwrap_or(1.0).max(f.f0_track.last().map_or(0.0, |p| p.0)).max(1e-9);
    let (y0, y1) = bounds(f.f0_track.iter().map(|p| p.1));
    let mut chart = ChartBuilder::on(&plot).margin(c.px(8)).x_label_area_size(c.px(48)).y_label_area_size(c.px(84)).build_cartesian_2d(0.0..s1, y0..y1).map_err(PlotError::from_any)?;
    mesh(&mut chart, c, "time (ms)", "F0 (Hz)", (0.0, s1), (y0, y1))?;
    let mut run: Vec<(f64, f64)> = Vec::new();
    for (k, &p) in f.f0_track.iter().enumerate() {
        if k > 0 && p.0 - f.f0_track[k - 1].0 > F0_GAP_MS {
            chart.draw_series(LineSeries::new(std::mem::take(&mut run), BLUE.stroke_width(c.px(2)))).map_err(PlotError::from_any)?;
        }
        run.push(p);
    }
    chart.draw_series(LineSeries::new(run, BLUE.stroke_width(c.px(2)))).map_err(PlotError::from_any)?;
    chart.draw_series(f.f0_track.iter().map(|&p| Circle::new(p, c.px(2), BLUE.filled()))).map_err(PlotError::from_any)?;
    Ok(())
}


/// Viridis (matplotlib's perceptually uniform map) at `v` in 0..=1.
pub fn viridis(v: f64) -> RGBColor {
    use plotters::style::colors::colormaps::{ColorMap, ViridisRGB};
    ViridisRGB.get_color(v.clamp(0.0, 1.0))
}

/// The wideband spectrogram from t = 0 with its colour scale (dB re its maximum).
fn spectrogram_panel<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, c: &Canvas, f: &VoiceFigure) -> Result<(), PlotError> {
    let (main, bar) = area.split_horizontally(area.dim_in_pixel().0.saturating_sub(c.px(STRIP_PX)));
    let s1 = f.spec_times_ms.last().copied().unwrap_or(1.0).max(1e-9);
    let f_max = f.spec_freqs_hz.last().copied().unwrap_or(5000.0);
    let mut chart = ChartBuilder::on(&main).margin(c.px(8)).x_label_area_size(c.px(48)).y_label_area_size(c.px(84)).build_cartesian_2d(0.0..s1, 0.0..f_max).map_err(PlotError::from_any)?;
    let (x_step, y_step) = (tick_step(0.0, s1), tick_step(0.0, f_max));
    let (fx, fy) = (move |v: &f64| tick_label(*v, x_step), move |v: &f64| tick_label(*v, y_step));
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc("time (ms)")
        .y_desc("frequency (Hz)")
        .label_style(("sans-serif", c.font(LABEL_PX)))
        .axis_desc_style(("sans-serif", c.font(TITLE_PX)))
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
    // Formant tracks: the k-th resonance of each frame joined to the next
    // frame's, white over black so they read on every colour of the map.
    let n_tracks = f.formants.iter().map(|p| p.1.len()).max().unwrap_or(0);
    for k in 0..n_tracks {
        let pts: Vec<(f64, f64)> = f.formants.iter().filter_map(|(t, fs)| fs.get(k).filter(|&&fk| fk <= f_max).map(|&fk| (*t, fk))).collect();
        chart.draw_series(LineSeries::new(pts.clone(), BLACK.stroke_width(c.px(4)))).map_err(PlotError::from_any)?;
        chart.draw_series(LineSeries::new(pts, WHITE.stroke_width(c.px(2)))).map_err(PlotError::from_any)?;
    }
    // The colour scale: 0 dB (the maximum) at the top to −range at the bottom.
    let mut scale = ChartBuilder::on(&bar)
        .caption("dB re max", ("sans-serif", c.font(LABEL_PX)))
        .margin_top(c.px(8))
        .margin_bottom(c.px(56))
        .margin_left(c.px(8))
        .margin_right(c.px(60))
        .right_y_label_area_size(c.px(64))
        .build_cartesian_2d(0.0..1.0, -range..0.0)
        .map_err(PlotError::from_any)?;
    let fdb = move |v: &f64| tick_label(*v, tick_step(-range, 0.0));
    scale
        .configure_mesh()
        .disable_mesh()
        .disable_x_axis()
        .label_style(("sans-serif", c.font(LABEL_PX)))
        .axis_desc_style(("sans-serif", c.font(TITLE_PX)))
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
            f0_track: &[(1.0, 120.0), (9.0, 125.0)],
            formants: &[(0.0, vec![700.0, 1200.0]), (18.0, vec![750.0, 1100.0])],
            spectrum: &[(0.0, -20.0), (1000.0, 0.0), (22050.0, -60.0)],
        };
        let dir = std::env::temp_dir().join("phonate_voice_figure_test");
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("voice.png");
        voice_figure(&Canvas::png(&p), &fig, 800, 900).unwrap();
        assert_eq!(&std::fs::read(&p).unwrap()[..4], &[0x89, b'P', b'N', b'G']);
    }
}
