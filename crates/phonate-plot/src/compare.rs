//! `phonate compare` figures: transfer functions (and radiated spectra) of
//! several graphs overlaid on shared axes.

use crate::lines::{stacked, Panel, Series};
use crate::{Canvas, PlotError};

/// One graph's curve: a label and y(f).
pub struct Curve {
    pub label: String,
    pub f_hz: Vec<f64>,
    /// The curve's values (dB for responses and spectra).
    pub y_db: Vec<f64>,
}

fn series(cs: &[Curve]) -> Vec<Series<'_>> {
    cs.iter().map(|c| Series { label: &c.label, x: &c.f_hz, y: &c.y_db }).collect()
}

/// Overlays `transfer` (panel 1) and, when not empty, `spectra` (radiated
/// spectra, dB) and `resistance` (normalized radiation resistance R·A/(ρc) of
/// each load with its references) in further panels, against frequency.
/// `transfer_label` names the transfer function shown, e.g.
/// "lip volume velocity / glottal volume velocity (dB)".
pub fn compare_figure(canvas: &Canvas, title: &str, transfer_label: &str, transfer: &[Curve], spectra: &[Curve], resistance: &[Curve]) -> Result<(), PlotError> {
    let mut panels = vec![Panel { y_label: transfer_label, series: series(transfer) }];
    if !spectra.is_empty() {
        panels.push(Panel { y_label: "radiated spectrum (dB)", series: series(spectra) });
    }
    if !resistance.is_empty() {
        panels.push(Panel { y_label: "radiation R·A/(ρc)", series: series(resistance) });
    }
    let height = 360 * panels.len() as u32 + 40;
    stacked(canvas, title, "frequency (Hz)", &panels, 1100, height)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn when_overlaying_two_curves_expect_a_png_file() {
        let f: Vec<f64> = (1..100).map(|i| i as f64 * 50.0).collect();
        let a = Curve { label: "a".into(), f_hz: f.clone(), y_db: f.iter().map(|x| (x / 500.0).sin()).collect() };
        let b = Curve { label: "b".into(), f_hz: f.clone(), y_db: f.iter().map(|x| (x / 400.0).cos()).collect() };
        let dir = std::env::temp_dir().join("phonate_plot_compare_test");
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("compare.png");
        compare_figure(&Canvas::png(&p), "two", "|H| (dB)", &[a, b], &[], &[]).unwrap();
        let bytes = std::fs::read(&p).unwrap();
        // PNG signature.
        assert_eq!(&bytes[..8], &[0x89, b'P', b'N', b'G', 0x0d, 0x0a, 0x1a, 0x0a]);
    }
}
