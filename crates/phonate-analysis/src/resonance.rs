//! Resonances of a sampled magnitude response: local maxima refined by a
//! parabola through the three samples around each (in dB), and −3 dB bandwidths
//! from linear interpolation of the half-power crossings on each side.

/// A resonance: peak frequency and −3 dB bandwidth.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Resonance {
    pub f_hz: f64,
    pub bandwidth_hz: f64,
    pub peak_db: f64,
}

/// Peaks of `mag_db` sampled at increasing `f_hz`. A peak must stand at least
/// `min_prominence_db` above the lower of its neighbouring minima, which drops
/// numerical ripples.
pub fn resonances(f_hz: &[f64], mag_db: &[f64], min_prominence_db: f64) -> Vec<Resonance> {
    let n = f_hz.len();
    let mut out = Vec::new();
    if n < 3 {
        return out;
    }
    for i in 1..n - 1 {
        if !(mag_db[i] > mag_db[i - 1] && mag_db[i] >= mag_db[i + 1]) {
            continue;
        }
        // Prominence: descend to the minima on each side.
        let mut l = i;
        while l > 0 && mag_db[l - 1] <= mag_db[l] {
            l -= 1;
        }
        let mut r = i;
        while r + 1 < n && mag_db[r + 1] <= mag_db[r] {
            r += 1;
        }
        let prominence = mag_db[i] - mag_db[l].max(mag_db[r]);
        if prominence < min_prominence_db && !(l == 0 || r == n - 1) {
            continue;
        }
        let (y0, y1, y2) = (mag_db[i - 1], mag_db[i], mag_db[i + 1]);
        let denom = y0 - 2.0 * y1 + y2;
        let delta = if denom.abs() > 0.0 { 0.5 * (y0 - y2) / denom } else { 0.0 };
        let df = f_hz[i + 1] - f_hz[i];
        let f = f_hz[i] + delta * df;
        let peak = y1 - 0.25 * (y0 - y2) * delta;
        let level = peak - 10.0 * 2f64.log10();
        let cross = |a: usize, b: usize| -> f64 {
            let t = (level - mag_db[a]) / (mag_db[b] - mag_db[a]);
            f_hz[a] + t * (f_hz[b] - f_hz[a])
        };
        let mut lo = None;
        let mut k = i;
        while k > 0 {
            if mag_db[k - 1] < level {
                lo = Some(cross(k - 1, k));
                break;
            }
            if mag_db[k - 1] > mag_db[k] {
                break;
            }
            k -= 1;
        }
        let mut hi = None;
        let mut k = i;
        while k + 1 < n {
            if mag_db[k + 1] < level {
                hi = Some(cross(k + 1, k));
                break;
            }
            if mag_db[k + 1] > mag_db[k] {
                break;
            }
            k += 1;
        }
        let bw = match (lo, hi) {
            (Some(a), Some(b)) => b - a,
            (Some(a), None) => 2.0 * (f - a),
            (None, Some(b)) => 2.0 * (b - f),
            (None, None) => f64::NAN,
        };
        out.push(Resonance { f_hz: f, bandwidth_hz: bw, peak_db: peak });
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn when_second_order_resonator_expect_f0_and_bandwidth() {
        // |H|² of a second-order resonance 1/(1 − (f/f0)² + j f/(Q f0)): peak near f0,
        // −3 dB bandwidth f0/Q for high Q (exactly, for the power response in ω).
        let (f0, q) = (500.0, 10.0);
        let f: Vec<f64> = (1..2000).map(|i| i as f64).collect();
        let db: Vec<f64> = f
            .iter()
            .map(|&x| {
                let r = 1.0 - (x / f0).powi(2);
                let im = x / (q * f0);
                -10.0 * (r * r + im * im).log10()
            })
            .collect();
        let res = resonances(&f, &db, 1.0);
        assert_eq!(res.len(), 1);
        // Peak of this low-pass form sits at f0·sqrt(1 − 1/(2Q²)) = 498.7 Hz.
        assert!((res[0].f_hz - f0 * (1.0 - 1.0 / (2.0 * q * q)).sqrt()).abs() < 0.05, "{:?}", res);
        // Bandwidth within 1% of f0/Q (the asymmetry of this form is O(1/Q²)).
        assert!((res[0].bandwidth_hz / (f0 / q) - 1.0).abs() < 0.01, "{:?}", res);
    }
}
