//! A simple, robust F0 estimate of a periodic signal by normalized
//! autocorrelation (the "first strong peak" rule that avoids octave errors),
//! refined by parabolic interpolation. Used to check that a kinematic glottis
//! driving a tract really produces its prescribed f.

/// F0 of `x` (sampled at `sample_rate_hz`) searched in [`f_min_hz`, `f_max_hz`],
/// or None when no lag correlates above 0.5.
///
/// r(τ) = Σ x̃_n x̃_{n+τ} / sqrt(Σ x̃_n² · Σ x̃_{n+τ}²) over the overlap, x̃ = x − mean.
/// The chosen lag is the smallest local maximum with r ≥ 0.9·max r (a period
/// correlates as well as its multiples, so the smallest such lag is the period);
/// a parabola through r at τ−1, τ, τ+1 gives the sub-sample lag.
pub fn f0_autocorrelation_hz(x: &[f64], sample_rate_hz: f64, f_min_hz: f64, f_max_hz: f64) -> Option<f64> {
    if !(sample_rate_hz > 0.0 && f_min_hz > 0.0 && f_max_hz > f_min_hz) {
        return None;
    }
    let n = x.len();
    let lag_min = ((sample_rate_hz / f_max_hz).floor() as usize).max(2);
    let lag_max = (sample_rate_hz / f_min_hz).ceil() as usize;
    if lag_max + 2 >= n / 2 {
        return None;
    }
    let mean = x.iter().sum::<f64>() / n as f64;
    let d: Vec<f64> = x.iter().map(|v| v - mean).collect();
    // A constant whose mean is inexact leaves deviations of a few ulps, which
    // correlate at some lag like a signal: below 1e-12 of the level is none.
    let level = x.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    if d.iter().all(|v| v.abs() <= 1e-12 * level) {
        return None;
    }
    let r = |tau: usize| -> f64 {
        let (mut s, mut e0, mut e1) = (0.0, 0.0, 0.0);
        for i in 0..n - tau {
            s += d[i] * d[i + tau];
            e0 += d[i] * d[i];
            e1 += d[i + tau] * d[i + tau];
        }
        if e0 > 0.0 && e1 > 0.0 {
            s / (e0 * e1).sqrt()
        } else {
            0.0
        }
    };
    let rs: Vec<f64> = (lag_min - 1..=lag_max + 1).map(r).collect();
    let best = rs.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    if best < 0.5 {
        return None;
    }
    for i in 1..rs.len() - 1 {
        if rs[i] >= 0.9 * best && rs[i] >= rs[i - 1] && rs[i] >= rs[i + 1] {
            let (a, b, c) = (rs[i - 1], rs[i], rs[i + 1]);
            let den = a - 2.0 * b + c;
            let shift = if den.abs() > 1e-300 { 0.5 * (a - c) / den } else { 0.0 };
            let lag = (lag_min - 1 + i) as f64 + shift;
            return Some(sample_rate_hz / lag);
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    #[test]
    fn when_periodic_pulse_train_expect_its_frequency() {
        // A non-sinusoidal periodic signal (three harmonics with a strong 2nd)
        // at a non-integer period of 367.5 samples; parabolic interpolation of a
        // peak of width ~period gives a lag error well under 0.05 sample, i.e.
        // < 0.02% of F0.
        let fs = 44100.0;
        for &f in &[120.0, 97.3, 211.0] {
            let x: Vec<f64> = (0..8000).map(|i| {
                let p = 2.0 * PI * f * i as f64 / fs;
                p.sin() + 0.8 * (2.0 * p + 0.3).sin() + 0.3 * (3.0 * p).sin()
            }).collect();
            let est = f0_autocorrelation_hz(&x, fs, 60.0, 500.0).unwrap();
            assert!((est / f - 1.0).abs() < 2e-4, "{f}: {est}");
        }
    }

    #[test]
    fn when_noise_free_constant_expect_none() {
        assert_eq!(f0_autocorrelation_hz(&[1.0; 4000], 44100.0, 60.0, 500.0), None);
        // The mean of 4000 × −0.1 is not exactly −0.1: the ulp-level
        // deviations once gave an F0 (606 Hz on a 20 kHz record).
        let mean = [-0.1f64; 4000].iter().sum::<f64>() / 4000.0;
        assert_ne!(mean, -0.1, "the case needs an inexact mean");
        assert_eq!(f0_autocorrelation_hz(&[-0.1; 4000], 44100.0, 60.0, 500.0), None);
    }
}
