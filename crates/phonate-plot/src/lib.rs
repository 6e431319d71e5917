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
