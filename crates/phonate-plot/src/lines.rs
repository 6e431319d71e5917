//! Stacked line panels sharing one x axis (waveforms against time, responses
//! against frequency).

use plotters::coord::Shift;
use plotters::prelude::*;

use crate::{ensure_font, legend_strip, render, strip_px, tick_label, tick_step, Canvas, PlotError, CAPTION_PX, LABEL_PX, TITLE_PX};

/// One curve of a panel.
pub struct Series<'a> {
    pub label: &'a str,
    pub x: &'a [f64],
    pub y: &'a [f64],
}

/// One panel: a y-axis label and its curves.
pub struct Panel<'a> {
    pub y_label: &'a str,
    pub series: Vec<Series<'a>>,
}

pub(crate) const COLORS: [RGBColor; 6] = [BLUE, RED, RGBColor(0, 140, 0), MAGENTA, RGBColor(230, 140, 0), BLACK];

fn range(v: impl Iterator<Item = f64>) -> (f64, f64) {
    padded_range(v, 0.05)
}

/// The finite extent of `v` widened by `pad` of its span on each side
/// ((0, 1) when empty, ±1 around a constant).
pub(crate) fn padded_range(v: impl Iterator<Item = f64>, pad: f64) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for x in v.filter(|x| x.is_finite()) {
        lo = lo.min(x);
        hi = hi.max(x);
    }
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    if hi - lo < 1e-12 * lo.abs().max(hi.abs()).max(1e-300) {
        return (lo - 1.0, hi + 1.0);
    }
    let pad = pad * (hi - lo);
    (lo - pad, hi + pad)
}

/// Draws panels stacked vertically, `width` × `height` px at the base
/// resolution; a panel of several curves has its legend in a strip to the
/// right of the plot.
pub fn stacked(canvas: &Canvas, title: &str, x_label: &str, panels: &[Panel], width: u32, height: u32) -> Result<(), PlotError> {
    ensure_font();
    render!(canvas, (width, height), draw_stacked(canvas, title, x_label, panels))
}

/// [`stacked`] into a PNG at the base resolution (`phonate fit`'s figures).
pub fn stacked_png(path: &std::path::Path, title: &str, x_label: &str, panels: &[Panel], width: u32, height: u32) -> Result<(), PlotError> {
    stacked(&Canvas::png(path), title, x_label, panels, width, height)
}

fn draw_stacked<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, c: &Canvas, title: &str, x_label: &str, panels: &[Panel]) -> Result<(), PlotError> {
    root.fill(&WHITE).map_err(PlotError::from_any)?;
    let root = root.titled(title, ("sans-serif", c.font(CAPTION_PX))).map_err(PlotError::from_any)?;
    let legend = panels.iter().any(|p| p.series.len() > 1);
    let strip = c.px(strip_px(&panels.iter().filter(|p| p.series.len() > 1).flat_map(|p| p.series.iter().map(|s| s.label)).collect::<Vec<_>>()));
    let areas = root.split_evenly((panels.len().max(1), 1));
    for (panel, area) in panels.iter().zip(areas.iter()) {
        let (plot, strip) = if legend { area.split_horizontally(area.dim_in_pixel().0.saturating_sub(strip)) } else { (area.clone(), area.clone()) };
        let (x0, x1) = range(panel.series.iter().flat_map(|s| s.x.iter().copied()));
        let (y0, y1) = range(panel.series.iter().flat_map(|s| s.y.iter().copied()));
        let mut chart = ChartBuilder::on(&plot)
            .margin(c.px(8))
            .x_label_area_size(c.px(48))
            .y_label_area_size(c.px(84))
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(PlotError::from_any)?;
        let (x_step, y_step) = (tick_step(x0, x1), tick_step(y0, y1));
        let (fx, fy) = (move |v: &f64| tick_label(*v, x_step), move |v: &f64| tick_label(*v, y_step));
        chart
            .configure_mesh()
            .x_desc(x_label)
            .y_desc(panel.y_label)
            .label_style(("sans-serif", c.font(LABEL_PX)))
            .axis_desc_style(("sans-serif", c.font(TITLE_PX)))
            .x_label_formatter(&fx)
            .y_label_formatter(&fy)
            .draw()
            .map_err(PlotError::from_any)?;
        let mut entries = Vec::new();
        for (k, s) in panel.series.iter().enumerate() {
            let color = COLORS[k % COLORS.len()];
            let pts = s.x.iter().zip(s.y).map(|(&a, &b)| (a, b));
            chart.draw_series(LineSeries::new(pts, color.stroke_width(c.px(1)))).map_err(PlotError::from_any)?;
            entries.push((s.label, color));
        }
        if panel.series.len() > 1 {
            legend_strip(&strip, c, &entries)?;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn when_plotting_a_sine_expect_a_png_file() {
        let x: Vec<f64> = (0..200).map(|i| i as f64 / 200.0).collect();
        let y: Vec<f64> = x.iter().map(|t| (std::f64::consts::TAU * t).sin()).collect();
        let dir = std::env::temp_dir().join("phonate_plot_test");
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("sine.png");
        stacked(&Canvas::png(&p), "sine", "t (s)", &[Panel { y_label: "y", series: vec![Series { label: "sin", x: &x, y: &y }] }], 600, 300).unwrap();
        let bytes = std::fs::read(&p).unwrap();
        // PNG signature.
        assert_eq!(&bytes[..8], &[0x89, b'P', b'N', b'G', 0x0d, 0x0a, 0x1a, 0x0a]);
    }
}
