//! Spectra by FFT (rustfft).

use rustfft::num_complex::Complex64;
use rustfft::FftPlanner;

/// FFT of `x` zero-padded to `n_fft` (≥ x.len()): complex bins 0..n_fft.
pub fn fft(x: &[f64], n_fft: usize) -> Vec<Complex64> {
    let mut buf: Vec<Complex64> = x.iter().map(|&v| Complex64::new(v, 0.0)).collect();
    buf.resize(n_fft.max(x.len()), Complex64::new(0.0, 0.0));
    let mut planner = FftPlanner::new();
    planner.plan_fft_forward(buf.len()).process(&mut buf);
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
