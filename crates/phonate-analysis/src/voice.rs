//! Voice measures on glottal signals: F0, open (duty) quotient, speed quotient,
//! peak flow, maximum flow declination and the phase lag between the two glottal
//! edges (Ishizaka & Flanagan 1972 p.1251: "phase difference" and "duty ratio").
//!
//! All functions are pure and take sampled signals and a sample rate. Periods are
//! delimited by the upward crossings of the signal's mean, located to a fraction
//! of a sample by linear interpolation, so F0 is accurate far below one sample of
//! period resolution.

/// Fractional sample positions of the upward crossings of the mean, with
/// hysteresis (the signal must fall below mean − 10% of its half range before the
/// next crossing counts), so ripple near the mean does not add crossings.
pub fn upward_crossings(x: &[f64]) -> Vec<f64> {
    if x.len() < 3 {
        return Vec::new();
    }
    let mean = x.iter().sum::<f64>() / x.len() as f64;
    let (lo, hi) = x.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| (a.min(v), b.max(v)));
    let band = 0.1 * 0.5 * (hi - lo);
    let mut armed = x[0] < mean - band;
    let mut out = Vec::new();
    for i in 1..x.len() {
        if x[i] < mean - band {
            armed = true;
        }
        if armed && x[i - 1] < mean && x[i] >= mean {
            let frac = (mean - x[i - 1]) / (x[i] - x[i - 1]);
            out.push((i - 1) as f64 + frac);
            armed = false;
        }
    }
    out
}

/// The periodic structure of a signal: upward crossings and the mean period.
#[derive(Clone, Debug, PartialEq)]
pub struct Periods {
    /// Fractional sample indices of the period starts.
    pub starts: Vec<f64>,
    /// Mean period, samples.
    pub period_samples: f64,
}

/// Detects a sustained oscillation: at least 3 whole periods, period jitter
/// (standard deviation / mean) below 10%, a peak-to-peak amplitude of at least
/// `min_peak_to_peak`, and an amplitude in the last quarter of the signal at
/// least 80% of that in the quarter before (not a decaying transient).
pub fn periods(x: &[f64], min_peak_to_peak: f64) -> Option<Periods> {
    let n = x.len();
    if n < 16 || x.iter().any(|v| !v.is_finite()) {
        return None;
    }
    let pp = |s: &[f64]| s.iter().cloned().fold(f64::NEG_INFINITY, f64::max) - s.iter().cloned().fold(f64::INFINITY, f64::min);
    if pp(x) < min_peak_to_peak {
        return None;
    }
    let (q3, q4) = (&x[n / 2..3 * n / 4], &x[3 * n / 4..]);
    if pp(q4) < 0.8 * pp(q3) {
        return None;
    }
    let starts = upward_crossings(x);
    if starts.len() < 4 {
        return None;
    }
    let d: Vec<f64> = starts.windows(2).map(|w| w[1] - w[0]).collect();
    let mean = d.iter().sum::<f64>() / d.len() as f64;
    let var = d.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / d.len() as f64;
    if var.sqrt() > 0.1 * mean {
        return None;
    }
    Some(Periods { starts, period_samples: mean })
}

/// F0 in Hz of a sustained oscillation (see [`periods`]), else None.
pub fn f0_hz(x: &[f64], sample_rate_hz: f64, min_peak_to_peak: f64) -> Option<f64> {
    periods(x, min_peak_to_peak).map(|p| sample_rate_hz / p.period_samples)
}

/// Sample range covering whole periods: [first start, last start).
fn whole_periods(p: &Periods) -> (usize, usize) {
    (p.starts[0].ceil() as usize, p.starts[p.starts.len() - 1].ceil() as usize)
}

/// Open quotient (IF72's duty ratio): the fraction of time, over whole periods,
/// during which `area` exceeds `open_fraction` of its maximum (use the minimum
/// glottal area; 0.01 resolves closure without counting numerical leakage).
pub fn open_quotient(area: &[f64], p: &Periods, open_fraction: f64) -> f64 {
    let (a, b) = whole_periods(p);
    let s = &area[a..b.min(area.len())];
    let max = s.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    let thr = open_fraction * max;
    s.iter().filter(|&&v| v > thr).count() as f64 / s.len().max(1) as f64
}

/// Speed quotient of the flow pulses: opening time / closing time, averaged over
/// pulses. In each period the pulse peak is found; opening starts at the last
/// sample before the peak at or below base + `level`·(peak − base) and closing
/// ends at the first sample after it at or below that level (base = the period's
/// minimum). The measure refers to that level, not to the true flow onset.
pub fn speed_quotient(flow: &[f64], p: &Periods, level: f64) -> Option<f64> {
    let mut peaks = Vec::new();
    for w in p.starts.windows(2) {
        let (a, b) = (w[0].ceil() as usize, (w[1].ceil() as usize).min(flow.len()));
        if b <= a {
            continue;
        }
        if let Some((i, _)) = flow[a..b].iter().enumerate().max_by(|x, y| x.1.total_cmp(y.1)) {
            peaks.push(a + i);
        }
    }
    let mut ratios = Vec::new();
    for w in peaks.windows(3) {
        let (prev, k, next) = (w[0], w[1], w[2]);
        let base = flow[prev..next].iter().cloned().fold(f64::INFINITY, f64::min);
        let thr = base + level * (flow[k] - base);
        // A pulse that never falls to the level (a ripple peak) is skipped.
        let (Some(rise), Some(fall)) = ((prev..k).rev().find(|&i| flow[i] <= thr), (k..next).find(|&i| flow[i] <= thr)) else {
            continue;
        };
        if fall > k && k > rise {
            ratios.push((k - rise) as f64 / (fall - k) as f64);
        }
    }
    if ratios.is_empty() {
        None
    } else {
        Some(ratios.iter().sum::<f64>() / ratios.len() as f64)
    }
}

/// Largest value over whole periods (peak glottal flow, cm³/s).
pub fn peak(x: &[f64], p: &Periods) -> f64 {
    let (a, b) = whole_periods(p);
    x[a..b.min(x.len())].iter().cloned().fold(f64::NEG_INFINITY, f64::max)
}

/// Maximum flow declination rate: the magnitude of the most negative dU/dt over
/// whole periods (backward differences), cm³/s².
pub fn max_flow_declination(flow: &[f64], p: &Periods, sample_rate_hz: f64) -> f64 {
    let (a, b) = whole_periods(p);
    let b = b.min(flow.len());
    (a.max(1)..b).map(|i| (flow[i - 1] - flow[i]) * sample_rate_hz).fold(0.0, f64::max)
}

/// Phase lag of `upper` behind `lower`, degrees in (−180, 180]: the lag (to a
/// fraction of a sample, parabolic peak) that maximises the cross-correlation of
/// the mean-removed signals over whole periods of `p`.
pub fn phase_lag_deg(lower: &[f64], upper: &[f64], p: &Periods) -> f64 {
    let (a, b) = whole_periods(p);
    let n = b.min(lower.len()).min(upper.len());
    let period = p.period_samples;
    let max_lag = period.ceil() as usize;
    if n < a + max_lag + 2 {
        return f64::NAN;
    }
    let len = n - a - max_lag;
    let ml = lower[a..a + len].iter().sum::<f64>() / len as f64;
    let mu = upper[a..n].iter().sum::<f64>() / (n - a) as f64;
    let corr = |lag: usize| (0..len).map(|i| (lower[a + i] - ml) * (upper[a + i + lag] - mu)).sum::<f64>();
    let c: Vec<f64> = (0..=max_lag).map(corr).collect();
    let k = (0..max_lag).max_by(|&x, &y| c[x].total_cmp(&c[y])).unwrap_or(0);
    let (cm, c0, cp) = (if k > 0 { c[k - 1] } else { c[max_lag - 1] }, c[k], c[k + 1]);
    let den = cm - 2.0 * c0 + cp;
    let frac = if den.abs() > 0.0 { 0.5 * (cm - cp) / den } else { 0.0 };
    let deg = ((k as f64 + frac) / period * 360.0).rem_euclid(360.0);
    if deg > 180.0 {
        deg - 360.0
    } else {
        deg
    }
}

/// A magnitude spectrogram: `db[frame][bin]` at `times_s[frame]`, `freqs_hz[bin]`.
#[derive(Clone, Debug, PartialEq)]
pub struct Spectrogram {
    pub times_s: Vec<f64>,
    pub freqs_hz: Vec<f64>,
    pub db: Vec<Vec<f64>>,
}

/// Short-time spectrum with a Hann window of `window_s` every `hop_s`, bins up to
/// `f_max_hz`. A wideband spectrogram (formants, not harmonics) uses a window
/// shorter than one glottal period, e.g. 4 ms (≈ 360 Hz resolution with Hann).
pub fn spectrogram(x: &[f64], sample_rate_hz: f64, window_s: f64, hop_s: f64, f_max_hz: f64) -> Spectrogram {
    let n_win = ((window_s * sample_rate_hz).round() as usize).max(8);
    let hop = ((hop_s * sample_rate_hz).round() as usize).max(1);
    let n_fft = crate::spectrum::next_pow2(4 * n_win);
    let df = sample_rate_hz / n_fft as f64;
    let n_bins = ((f_max_hz / df).floor() as usize + 1).min(n_fft / 2 + 1);
    let mut sg = Spectrogram { times_s: Vec::new(), freqs_hz: (0..n_bins).map(|k| k as f64 * df).collect(), db: Vec::new() };
    let mut start = 0;
    while start + n_win <= x.len() {
        let m = crate::spectrum::magnitude_db_hann(&x[start..start + n_win], n_fft);
        sg.db.push(m[..n_bins].to_vec());
        sg.times_s.push((start as f64 + 0.5 * n_win as f64) / sample_rate_hz);
        start += hop;
    }
    sg
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    const FS: f64 = 44100.0;

    fn rosenberg(t: f64, period: f64, oq: f64, sq: f64) -> f64 {
        let tau = t.rem_euclid(period);
        let tp = oq * period * sq / (1.0 + sq);
        let tn = oq * period / (1.0 + sq);
        if tau < tp {
            0.5 * (1.0 - (PI * tau / tp).cos())
        } else if tau < tp + tn {
            (PI * (tau - tp) / (2.0 * tn)).cos()
        } else {
            0.0
        }
    }

    fn pulses(f0: f64, oq: f64, sq: f64, dur: f64) -> Vec<f64> {
        (0..(dur * FS) as usize).map(|i| 500.0 * rosenberg(i as f64 / FS, 1.0 / f0, oq, sq)).collect()
    }

    #[test]
    fn when_sinusoid_137hz_expect_f0_within_0_01_percent() {
        // Interpolated crossings of a pure tone: error ~ (ωΔt)²/… ≪ 1e-4.
        let x: Vec<f64> = (0..13230).map(|i| (2.0 * PI * 137.3 * i as f64 / FS).sin()).collect();
        let f0 = f0_hz(&x, FS, 1e-3).unwrap();
        assert!((f0 / 137.3 - 1.0).abs() < 1e-4, "{f0}");
    }

    #[test]
    fn when_decaying_or_flat_expect_no_f0() {
        let decaying: Vec<f64> = (0..13230).map(|i| (-(i as f64) / 2000.0).exp() * (2.0 * PI * 150.0 * i as f64 / FS).sin()).collect();
        assert_eq!(f0_hz(&decaying, FS, 1e-6), None);
        let flat = vec![0.05; 5000];
        assert_eq!(f0_hz(&flat, FS, 1e-3), None);
    }

    #[test]
    fn when_rosenberg_pulses_expect_open_and_speed_quotients() {
        let x = pulses(125.0, 0.6, 2.0, 0.3);
        let p = periods(&x, 1.0).unwrap();
        assert!((FS / p.period_samples / 125.0 - 1.0).abs() < 1e-3);
        // Open above 1% of the peak: the raised-cosine rise is below 1% for
        // acos(0.98)/π = 6.4% of Tp and the cosine fall for 1 − 2acos(0.01)/π = 0.64% of Tn.
        let tp = 0.6 * 2.0 / 3.0;
        let tn = 0.6 / 3.0;
        let expected_oq = tp * (1.0 - (0.98f64).acos() / PI) + tn * 2.0 * (0.01f64).acos() / PI;
        let oq = open_quotient(&x, &p, 0.01);
        // One sample of 353 per period at each edge: 2/353 = 0.6%.
        assert!((oq - expected_oq).abs() < 0.006, "{oq} vs {expected_oq}");
        // Speed quotient at the 1% level: SQ·(1 − acos(0.98)/π)/(2acos(0.01)/π).
        let expected_sq = 2.0 * (1.0 - (0.98f64).acos() / PI) / (2.0 * (0.01f64).acos() / PI);
        let sq = speed_quotient(&x, &p, 0.01).unwrap();
        // One sample in ~71 of closing time: 1.5%.
        assert!((sq / expected_sq - 1.0).abs() < 0.02, "{sq} vs {expected_sq}");
        assert!((peak(&x, &p) - 500.0).abs() < 0.01);
        // Steepest fall of A·cos(π t/(2Tn)): A·π/(2Tn) at the end of the fall.
        let mfdr = max_flow_declination(&x, &p, FS);
        let expected = 500.0 * PI / (2.0 * tn / 125.0);
        assert!((mfdr / expected - 1.0).abs() < 0.02, "{mfdr} vs {expected}");
    }

    #[test]
    fn when_spectrogram_of_a_1khz_tone_expect_peak_bin_at_1khz() {
        let x: Vec<f64> = (0..4410).map(|i| (2.0 * PI * 1000.0 * i as f64 / FS).sin()).collect();
        let sg = spectrogram(&x, FS, 0.004, 0.002, 5000.0);
        assert!(sg.db.len() > 40);
        let frame = &sg.db[10];
        let k = (0..frame.len()).max_by(|&a, &b| frame[a].total_cmp(&frame[b])).unwrap();
        // Bin spacing 44100/1024 = 43 Hz: the peak lies within one bin of 1 kHz.
        assert!((sg.freqs_hz[k] - 1000.0).abs() < 43.1, "{}", sg.freqs_hz[k]);
    }

    #[test]
    fn when_upper_lags_lower_by_55_degrees_expect_55() {
        let f0 = 150.0;
        let lower: Vec<f64> = (0..13230).map(|i| (2.0 * PI * f0 * i as f64 / FS).sin().max(0.0)).collect();
        let upper: Vec<f64> = (0..13230).map(|i| (2.0 * PI * f0 * i as f64 / FS - 55f64.to_radians()).sin().max(0.0)).collect();
        let p = periods(&lower, 1e-3).unwrap();
        let lag = phase_lag_deg(&lower, &upper, &p);
        // Parabolic interpolation of a 294-sample period: error < 0.2°.
        assert!((lag - 55.0).abs() < 0.2, "{lag}");
    }
}
