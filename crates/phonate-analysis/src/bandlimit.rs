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

/// Which parts of a band-limited signal to compute: each is one inverse
/// transform on the fine grid, and a part not asked for is left empty.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Parts {
    Signal,
    Derivative,
    Both,
}

/// The transform of a signal's even extension (x, then x reversed), from
/// which [`EvenSpectrum::band_limited`] gives it at any cutoff and rate: a
/// signal measured at two cutoffs (the flow's instants and its MFDR) is
/// transformed once.
pub struct EvenSpectrum {
    buf: Vec<Complex64>,
    n: usize,
    sample_rate_hz: f64,
}

impl EvenSpectrum {
    /// The spectrum of `x`, sampled at `sample_rate_hz`.
    pub fn of(x: &[f64], sample_rate_hz: f64) -> EvenSpectrum {
        let n = x.len();
        let mut buf: Vec<Complex64> = Vec::new();
        if n >= 2 {
            buf = x.iter().chain(x.iter().rev()).map(|&v| Complex64::new(v, 0.0)).collect();
            plan(2 * n, FftDirection::Forward).process(&mut buf);
        } else {
            buf.extend(x.iter().map(|&v| Complex64::new(v, 0.0)));
        }
        EvenSpectrum { buf, n, sample_rate_hz }
    }

    /// The signal low-passed at `cutoff_hz` and resampled to at least
    /// `min_rate_hz`, as [`band_limit`] gives it, with the `parts` asked for.
    pub fn band_limited(&self, cutoff_hz: f64, min_rate_hz: f64, parts: Parts) -> BandLimited {
        let (n, sample_rate_hz, buf) = (self.n, self.sample_rate_hz, &self.buf);
        if n < 2 {
            return BandLimited { x: buf.iter().map(|c| c.re).collect(), dx_dt: vec![0.0; n], rate_hz: sample_rate_hz };
        }
        let n_ext = 2 * n;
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
        let (want_x, want_dx) = (parts != Parts::Derivative, parts != Parts::Signal);
        let (mut spec, mut dspec) = (vec![zero; if want_x { m_ext } else { 0 }], vec![zero; if want_dx { m_ext } else { 0 }]);
        let scale = 1.0 / n_ext as f64;
        for k in 0..=k_max {
            let f = k as f64 * df;
            let g = gain(f) * scale;
            let w = Complex64::new(0.0, 2.0 * std::f64::consts::PI * f);
            if want_x {
                spec[k] = buf[k] * g;
            }
            if want_dx {
                dspec[k] = buf[k] * g * w;
            }
            if k > 0 {
                if want_x {
                    spec[m_ext - k] = buf[n_ext - k] * g;
                }
                if want_dx {
                    dspec[m_ext - k] = buf[n_ext - k] * g * w.conj();
                }
            }
        }
        let inverse = plan(m_ext, FftDirection::Inverse);
        // The first half of the grid is the original span.
        let keep = ((n - 1) as f64 * m_ext as f64 / n_ext as f64).floor() as usize + 1;
        let real_part = |mut v: Vec<Complex64>| {
            if v.is_empty() {
                return Vec::new();
            }
            inverse.process(&mut v);
            v[..keep].iter().map(|c| c.re).collect()
        };
        BandLimited { x: real_part(spec), dx_dt: real_part(dspec), rate_hz }
    }
}

/// Low-passes `x` (sampled at `sample_rate_hz`) at `cutoff_hz` and resamples it
/// to at least `min_rate_hz`.
///
/// The signal is extended evenly (x, then x reversed), so the FFT sees no jump
/// at its ends and the ends ring no more than the interior. The filter is flat
/// to half the cutoff and falls as a raised cosine to zero at the cutoff, which keeps
/// its impulse response short (a brick wall would ring for a whole period). A
/// cutoff at or above the input's Nyquist frequency is lowered to 0.95 of it.
pub fn band_limit(x: &[f64], sample_rate_hz: f64, cutoff_hz: f64, min_rate_hz: f64) -> BandLimited {
    EvenSpectrum::of(x, sample_rate_hz).band_limited(cutoff_hz, min_rate_hz, Parts::Both)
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

    #[test]
    fn when_one_spectrum_serves_two_cutoffs_expect_each_part_as_band_limit_gives_it() {
        // A glottal-like pulse train at 44.1 kHz, limited at the voice
        // measures' two cutoffs on one grid: the parts asked for alone equal
        // those of a whole band_limit of the signal, to the bit, and a part
        // not asked for is empty.
        let fs = 44100.0;
        let x: Vec<f64> = (0..4410).map(|i| (2.0 * PI * 125.0 * i as f64 / fs).sin().max(0.0).powi(2) + 0.01 * (i as f64).sin()).collect();
        let s = EvenSpectrum::of(&x, fs);
        let u = band_limit(&x, fs, 2000.0, 192000.0);
        let du = band_limit(&x, fs, 4000.0, u.rate_hz);
        let (u1, du1) = (s.band_limited(2000.0, 192000.0, Parts::Signal), s.band_limited(4000.0, u.rate_hz, Parts::Derivative));
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&u1.x), bits(&u.x));
        assert_eq!(bits(&du1.dx_dt), bits(&du.dx_dt));
        assert_eq!((u1.rate_hz, du1.rate_hz), (u.rate_hz, du.rate_hz));
        assert!(u1.dx_dt.is_empty() && du1.x.is_empty());
        assert!(u.x.len() > 4 * x.len(), "the grid is at least 192 kHz");
    }
}
