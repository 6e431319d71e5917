//! Spectra by FFT (rustfft).

use rustfft::num_complex::Complex64;
use rustfft::FftDirection;

use crate::fft_plans::plan;

/// FFT of `x` zero-padded to `n_fft` (≥ x.len()): complex bins 0..n_fft.
pub fn fft(x: &[f64], n_fft: usize) -> Vec<Complex64> {
    let mut buf: Vec<Complex64> = x.iter().map(|&v| Complex64::new(v, 0.0)).collect();
    buf.resize(n_fft.max(x.len()), Complex64::new(0.0, 0.0));
    plan(buf.len(), FftDirection::Forward).process(&mut buf);
    buf
}

/// Magnitude spectrum in dB (20·log10|X|) of a Hann-windowed frame, bins 0..=n/2.
pub fn magnitude_db_hann(x: &[f64], n_fft: usize) -> Vec<f64> {
    let n = x.len();
    let w: Vec<f64> = x.iter().enumerate().map(|(i, &v)| v * (0.5 - 0.5 * (2.0 * std::f64::consts::PI * i as f64 / (n.max(2) - 1) as f64).cos())).collect();
    let s = fft(&w, n_fft);
    s[..s.len() / 2 + 1].iter().map(|c| 20.0 * (c.norm() + 1e-300).log10()).collect()
}

/// Next power of two ≥ n.
pub fn next_pow2(n: usize) -> usize {
    n.next_power_of_two()
}

/// Welch's averaged periodogram of `x` (mean removed): Hann frames of `n_frame`
/// samples (a power of two) overlapping by half, power per bin 0..=n/2 (the
/// mean of |X|² over frames). A signal shorter than one frame is one
/// zero-padded frame.
pub fn welch_power(x: &[f64], n_frame: usize) -> Vec<f64> {
    let mean = x.iter().sum::<f64>() / x.len().max(1) as f64;
    let hann: Vec<f64> = (0..n_frame).map(|i| 0.5 - 0.5 * (2.0 * std::f64::consts::PI * i as f64 / n_frame as f64).cos()).collect();
    let mut power = vec![0.0; n_frame / 2 + 1];
    let (mut start, mut frames) = (0, 0usize);
    loop {
        let frame: Vec<f64> = (0..n_frame).map(|i| x.get(start + i).map_or(0.0, |v| (v - mean) * hann[i])).collect();
        let s = fft(&frame, n_frame);
        for (p, c) in power.iter_mut().zip(&s) {
            *p += c.norm_sqr();
        }
        frames += 1;
        start += n_frame / 2;
        if start + n_frame > x.len() {
            break;
        }
    }
    power.iter_mut().for_each(|p| *p /= frames as f64);
    power
}

/// The spectral centroid Σ f·P(f) / Σ P(f), Hz, of `x` sampled at
/// `sample_rate_hz`, on its Welch power spectrum ([`welch_power`], 2048-sample
/// frames: 46 ms at 44.1 kHz, 21.5 Hz bins). None for a silent signal.
pub fn spectral_centroid_hz(x: &[f64], sample_rate_hz: f64) -> Option<f64> {
    let n_frame = 2048;
    let p = welch_power(x, n_frame);
    let df = sample_rate_hz / n_frame as f64;
    let total: f64 = p.iter().sum();
    if !(total > 0.0) {
        return None;
    }
    Some(p.iter().enumerate().map(|(k, v)| k as f64 * df * v).sum::<f64>() / total)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn when_two_sines_expect_centroid_at_their_power_weighted_mean() {
        // 1 kHz at amplitude 1 and 4 kHz at amplitude 2 (power 1 : 4): the
        // centroid is (1·1000 + 4·4000)/5 = 3400 Hz. Hann leakage is symmetric
        // about each line, so it does not move the mean; 5 Hz allows for the
        // asymmetry of the bins near 0 Hz and for the frame edges.
        let fs = 44100.0;
        let x: Vec<f64> = (0..44100).map(|n| {
            let t = n as f64 / fs;
            (2.0 * std::f64::consts::PI * 1000.0 * t).sin() + 2.0 * (2.0 * std::f64::consts::PI * 4000.0 * t).sin()
        }).collect();
        let c = spectral_centroid_hz(&x, fs).unwrap();
        assert!((c - 3400.0).abs() < 5.0, "{c}");
        assert_eq!(spectral_centroid_hz(&[0.0; 100], fs), None);
    }
}
