//! Cycle-to-cycle perturbation of a voice by Praat's definitions
//! (REFERENCE_NEXT §5.2–5.3; Praat `fon/VoiceAnalysis.cpp`,
//! `fon/AmplitudeTier.cpp`, `fon/PointProcess.cpp`): local jitter (%), and
//! local shimmer (% and dB), measured on the glottal flow.
//!
//! Praat marks one pulse a period on the sound, at its main excitation; here
//! a pulse is that excitation on the glottal flow, the instant of its fastest
//! fall (the maximum flow declination, at closure) between two period starts
//! of the [`crate::voice`] measures, on the same band-limited fine grid (so a
//! pulse's time does not depend on where the simulation's samples fell). The
//! flow's peak would be a poor mark: it is broad, and where it falls within
//! the cycle moves with the cycle's length. A pulse's amplitude is Praat's
//! Hann-windowed RMS of the flow over
//! [t_i − 0.2·T_{i−1}, t_i + 0.2·T_i]. The period and amplitude tests are
//! Praat's, with its defaults ([`PraatLimits`]).

use crate::bandlimit::refined_max;
use crate::voice::{periods, LimitedSignals, VoiceConfig, VoiceSignals};

/// Praat's period and amplitude tests (defaults of `Get jitter (local)…` and
/// `Get shimmer (local)…`, `praat_Tiers.cpp`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PraatLimits {
    /// Shortest period counted, s.
    pub period_floor_s: f64,
    /// Longest period counted, s.
    pub period_ceiling_s: f64,
    /// Largest ratio of two neighbouring periods.
    pub max_period_factor: f64,
    /// Largest ratio of two neighbouring amplitudes.
    pub max_amplitude_factor: f64,
}

impl Default for PraatLimits {
    fn default() -> Self {
        PraatLimits { period_floor_s: 1e-4, period_ceiling_s: 0.02, max_period_factor: 1.3, max_amplitude_factor: 1.6 }
    }
}

/// The perturbation measures of one run; a None has its reason in `null_reasons`.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Perturbation {
    pub jitter_local_percent: Option<f64>,
    pub shimmer_local_percent: Option<f64>,
    pub shimmer_local_db: Option<f64>,
    /// Pulses found (one a period).
    pub n_pulses: usize,
    pub null_reasons: Vec<(&'static str, String)>,
}

const KEYS: [&str; 3] = ["jitter_local_percent", "shimmer_local_percent", "shimmer_local_db"];

/// Whether the interval from pulse `i` to `i + 1` is a period (Praat's
/// `PointProcess_isPeriod`): inside the floor and ceiling, and not more than
/// the period factor away from both of its neighbours.
fn is_period(t: &[f64], i: usize, lim: &PraatLimits) -> bool {
    if i + 1 >= t.len() {
        return false;
    }
    let p = t[i + 1] - t[i];
    if !(p > 0.0 && p >= lim.period_floor_s && p <= lim.period_ceiling_s) {
        return false;
    }
    let ratio = |q: f64| if q > 0.0 { (p / q).max(q / p) } else { f64::NAN };
    let prev = (i >= 1).then(|| ratio(t[i] - t[i - 1]));
    let next = (i + 2 < t.len()).then(|| ratio(t[i + 2] - t[i + 1]));
    !matches!((prev, next), (Some(a), Some(b)) if a > lim.max_period_factor && b > lim.max_period_factor)
}

/// Praat's local jitter (a fraction): the mean |T_{i+1} − T_i| over the
/// pairs of neighbouring periods that pass the tests, over the mean period.
pub fn jitter_local(t: &[f64], lim: &PraatLimits) -> Option<f64> {
    if t.len() < 3 {
        return None;
    }
    let mut n_periods = t.len() as i64 - 1;
    let mut sum = 0.0;
    for i in 1..t.len() - 1 {
        let (p1, p2) = (t[i] - t[i - 1], t[i + 1] - t[i]);
        let factor = (p1 / p2).max(p2 / p1);
        let ok = |p: f64| p >= lim.period_floor_s && p <= lim.period_ceiling_s;
        if ok(p1) && ok(p2) && factor <= lim.max_period_factor {
            sum += (p1 - p2).abs();
        } else {
            n_periods -= 1;
        }
    }
    let (n, total) = (0..t.len() - 1).filter(|&i| is_period(t, i, lim)).fold((0usize, 0.0), |(n, s), i| (n + 1, s + t[i + 1] - t[i]));
    (n_periods >= 2 && n > 0).then(|| sum / (n_periods - 1) as f64 / (total / n as f64))
}

/// Praat's Hann-windowed RMS of `x` (rate `rate_hz`) around `t_mid`.
fn hann_rms(x: &[f64], rate_hz: f64, t_mid: f64, left_s: f64, right_s: f64) -> Option<f64> {
    let lo = ((t_mid - left_s) * rate_hz).ceil().max(0.0) as usize;
    let hi = (((t_mid + right_s) * rate_hz).floor() as usize).min(x.len().saturating_sub(1));
    if hi < lo + 2 {
        return None;
    }
    let (mut sum, mut wsum) = (0.0, 0.0);
    for (i, v) in x.iter().enumerate().take(hi + 1).skip(lo) {
        let t = i as f64 / rate_hz;
        let width = if t < t_mid { left_s } else { right_s };
        let w = 0.5 + 0.5 * (std::f64::consts::PI * (t - t_mid) / width).cos();
        sum += (v * w).powi(2);
        wsum += w * w;
    }
    Some((sum / wsum).sqrt())
}

/// Praat's amplitude tier: (t_i, A_i) for each inner pulse whose two periods
/// pass the period tests and whose amplitude is positive.
pub fn amplitudes(t: &[f64], x: &[f64], rate_hz: f64, lim: &PraatLimits) -> Vec<(f64, f64)> {
    let mut out = Vec::new();
    for i in 1..t.len().saturating_sub(1) {
        let (p1, p2) = (t[i] - t[i - 1], t[i + 1] - t[i]);
        let ok = |p: f64| p >= lim.period_floor_s && p <= lim.period_ceiling_s;
        if ok(p1) && ok(p2) && (p1 / p2).max(p2 / p1) <= lim.max_period_factor {
            if let Some(a) = hann_rms(x, rate_hz, t[i], 0.2 * p1, 0.2 * p2).filter(|a| *a > 0.0) {
                out.push((t[i], a));
            }
        }
    }
    out
}

/// Praat's local shimmer of an amplitude tier: (fraction, dB). Pairs of
/// neighbouring points count when their interval is inside the floor and
/// ceiling and their ratio at most the amplitude factor; the fraction divides
/// by the mean of every point but the last, as Praat does.
pub fn shimmer_local(a: &[(f64, f64)], lim: &PraatLimits) -> (Option<f64>, Option<f64>) {
    let (mut n, mut abs, mut db) = (0usize, 0.0, 0.0);
    for w in a.windows(2) {
        let ((t1, a1), (t2, a2)) = (w[0], w[1]);
        let p = t2 - t1;
        if p >= lim.period_floor_s && p <= lim.period_ceiling_s && (a1 / a2).max(a2 / a1) <= lim.max_amplitude_factor {
            abs += (a1 - a2).abs();
            db += (a1 / a2).log10().abs();
            n += 1;
        }
    }
    if n == 0 {
        return (None, None);
    }
    let mean = a[..a.len() - 1].iter().map(|p| p.1).sum::<f64>() / (a.len() - 1) as f64;
    ((mean != 0.0).then(|| abs / n as f64 / mean), Some(20.0 * db / n as f64))
}

/// Local jitter and shimmer of the flow of `s` (pulses as in the module doc).
pub fn measure(s: &VoiceSignals, cfg: &VoiceConfig, lim: &PraatLimits) -> Perturbation {
    measure_limited(lim, &LimitedSignals::of(s, cfg))
}

/// [`measure`], on the band-limited signals `l` of `s` (`LimitedSignals::of(s, cfg)`),
/// which the voice measures of the same signals read too.
pub fn measure_limited(lim: &PraatLimits, l: &LimitedSignals) -> Perturbation {
    let u = &l.flow;
    let fall: Vec<f64> = l.flow_dx_dt.iter().map(|d| -d).collect();
    let mut m = Perturbation::default();
    // The period starts as the voice measures find them: on the folds' area when there is one.
    let (timing, min_pp) = (&l.timing().x, l.timing_min_peak_to_peak);
    let Some(p) = periods(timing, min_pp) else {
        let why = "no sustained oscillation (see f0_hz)".to_string();
        m.null_reasons = KEYS.iter().map(|k| (*k, why.clone())).collect();
        return m;
    };
    let t: Vec<f64> = p.starts.windows(2).filter_map(|w| refined_max(&fall, w[0].ceil() as usize..w[1].ceil() as usize)).map(|(i, _)| i / u.rate_hz).collect();
    m.n_pulses = t.len();
    m.jitter_local_percent = jitter_local(&t, lim).map(|j| 100.0 * j);
    if m.jitter_local_percent.is_none() {
        m.null_reasons.push(("jitter_local_percent", format!("fewer than two pairs of neighbouring periods pass Praat's period tests ({} pulses)", t.len())));
    }
    let (local, db) = shimmer_local(&amplitudes(&t, &u.x, u.rate_hz, lim), lim);
    m.shimmer_local_percent = local.map(|x| 100.0 * x);
    m.shimmer_local_db = db;
    if db.is_none() {
        for k in &KEYS[1..] {
            m.null_reasons.push((k, "no pair of neighbouring pulse amplitudes passes Praat's period and amplitude tests".into()));
        }
    }
    m
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn when_periods_alternate_expect_praat_local_jitter_by_hand() {
        // Periods 10, 11, 10, 11 ms: |ΔT| = 1 ms for each of 3 pairs, mean
        // period 10.5 ms, so jitter = 1/10.5 = 9.5238% (Praat's formula by hand).
        let t = [0.0, 0.010, 0.021, 0.031, 0.042];
        let j = jitter_local(&t, &PraatLimits::default()).unwrap();
        assert!((j - 1.0 / 10.5).abs() < 1e-12, "{j}");
        // A 30 ms gap is above the 20 ms ceiling: its two pairs drop out (one
        // pair, 10 and 11 ms, is left: 1 ms), and the mean period leaves the gap
        // out but keeps the last 10 ms, whose only defined neighbour differs
        // by more than 1.3 (Praat drops a period only when both do): 31/3 ms.
        let t = [0.0, 0.010, 0.021, 0.051, 0.061];
        let j = jitter_local(&t, &PraatLimits::default()).unwrap();
        assert!((j - 1.0 / (31.0 / 3.0)).abs() < 1e-12, "{j}");
    }

    #[test]
    fn when_amplitudes_alternate_expect_praat_local_shimmer_by_hand() {
        // Amplitudes 1, 1.1, 1, 1.1 at 10 ms: |ΔA| = 0.1 for 3 pairs, the mean
        // of all points but the last is 3.1/3, so 0.1/(3.1/3) = 9.677%; each
        // pair gives |log10 1.1| = 0.041393, 20× that is 0.82785 dB.
        let a = [(0.0, 1.0), (0.01, 1.1), (0.02, 1.0), (0.03, 1.1)];
        let (local, db) = shimmer_local(&a, &PraatLimits::default());
        assert!((local.unwrap() - 0.3 / 3.1).abs() < 1e-12);
        assert!((db.unwrap() - 20.0 * 1.1f64.log10()).abs() < 1e-12);
    }

    #[test]
    fn when_sine_has_known_amplitude_expect_hann_rms_of_its_peak_region() {
        // A constant 2.0 has Hann-windowed RMS 2.0 whatever the window.
        let x = vec![2.0; 1000];
        assert!((hann_rms(&x, 1000.0, 0.5, 0.1, 0.05).unwrap() - 2.0).abs() < 1e-12);
    }
}
