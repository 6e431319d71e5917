//! Band-limited interpolation: a zero-phase low-pass at a cutoff given in Hz,
//! evaluated on a finer uniform grid (ideal sinc interpolation by FFT zero
//! padding), so crossings, extrema and slopes measured on it do not depend on
//! the sample rate the signal was simulated at.

use rustfft::num_complex::Complex64;
use rustfft::FftDirection;

use crate::fft_plans::plan;

/// A band-limited, resampled signal and its exact time derivative.
#[derive(Clone, Debug, PartialEq)]
pub struct BandLimited {
    /// Samples on the fine grid; sample 0 is the input's sample 0.
    pub x: Vec<f64>,
    /// dx/dt of the band-limited signal (units of x per second).
    pub dx_dt: Vec<f64>,
    /// Rate of the fine grid, Hz (the input's rate times an integer ratio of lengths).
    pub rate_hz: f64,
}

/// Low-passes `x` (sampled at `sample_rate_hz`) at `cutoff_hz` and resamples it
/// to at least `min_rate_hz`.
///
/// The signal is extended evenly (x, then x reversed), so the FFT sees no jump
/// at its ends and the ends ring no more than the interior. The filter is flat
/// to 0.8·cutoff and falls as a raised cosine to zero at the cutoff, which keeps
/// its impulse response short (a brick wall would ring for a whole period). A
/// cutoff at or above the input's Nyquist frequency is lowered to 0.95 of it.
pub fn band_limit(x: &[f64], sample_rate_hz: f64, cutoff_hz: f64, min_rate_hz: f64) -> BandLimited {
    let n = x.len();
    if n < 2 {
        return BandLimited { x: x.to_vec(), dx_dt: vec![0.0; n], rate_hz: sample_rate_hz };
    }
    let n_ext = 2 * n;
    let mut buf: Vec<Complex64> = x.iter().chain(x.iter().rev()).map(|&v| Complex64::new(v, 0.0)).collect();
    plan(n_ext, FftDirection::Forward).process(&mut buf);
    let up = (min_rate_hz / sample_rate_hz).max(1.0);
    // Less a rounding margin, so asking for another signal's rate_hz gives its grid.
    let m_ext = ((n_ext as f64 * up - 1e-6).ceil() as usize).max(n_ext);
    let rate_hz = sample_rate_hz * m_ext as f64 / n_ext as f64;
    let df = sample_rate_hz / n_ext as f64;
    let cutoff = cutoff_hz.min(0.95 * 0.5 * sample_rate_hz);
    let gain = |f: f64| {
        let knee = 0.5 * cutoff;
        if f <= knee {
            1.0
        } else if f >= cutoff {
            0.0
        } else {
            0.5 * (1.0 + (std::f64::consts::PI * (f - knee) / (cutoff - knee)).cos())
        }
    };
    let k_max = ((cutoff / df).floor() as usize).min(n_ext / 2 - 1);
    let zero = Complex64::new(0.0, 0.0);
    let (mut spec, mut dspec) = (vec![zero; m_ext], vec![zero; m_ext]);
    let scale = 1.0 / n_ext as f64;
    for k in 0..=k_max {
        let f = k as f64 * df;
        let g = gain(f) * scale;
        let w = Complex64::new(0.0, 2.0 * std::f64::consts::PI * f);
        spec[k] = buf[k] * g;
        dspec[k] = buf[k] * g * w;
        if k > 0 {
            spec[m_ext - k] = buf[n_ext - k] * g;
            dspec[m_ext - k] = buf[n_ext - k] * g * w.conj();
        }
    }
    let inverse = plan(m_ext, FftDirection::Inverse);
    inverse.process(&mut spec);
    inverse.process(&mut dspec);
    // The first half of the grid is the original span.
    let keep = ((n - 1) as f64 * m_ext as f64 / n_ext as f64).floor() as usize + 1;
    BandLimited { x: spec[..keep].iter().map(|c| c.re).collect(), dx_dt: dspec[..keep].iter().map(|c| c.re).collect(), rate_hz }
}

/// Fractional indices where `x` crosses `level` upward (`rising`) or downward,
/// located by linear interpolation between the bracketing samples.
pub fn level_crossings(x: &[f64], level: f64, rising: bool) -> Vec<f64> {
    let mut out = Vec::new();
    for i in 1..x.len() {
        let (a, b) = (x[i - 1], x[i]);
        let hit = if rising { a < level && b >= level } else { a >= level && b < level };
        if hit {
            out.push((i - 1) as f64 + (level - a) / (b - a));
        }
    }
    out
}

/// Fractional index of the largest sample of `x[range]`, refined by a parabola
/// through it and its neighbours, and the parabola's peak value.
pub fn refined_max(x: &[f64], range: std::ops::Range<usize>) -> Option<(f64, f64)> {
    let range = range.start..range.end.min(x.len());
    let (i, &v) = x[range.clone()].iter().enumerate().max_by(|a, b| a.1.total_cmp(b.1))?;
    let i = range.start + i;
    if i == 0 || i + 1 >= x.len() {
        return Some((i as f64, v));
    }
    let (a, b, c) = (x[i - 1], v, x[i + 1]);
    let den = a - 2.0 * b + c;
    if den >= 0.0 {
        return Some((i as f64, v));
    }
    let d = 0.5 * (a - c) / den;
    Some((i as f64 + d, b - 0.25 * (a - c) * d))
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    #[test]
    fn when_a_tone_below_the_cutoff_is_resampled_expect_the_tone_and_its_derivative() {
        // A 300 Hz tone at 16 kHz, cutoff 4 kHz, resampled to ≥ 192 kHz: the tone
        // is in the flat band, so only the ends (even extension) may deviate.
        let fs = 16000.0;
        let x: Vec<f64> = (0..3200).map(|i| (2.0 * PI * 300.0 * i as f64 / fs).cos()).collect();
        let b = band_limit(&x, fs, 4000.0, 192000.0);
        assert!(b.rate_hz >= 192000.0);
        let n = b.x.len();
        for i in n / 10..9 * n / 10 {
            let t = i as f64 / b.rate_hz;
            let (e, de) = ((2.0 * PI * 300.0 * t).cos(), -2.0 * PI * 300.0 * (2.0 * PI * 300.0 * t).sin());
            // 3200 samples are not whole periods of 300 Hz, so the even extension
            // has a kink at the ends; its leakage is below 1e-3 in the interior.
            assert!((b.x[i] - e).abs() < 1e-3, "{i}: {} vs {e}", b.x[i]);
            assert!((b.dx_dt[i] - de).abs() < 1e-3 * 2.0 * PI * 300.0, "{i}: {} vs {de}", b.dx_dt[i]);
        }
    }

    #[test]
    fn when_a_tone_above_the_cutoff_expect_it_removed() {
        let fs = 44100.0;
        let x: Vec<f64> = (0..4410).map(|i| (2.0 * PI * 6000.0 * i as f64 / fs).sin()).collect();
        let b = band_limit(&x, fs, 4000.0, fs);
        let n = b.x.len();
        let rms = (b.x[n / 10..9 * n / 10].iter().map(|v| v * v).sum::<f64>() / (0.8 * n as f64)).sqrt();
        // Exactly zero gain above the cutoff; what is left is end leakage.
        assert!(rms < 1e-3, "{rms}");
    }
}
