//! Preparation of the measured waveforms: checks, the F0 estimate, and the
//! resampling onto the working grid of whole cycles (and, for Stage A, the
//! one-period average in phase bins).

use super::{FitConfig, FitError, Waveform, PHASE_BINS, WORK_SAMPLES_PER_CYCLE};

fn check_waveform(signal: &'static str, w: &Waveform) -> Result<(), FitError> {
    let bad = |message: String| FitError::BadWaveform { signal, message };
    if w.t_s.len() != w.values.len() {
        return Err(bad(format!("{} times but {} values", w.t_s.len(), w.values.len())));
    }
    if w.t_s.len() < 8 {
        return Err(bad(format!("{} samples; at least 8 are needed", w.t_s.len())));
    }
    for i in 0..w.t_s.len() {
        if !w.t_s[i].is_finite() || !w.values[i].is_finite() {
            return Err(bad(format!("sample {i}: non-finite value (t = {}, value = {})", w.t_s[i], w.values[i])));
        }
        if i > 0 && w.t_s[i] <= w.t_s[i - 1] {
            return Err(bad(format!("sample {i}: time {} s does not increase (previous {} s)", w.t_s[i], w.t_s[i - 1])));
        }
    }
    Ok(())
}

/// Linear interpolation of `w` at `t` (t inside the record).
fn interp(w: &Waveform, t: f64) -> f64 {
    let ts = &w.t_s;
    let i = ts.partition_point(|&x| x <= t);
    if i == 0 {
        return w.values[0];
    }
    if i >= ts.len() {
        return w.values[ts.len() - 1];
    }
    let (t0, t1) = (ts[i - 1], ts[i]);
    let a = (t - t0) / (t1 - t0);
    w.values[i - 1] * (1.0 - a) + w.values[i] * a
}

/// F0 of a waveform from its autocorrelation after uniform resampling at its mean rate.
pub fn estimate_f0_hz(signal: &'static str, w: &Waveform, f0_search_hz: (f64, f64)) -> Result<f64, FitError> {
    check_waveform(signal, w)?;
    let n = w.t_s.len();
    let dur = w.t_s[n - 1] - w.t_s[0];
    let fs = (n - 1) as f64 / dur;
    let x: Vec<f64> = (0..n).map(|i| interp(w, w.t_s[0] + i as f64 / fs)).collect();
    // f0_autocorrelation_hz needs lag_max + 2 < n/2, lag_max = ceil(fs/f_min).
    let f_min = f0_search_hz.0.max(fs / (n as f64 / 2.0 - 4.0));
    if !(f_min < f0_search_hz.1) || n < 16 {
        return Err(FitError::TooFewCycles { signal, cycles: dur * f0_search_hz.1, f0_hz: f0_search_hz.1 });
    }
    crate::f0::f0_autocorrelation_hz(&x, fs, f_min, f0_search_hz.1).ok_or(FitError::NoPeriod { signal, f_min_hz: f_min, f_max_hz: f0_search_hz.1 })
}

/// The measured waveforms on the working grid.
pub(super) struct Prepared {
    pub(super) f0_est: f64,
    pub(super) t0: f64,
    pub(super) cycles: usize,
    /// WORK_SAMPLES_PER_CYCLE per cycle.
    pub(super) t_s: Vec<f64>,
    pub(super) area: Vec<f64>,
    pub(super) egg: Option<Vec<f64>>,
    /// Stage A: PHASE_BINS per cycle, averaged over the cycles, and the sum of squares over all samples.
    pub(super) area_fold: Vec<f64>,
    pub(super) area_sq: f64,
    pub(super) egg_fold: Option<Vec<f64>>,
    pub(super) egg_sq: f64,
    pub(super) egg_ac_sq: f64,
    /// Σ (g − mean)² of the EGG on the working grid.
    pub(super) egg_ac_sq_work: f64,
}

pub(super) fn prepare(area: &Waveform, egg: Option<&Waveform>, cfg: &FitConfig) -> Result<Prepared, FitError> {
    check_waveform("area", area)?;
    // An area is an opening: measurement noise may dip below zero at closure,
    // but a mean that is not positive is a sign or offset error, which the
    // fit would otherwise absorb into a poor error distance.
    let mean_area = area.values.iter().sum::<f64>() / area.values.len() as f64;
    if !(mean_area > 0.0) {
        return Err(FitError::BadWaveform { signal: "area", message: format!("the mean area is {mean_area} cm², not positive; a glottal area is an opening (≥ 0, up to noise at closure)") });
    }
    if let Some(e) = egg {
        check_waveform("egg", e)?;
    }
    let f0_est = estimate_f0_hz("area", area, cfg.f0_search_hz)?;
    let mut t0 = area.t_s[0];
    let mut t1 = area.t_s[area.t_s.len() - 1];
    if let Some(e) = egg {
        t0 = t0.max(e.t_s[0]);
        t1 = t1.min(e.t_s[e.t_s.len() - 1]);
    }
    let cycles_f = (t1 - t0) * f0_est;
    if !(cycles_f >= 2.0) {
        return Err(FitError::TooFewCycles { signal: if egg.is_some() { "area and egg" } else { "area" }, cycles: cycles_f.max(0.0), f0_hz: f0_est });
    }
    let cycles = (cycles_f.floor() as usize).min(cfg.max_cycles.max(2));
    let resample = |w: &Waveform, per_cycle: usize| -> (Vec<f64>, Vec<f64>) {
        let t: Vec<f64> = (0..cycles * per_cycle).map(|i| t0 + i as f64 / (f0_est * per_cycle as f64)).collect();
        let v = t.iter().map(|&ti| interp(w, ti)).collect();
        (t, v)
    };
    let (t_s, area_w) = resample(area, WORK_SAMPLES_PER_CYCLE);
    let egg_w = egg.map(|e| resample(e, WORK_SAMPLES_PER_CYCLE).1);
    let fold = |w: &Waveform| -> (Vec<f64>, f64, f64) {
        let (_, v) = resample(w, PHASE_BINS);
        let mut f = vec![0.0; PHASE_BINS];
        for (i, x) in v.iter().enumerate() {
            f[i % PHASE_BINS] += x / cycles as f64;
        }
        let sq = v.iter().map(|x| x * x).sum::<f64>();
        let mean = v.iter().sum::<f64>() / v.len() as f64;
        let ac = v.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>();
        (f, sq, ac)
    };
    let (area_fold, area_sq, _) = fold(area);
    if !(area_sq > 0.0) {
        return Err(FitError::BadWaveform { signal: "area", message: "the area is zero throughout".into() });
    }
    let (egg_fold, egg_sq, egg_ac_sq) = match egg {
        Some(e) => {
            let (f, sq, ac) = fold(e);
            if !(ac > 0.0) {
                return Err(FitError::BadWaveform { signal: "egg", message: "the EGG is constant".into() });
            }
            (Some(f), sq, ac)
        }
        None => (None, 0.0, 0.0),
    };
    let egg_ac_sq_work = egg_w.as_ref().map_or(0.0, |e| {
        let mean = e.iter().sum::<f64>() / e.len() as f64;
        e.iter().map(|x| (x - mean) * (x - mean)).sum()
    });
    Ok(Prepared { f0_est, t0, cycles, t_s, area: area_w, egg: egg_w, area_fold, area_sq, egg_fold, egg_sq, egg_ac_sq, egg_ac_sq_work })
}
