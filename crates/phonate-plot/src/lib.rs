//! phonate-plot: PNG, SVG and GIF figures, drawn with plotters' pure-Rust
//! bitmap and SVG backends and a bundled DejaVu Sans (no system fonts needed).
//! Every figure takes a [`Canvas`]: the file, PNG or SVG, and the resolution
//! (sizes are given at [`BASE_DPI`]; `--dpi 300` draws three times the
//! pixels with every text and line scaled alike).

pub mod folds;
pub mod compare;
pub mod lines;
pub mod voice_figure;

use std::sync::Once;

/// Plotting failure (file or drawing error).
#[derive(Debug, thiserror::Error)]
#[error("plot: {0}")]
pub struct PlotError(pub String);

impl PlotError {
    pub fn from_any(e: impl std::fmt::Display) -> Self {
        PlotError(e.to_string())
    }
}

static FONT: Once = Once::new();

/// Registers the bundled font as "sans-serif" (once per process).
pub fn ensure_font() {
    FONT.call_once(|| {
        // DejaVu Sans, Bitstream Vera licence (permissive), shipped in fonts/.
        let _ = plotters::style::register_font("sans-serif", plotters::style::FontStyle::Normal, include_bytes!("../fonts/DejaVuSans.ttf"));
    });
}

// Even sizes only: plotters' ab_glyph text places each glyph at
// (size/2 + its pixel-rounded top) truncated to an integer, so at an odd size
// the digits sink and a '.' rises by half a pixel each: "50·0".
// plotters gives a font its size as the glyph box (ascent + descent), and
// its SVG backend writes font-size = size / 1.24: 18 is a 14.5 px em in an
// SVG and 15.5 px in a PNG (DejaVu Sans: em = 0.86 of ascent + descent).
/// Axis text height at the default size, px (readable at print size: at least 14 px em).
pub const LABEL_PX: u32 = 18;
/// Axis title height at the default size, px.
pub const TITLE_PX: u32 = 20;
/// Figure title height, px.
pub const CAPTION_PX: u32 = 24;

/// The resolution figure sizes are given at, dots per inch.
pub const BASE_DPI: f64 = 100.0;

/// The file format of a figure.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Format {
    #[default]
    Png,
    /// Vector output: text stays text (`<text font-size=…>`), lines stay lines.
    Svg,
}

impl Format {
    /// `png` or `svg`, as `--format` takes it; None for anything else.
    pub fn parse(s: &str) -> Option<Format> {
        match s {
            "png" => Some(Format::Png),
            "svg" => Some(Format::Svg),
            _ => None,
        }
    }
    pub fn extension(self) -> &'static str {
        match self {
            Format::Png => "png",
            Format::Svg => "svg",
        }
    }
}

/// Where and how a figure is drawn.
#[derive(Clone, Debug, PartialEq)]
pub struct Canvas {
    pub path: std::path::PathBuf,
    pub format: Format,
    pub dpi: f64,
}

impl Canvas {
    /// A PNG at [`BASE_DPI`].
    pub fn png(path: &std::path::Path) -> Canvas {
        Canvas { path: path.to_path_buf(), format: Format::Png, dpi: BASE_DPI }
    }
    /// The factor from sizes at [`BASE_DPI`] to this canvas.
    pub fn scale(&self) -> f64 {
        self.dpi / BASE_DPI
    }
    /// A length of `v` px at the base resolution.
    pub fn px(&self, v: u32) -> u32 {
        (v as f64 * self.scale()).round().max(1.0) as u32
    }
    /// A font height of `v` px at the base resolution, rounded to an even
    /// number (see [`LABEL_PX`] for why odd sizes misplace the '.').
    pub fn font(&self, v: u32) -> u32 {
        (2.0 * (v as f64 * self.scale() / 2.0).round()).max(2.0) as u32
    }
}

/// Checks a `--dpi` value: 10 to 1200 (a figure of 1000 × 1100 px at the
/// base resolution is 12 000 px wide at 1200 dpi).
pub fn check_dpi(dpi: f64) -> Result<(), String> {
    if dpi.is_finite() && (10.0..=1200.0).contains(&dpi) {
        Ok(())
    } else {
        Err(format!("--dpi must be 10 to 1200, got {dpi}"))
    }
}

/// Runs `$draw(root, args…)` on the canvas's backend, sized `$size` at the
/// base resolution: the drawing functions are generic over the backend.
#[macro_export]
macro_rules! render {
    ($canvas:expr, $size:expr, $draw:ident($($arg:expr),*)) => {{
        let c: &$crate::Canvas = $canvas;
        let size = (c.px($size.0), c.px($size.1));
        match c.format {
            $crate::Format::Png => {
                let root = plotters::prelude::BitMapBackend::new(&c.path, size).into_drawing_area();
                $draw(&root, $($arg),*)?;
                root.present().map_err($crate::PlotError::from_any)
            }
            $crate::Format::Svg => {
                let root = plotters::prelude::SVGBackend::new(&c.path, size).into_drawing_area();
                $draw(&root, $($arg),*)?;
                root.present().map_err($crate::PlotError::from_any)
            }
        }
    }};
}

/// Width of the strip right of a panel that holds its legend (outside the
/// data) or a colour scale, px at the base resolution.
pub const STRIP_PX: u32 = 190;

/// The strip width (px at the base resolution) that holds the longest of
/// `labels` beside its line: about 0.6 em per character of DejaVu Sans.
pub fn strip_px(labels: &[&str]) -> u32 {
    let chars = labels.iter().map(|l| l.chars().count()).max().unwrap_or(0) as f64;
    STRIP_PX.max((chars * 0.6 * LABEL_PX as f64) as u32 + 50)
}

/// A legend drawn in `area` (a strip beside the plot, so it never covers
/// data): a short line of each colour and its label, top down.
pub fn legend_strip<DB: plotters::prelude::DrawingBackend>(area: &plotters::prelude::DrawingArea<DB, plotters::coord::Shift>, c: &Canvas, entries: &[(&str, plotters::style::RGBColor)]) -> Result<(), PlotError> {
    use plotters::prelude::*;
    let (line, row, x0, y0) = (c.px(24) as i32, c.px(LABEL_PX + 10) as i32, c.px(10) as i32, c.px(16) as i32);
    for (k, (label, color)) in entries.iter().enumerate() {
        let y = y0 + k as i32 * row;
        area.draw(&PathElement::new(vec![(x0, y), (x0 + line, y)], color.stroke_width(c.px(2)))).map_err(PlotError::from_any)?;
        let style = ("sans-serif", c.font(LABEL_PX)).into_font().color(&BLACK).pos(plotters::style::text_anchor::Pos::new(plotters::style::text_anchor::HPos::Left, plotters::style::text_anchor::VPos::Center));
        area.draw(&Text::new(label.to_string(), (x0 + line + c.px(6) as i32, y), style)).map_err(PlotError::from_any)?;
    }
    Ok(())
}

/// The tick spacing plotters uses on an axis of `lo..hi` with its default
/// of at most ten labels ([`tick_step_n`]).
pub fn tick_step(lo: f64, hi: f64) -> f64 {
    tick_step_n(lo, hi, 10)
}

/// The tick spacing plotters 0.3 chooses for at most `max_labels` labels on
/// `lo..hi` (its `compute_f64_key_points`: from the power of ten below the
/// span, divide by 2, 5 and 10 in turn while the labels still fit), so a
/// label carries exactly the decimals its spacing needs.
pub fn tick_step_n(lo: f64, hi: f64, max_labels: usize) -> f64 {
    let (lo, hi) = (lo.min(hi), lo.max(hi));
    if !(hi - lo > f64::EPSILON) || max_labels == 0 || !lo.is_finite() || !hi.is_finite() {
        return 1.0;
    }
    let rem = |a: f64, b: f64| {
        let r = a - (a / b).floor() * b;
        if (r - b).abs() < f64::EPSILON {
            0.0
        } else {
            r
        }
    };
    let mut scale = 10f64.powf((hi - lo).log10().floor());
    if 1 + ((hi - lo) / scale).floor() as usize > max_labels {
        scale *= 10.0;
    }
    loop {
        let old = scale;
        for nxt in [2.0, 5.0, 10.0] {
            let mut left = lo - rem(lo, old / nxt);
            if left < lo {
                left += old / nxt;
            }
            let right = hi - rem(hi, old / nxt);
            if (1.0 + (right - left) / old * nxt).round() as usize > max_labels {
                return scale;
            }
            scale = old / nxt;
        }
        scale = old / 10.0;
    }
}

/// A tick label without spurious decimals: as many decimals as the tick
/// spacing `step` needs ("450", "0.05", "2.5"), never "450.0", with a '.'
/// decimal point and a true minus sign for negative values.
pub fn tick_label(v: f64, step: f64) -> String {
    let step = step.abs();
    let decimals = if step > 0.0 && step.is_finite() { (-(step.log10() + 1e-9).floor()).max(0.0) as usize } else { 0 };
    // Values within rounding of zero print as 0, not -0.
    let v = if v.abs() < 1e-9 * step.max(f64::MIN_POSITIVE) { 0.0 } else { v };
    let s = format!("{v:.decimals$}");
    s.replace('-', "−")
}

#[cfg(test)]
mod tick_tests {
    use super::tick_label;

    #[test]
    fn when_ticks_are_whole_expect_no_decimals_and_a_plain_point_otherwise() {
        assert_eq!(tick_label(450.0, 50.0), "450");
        assert_eq!(tick_label(5000.0, 1000.0), "5000");
        assert_eq!(tick_label(0.05, 0.05), "0.05");
        assert_eq!(tick_label(2.5, 0.5), "2.5");
        assert_eq!(tick_label(-20.0, 10.0), "−20");
        assert_eq!(tick_label(1e-17, 0.1), "0.0");
        assert_eq!(tick_label(380.0, 2.0), "380");
    }

    #[test]
    fn when_choosing_tick_spacing_expect_the_steps_plotters_draws() {
        use plotters::coord::ranged1d::Ranged;
        use plotters::coord::types::RangedCoordf64;
        // Reference: plotters' own key points on each range (what the axis
        // draws), against the spacing computed without drawing.
        for (lo, hi, n) in [(450.0, 499.98, 10), (450.0, 500.0, 10), (0.0, 8.333, 10), (0.0, 0.25, 10), (-60.0, 0.0, 10), (0.0, 0.55, 3), (-0.6, 0.6, 5), (-31.0, 26.0, 10), (0.0, 5000.0, 10)] {
            let r: RangedCoordf64 = (lo..hi).into();
            let kp = r.key_points(n);
            let drawn = kp[1] - kp[0];
            let step = super::tick_step_n(lo, hi, n);
            assert!((step / drawn - 1.0).abs() < 1e-9, "{lo}..{hi} ({n} labels): plotters steps {drawn}, tick_step_n {step}");
        }
        // So an 8.33 ms axis reads "1", not "1.0".
        assert_eq!(super::tick_label(1.0, super::tick_step(0.0, 8.333)), "1");
    }
}

