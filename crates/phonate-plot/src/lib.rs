//! phonate-plot: PNG and GIF figures, drawn with plotters' pure-Rust bitmap
//! backend and a bundled DejaVu Sans (no system fonts needed).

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
/// Axis text height at the default size, px (readable at print size).
pub const LABEL_PX: u32 = 16;
/// Axis title height at the default size, px.
pub const TITLE_PX: u32 = 18;
/// Figure title height, px.
pub const CAPTION_PX: u32 = 22;

/// The tick spacing to format an axis of `lo..hi` with: a tenth of its span
/// (plotters draws at most ten labels on an axis, at 1-2-5 steps).
pub fn tick_step(lo: f64, hi: f64) -> f64 {
    (hi - lo).abs() / 10.0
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
}

