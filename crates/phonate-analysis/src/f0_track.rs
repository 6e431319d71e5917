//! The F0 contour of a changing voice: one (t_s, f0_hz) per cycle over the
//! whole run, for speech whose F0 and amplitude move (glides, onsets). A cycle
//! starts where the signal rises through its local mean (over ±`HALF_WINDOW_S`),
//! interpolated to a fraction of a sample, after it has fallen below that mean
//! by 10% of the local half range (hysteresis against ripple). Stretches whose
//! local swing is under 5% of the run's largest swing are unvoiced.

/// Half the window of the local mean and range, s (two periods at 100 Hz).
pub const HALF_WINDOW_S: f64 = 0.01;
/// Longest period counted as one cycle, s (F0 below 20 Hz is a voicing gap).
pub const MAX_PERIOD_S: f64 = 0.05;

/// Per-cycle F0: (time of the cycle's middle, 1 / its period), in time order.
pub fn f0_track(x: &[f64], sample_rate_hz: f64) -> Vec<(f64, f64)> {
    let n = x.len();
    let block = ((HALF_WINDOW_S * sample_rate_hz) as usize).max(1);
    if n < 4 * block {
        return Vec::new();
    }
    // Min and max per block; the local range at i spans its block and both neighbours.
    let n_blocks = n.div_ceil(block);
    let (mut lo, mut hi) = (vec![f64::INFINITY; n_blocks], vec![f64::NEG_INFINITY; n_blocks]);
    for (i, &v) in x.iter().enumerate() {
        lo[i / block] = lo[i / block].min(v);
        hi[i / block] = hi[i / block].max(v);
    }
    let mut prefix = vec![0.0; n + 1];
    for (i, &v) in x.iter().enumerate() {
        prefix[i + 1] = prefix[i] + v;
    }
    let swing_all = hi.iter().cloned().fold(f64::NEG_INFINITY, f64::max) - lo.iter().cloned().fold(f64::INFINITY, f64::min);
    let local = |i: usize| -> (f64, f64) {
        let (a, b) = (i.saturating_sub(block), (i + block + 1).min(n));
        let mean = (prefix[b] - prefix[a]) / (b - a) as f64;
        let k = i / block;
        let (k0, k1) = (k.saturating_sub(1), (k + 1).min(n_blocks - 1));
        let range = hi[k0..=k1].iter().cloned().fold(f64::NEG_INFINITY, f64::max) - lo[k0..=k1].iter().cloned().fold(f64::INFINITY, f64::min);
        (mean, range)
    };
    let mut starts: Vec<f64> = Vec::new();
    let mut armed = false;
    // Each sample against its own local mean: the mean moves from sample to
    // sample, and a crossing judged against one mean for both samples can slip
    // between two steps and be lost.
    let mut prev = x[0] - local(0).0;
    for (i, &xi) in x.iter().enumerate().skip(1) {
        let (mean, range) = local(i);
        let cur = xi - mean;
        let last = std::mem::replace(&mut prev, cur);
        if range < 0.05 * swing_all {
            armed = false;
            continue;
        }
        if cur < -0.05 * range {
            armed = true;
        }
        let prev = last;
        if armed && prev < 0.0 && cur >= 0.0 {
            starts.push((i - 1) as f64 + prev / (prev - cur));
            armed = false;
        }
    }
    starts
        .windows(2)
        .filter_map(|w| {
            let period_s = (w[1] - w[0]) / sample_rate_hz;
            (period_s <= MAX_PERIOD_S).then(|| (0.5 * (w[0] + w[1]) / sample_rate_hz, 1.0 / period_s))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::TAU;

    #[test]
    fn when_a_sine_glides_and_swells_expect_the_instantaneous_frequency() {
        // f(t) = 100 + 100 t Hz over 1 s, amplitude 0.2 → 1 (a glide with an
        // onset). Per cycle the mean frequency over the cycle is the phase
        // advance 1/T; at the cycle's middle it differs from f(t) by the
        // curvature of the phase only (f is linear: below 1e-4 relative), plus
        // the crossing interpolation on a sampled sine (1e-4 at 44.1 kHz).
        let fs = 44_100.0;
        let x: Vec<f64> = (0..44_100)
            .map(|i| {
                let t = i as f64 / fs;
                (0.2 + 0.8 * t) * (TAU * (100.0 * t + 50.0 * t * t)).sin()
            })
            .collect();
        let track = f0_track(&x, fs);
        assert!(track.len() > 140, "{} cycles", track.len());
        for &(t, f) in &track {
            let expected = 100.0 + 100.0 * t;
            assert!((f / expected - 1.0).abs() < 2e-3, "t = {t}: {f} Hz, expected {expected}");
        }
    }

    #[test]
    fn when_the_signal_is_silent_or_short_expect_no_cycles() {
        assert!(f0_track(&[0.0; 10_000], 44_100.0).is_empty());
        assert!(f0_track(&[1.0, -1.0, 1.0], 44_100.0).is_empty());
    }
}
