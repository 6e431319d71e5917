//! The harmonics-to-noise ratio by Boersma's (1993) autocorrelation method
//! ("Accurate short-term analysis of the fundamental frequency and the
//! harmonics-to-noise ratio of a sampled sound", Proc. Inst. Phonetic
//! Sciences Amsterdam 17:97–110; REFERENCE_NEXT.md §5.4).
//!
//! Per frame (Hann window of `periods_per_window` periods of the pitch floor,
//! local mean removed), the autocorrelation of the windowed signal is divided
//! by that of the window, r(τ) = [r_xw(τ)/r_xw(0)] / [r_w(τ)/r_w(0)]; its
//! highest peak over lags 1/ceiling … 1/floor, refined by a parabola through
//! the three lags around it (Boersma interpolates with a sinc; for the
//! band-limited signals here the parabola differs by far less than the 1 dB
//! the tests allow), gives HNR = 10·log10(r / (1 − r)), r clipped to
//! [10⁻¹⁵, 1 − 10⁻¹⁵] (±150 dB, as Praat). The signal's HNR is the mean of the
//! frames' dB values (Praat's "Get mean" on a Harmonicity, without its
//! silence threshold: every frame counts).

use rustfft::num_complex::Complex64;
use rustfft::FftDirection;

use crate::fft_plans::plan;

/// The analysis settings (Praat's `To Harmonicity (ac)` floor and step;
/// 6 periods of a Hann window, Praat's suggestion for HNRs above 37 dB).
#[derive(Clone, Debug, PartialEq)]
pub struct HnrConfig {
    pub pitch_floor_hz: f64,
    pub pitch_ceiling_hz: f64,
    pub periods_per_window: f64,
    pub time_step_s: f64,
}

impl Default for HnrConfig {
    fn default() -> Self {
        HnrConfig { pitch_floor_hz: 75.0, pitch_ceiling_hz: 600.0, periods_per_window: 6.0, time_step_s: 0.01 }
    }
}

/// Autocorrelation of `x` at lags 0..x.len() by FFT (zero-padded to avoid wrap-around).
fn autocorrelation(x: &[f64]) -> Vec<f64> {
    let n = (2 * x.len()).next_power_of_two();
    let mut buf: Vec<Complex64> = x.iter().map(|&v| Complex64::new(v, 0.0)).collect();
    buf.resize(n, Complex64::new(0.0, 0.0));
    plan(n, FftDirection::Forward).process(&mut buf);
    buf.iter_mut().for_each(|c| *c = Complex64::new(c.norm_sqr(), 0.0));
    plan(n, FftDirection::Inverse).process(&mut buf);
    buf[..x.len()].iter().map(|c| c.re / n as f64).collect()
}

/// The mean HNR in dB of `x` sampled at `sample_rate_hz` (module docs), or
/// None when `x` is shorter than one window or silent.
pub fn hnr_db(x: &[f64], sample_rate_hz: f64, cfg: &HnrConfig) -> Option<f64> {
    let frames = frame_hnrs_db(x, sample_rate_hz, cfg);
    (!frames.is_empty()).then(|| frames.iter().sum::<f64>() / frames.len() as f64)
}

/// The HNR of each frame, dB (silent frames are left out).
pub fn frame_hnrs_db(x: &[f64], sample_rate_hz: f64, cfg: &HnrConfig) -> Vec<f64> {
    let fs = sample_rate_hz;
    let n_window = (cfg.periods_per_window * fs / cfg.pitch_floor_hz).round() as usize;
    let (lag_min, lag_max) = ((fs / cfg.pitch_ceiling_hz).floor().max(2.0) as usize, (fs / cfg.pitch_floor_hz).ceil() as usize);
    if x.len() < n_window || lag_max + 1 >= n_window / 2 {
        return Vec::new();
    }
    let window: Vec<f64> = (0..n_window).map(|i| 0.5 - 0.5 * (2.0 * std::f64::consts::PI * (i as f64 + 0.5) / n_window as f64).cos()).collect();
    let r_w = autocorrelation(&window);
    let step = ((cfg.time_step_s * fs).round() as usize).max(1);
    let mut out = Vec::new();
    let mut start = 0;
    while start + n_window <= x.len() {
        let frame = &x[start..start + n_window];
        let mean = frame.iter().sum::<f64>() / n_window as f64;
        let xw: Vec<f64> = frame.iter().zip(&window).map(|(v, w)| (v - mean) * w).collect();
        let r_xw = autocorrelation(&xw);
        start += step;
        if !(r_xw[0] > 0.0) {
            continue;
        }
        let r = |lag: usize| (r_xw[lag] / r_xw[0]) / (r_w[lag] / r_w[0]);
        let best = (lag_min..=lag_max).max_by(|&a, &b| r(a).total_cmp(&r(b))).expect("a lag range");
        let (y0, y1, y2) = (r(best - 1), r(best), r(best + 1));
        // The vertex of the parabola through the three lags (y1 when flat).
        let curvature = y0 - 2.0 * y1 + y2;
        let peak = if curvature < 0.0 { y1 - 0.125 * (y2 - y0).powi(2) / curvature } else { y1 };
        let peak = peak.clamp(1e-15, 1.0 - 1e-15);
        out.push(10.0 * (peak / (1.0 - peak)).log10());
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use phonate_rng::Xoshiro256;

    /// A unit pulse every 300 samples (147 Hz at 44.1 kHz) plus white Gaussian
    /// noise whose variance is the pulse train's variance over 10^(hnr/10).
    fn pulses_and_noise(hnr_db: f64, seed: u64) -> Vec<f64> {
        let (n, period) = (2 * 44100, 300);
        let p = 1.0 / period as f64;
        // Variance of the pulse train (its mean p removed): p − p².
        let harmonic_power = p - p * p;
        let sd = (harmonic_power / 10f64.powf(hnr_db / 10.0)).sqrt();
        let mut rng = Xoshiro256::seed_from_u64(seed);
        (0..n).map(|i| if i % period == 0 { 1.0 } else { 0.0 } + sd * rng.normal()).collect()
    }

    #[test]
    fn when_pulse_train_plus_white_noise_expect_the_hnr_it_was_made_with() {
        // The periodic part repeats exactly at 300 samples, so r(T0) is its
        // power over the total, P_h/(P_h + P_n), up to the noise's own
        // autocorrelation at that lag, whose standard error over one 80-ms
        // frame (3528 samples) is ≈ 1/sqrt(3528) = 0.017 of P_n; at 0 dB that
        // moves one frame's HNR by ≈ 4.34·4·0.017·0.5 ≈ 0.15 dB, and the mean of
        // ~190 frames by far less. 1 dB is the bound.
        for target in [0.0, 10.0, 20.0] {
            let x = pulses_and_noise(target, 11);
            let h = hnr_db(&x, 44100.0, &HnrConfig::default()).unwrap();
            println!("made at {target} dB: measured {h:.3} dB");
            assert!((h - target).abs() < 1.0, "HNR {h:.2} dB for a signal made at {target} dB");
        }
    }

    #[test]
    fn when_signal_shorter_than_a_window_expect_none() {
        assert_eq!(hnr_db(&[1.0; 1000], 44100.0, &HnrConfig::default()), None);
    }
}
