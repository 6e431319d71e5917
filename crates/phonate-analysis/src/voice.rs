//! Voice measures on glottal signals, with the definitions of
//! `docs/voice-measures.md`: F0, open quotient, speed quotient, peak and
//! minimum flow, maximum flow declination rate (the flow-glottogram measures of
//! Holmberg, Hillman & Perkell 1988, JASA 84:511) and the phase lag between the
//! two glottal edges (Ishizaka & Flanagan 1972 p.1251, "phase difference").
//!
//! Every signal is first band-limited at [`VoiceConfig::cutoff_hz`] and
//! resampled to at least [`VoiceConfig::grid_rate_hz`] ([`crate::bandlimit`]),
//! and every instant (a crossing, a peak) is located on that signal. A measure
//! then depends on the waveform, not on where the simulation's samples fell:
//! with a fixed cutoff the same pulse gives the same number at 16 and 96 kHz.

use crate::bandlimit::{level_crossings, refined_max, BandLimited, EvenSpectrum, Parts};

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

/// Why a signal has no sustained oscillation, for the summary's null reasons.
fn not_periodic(x: &[f64], min_peak_to_peak: f64) -> Option<String> {
    let n = x.len();
    if n < 16 {
        return Some(format!("the signal has {n} samples, too few to measure"));
    }
    if x.iter().any(|v| !v.is_finite()) {
        return Some("the signal is not finite".into());
    }
    let pp = |s: &[f64]| s.iter().cloned().fold(f64::NEG_INFINITY, f64::max) - s.iter().cloned().fold(f64::INFINITY, f64::min);
    if pp(x) < min_peak_to_peak {
        return Some(format!("no oscillation: the peak-to-peak swing {:.4} is below the threshold {:.4}", pp(x), min_peak_to_peak));
    }
    let (q3, q4) = (&x[n / 2..3 * n / 4], &x[3 * n / 4..]);
    if pp(q4) < 0.8 * pp(q3) {
        return Some("the oscillation decays (last quarter below 80% of the swing of the quarter before)".into());
    }
    None
}

/// Detects a sustained oscillation: at least 3 whole periods, period jitter
/// (standard deviation / mean) below 10%, a peak-to-peak amplitude of at least
/// `min_peak_to_peak`, and an amplitude in the last quarter of the signal at
/// least 80% of that in the quarter before (not a decaying transient).
pub fn periods(x: &[f64], min_peak_to_peak: f64) -> Option<Periods> {
    periods_or_reason(x, min_peak_to_peak).ok()
}

fn periods_or_reason(x: &[f64], min_peak_to_peak: f64) -> Result<Periods, String> {
    if let Some(reason) = not_periodic(x, min_peak_to_peak) {
        return Err(reason);
    }
    let starts = upward_crossings(x);
    if starts.len() < 4 {
        return Err(format!("fewer than 3 whole periods ({} upward crossings of the mean)", starts.len()));
    }
    let d: Vec<f64> = starts.windows(2).map(|w| w[1] - w[0]).collect();
    let mean = d.iter().sum::<f64>() / d.len() as f64;
    let var = d.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / d.len() as f64;
    if var.sqrt() > 0.1 * mean {
        return Err(format!("not periodic: the period jitter is {:.0}% (a voice has below 10%)", 100.0 * var.sqrt() / mean));
    }
    Ok(Periods { starts, period_samples: mean })
}

/// F0 in Hz of a sustained oscillation (see [`periods`]), else None.
pub fn f0_hz(x: &[f64], sample_rate_hz: f64, min_peak_to_peak: f64) -> Option<f64> {
    periods(x, min_peak_to_peak).map(|p| sample_rate_hz / p.period_samples)
}

/// The stated choices behind the measures (docs/voice-measures.md).
#[derive(Clone, Debug, PartialEq)]
pub struct VoiceConfig {
    /// Low-pass cutoff of the signals whose instants are located (cycle starts,
    /// opening, peak, closing), Hz.
    pub cutoff_hz: f64,
    /// Low-pass cutoff of the flow whose derivative gives the MFDR, Hz.
    pub mfdr_cutoff_hz: f64,
    /// Minimum rate of the interpolated grid, Hz.
    pub grid_rate_hz: f64,
    /// The flow is "open" above min + `open_level`·(peak − min) of its cycle.
    pub open_level: f64,
    /// A cycle closes when its glottal area falls to `closure_area_fraction` of
    /// the peak area or below (or, without an area, its flow falls to
    /// `closure_flow_fraction` of the peak flow or below).
    pub closure_area_fraction: f64,
    pub closure_flow_fraction: f64,
}

impl Default for VoiceConfig {
    fn default() -> Self {
        // 2 kHz for the instants: 13 harmonics of a 150 Hz voice keep the pulse's
        // shape, and the ripple of the tract's F3 and F4 (2.7–3 kHz on
        // two_mass_a), which moves the flow's peak by a ripple period, is gone.
        // 4 kHz for the MFDR: the widest band that the lowest rate phonate runs
        // at (16 kHz) carries with the same filter (half its Nyquist frequency);
        // the MFDR of a pulse that closes with a corner grows with the band.
        // 10%: the level of Holmberg et al. (1988)'s open-phase judgement is a
        // convention; 10% of the AC flow is clear of the tract ripple in the
        // closed phase and of the rounding of the band-limited closing corner.
        // 1% of the peak area resolves closure without counting a leak.
        VoiceConfig {
            cutoff_hz: 2000.0,
            mfdr_cutoff_hz: 4000.0,
            grid_rate_hz: 192_000.0, open_level: 0.1, closure_area_fraction: 0.01, closure_flow_fraction: 0.05 }
    }
}

/// The glottal signals of a run over its steady part (same length, same rate).
pub struct VoiceSignals<'a> {
    pub sample_rate_hz: f64,
    /// Glottal volume velocity, cm³/s.
    pub flow_cm3_s: &'a [f64],
    /// The narrowest glottal area (cm²), which defines the cycle and closure; None
    /// for a flow-driven tract (the flow then defines both).
    pub area_cm2: Option<&'a [f64]>,
    /// Lower and upper edge areas of a mass model, for the phase lag.
    pub edges_cm2: Option<(&'a [f64], &'a [f64])>,
}

/// The measures of one run; a None has its reason in `null_reasons`.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct VoiceMeasures {
    pub f0_hz: Option<f64>,
    pub open_quotient: Option<f64>,
    pub speed_quotient: Option<f64>,
    /// Mean over cycles of the cycle's peak flow (the whole signal's maximum
    /// when there are no cycles), cm³/s.
    pub peak_flow_cm3_s: Option<f64>,
    /// Mean over cycles of the cycle's minimum flow (Holmberg's "minimum flow",
    /// the DC leak): the median flow of its closed phase, or the smallest flow
    /// between the neighbouring peaks of a glottis that does not close, cm³/s.
    pub min_flow_cm3_s: Option<f64>,
    /// Mean over cycles of the most negative dU/dt, as a positive number, cm³/s².
    pub max_flow_declination: Option<f64>,
    pub phase_lag_deg: Option<f64>,
    /// Number of flow pulses the per-cycle measures average over.
    pub n_cycles: usize,
    /// (measure, why it is null).
    pub null_reasons: Vec<(&'static str, String)>,
}

/// Per-pulse instants on the fine grid (fractional indices) and values.
struct Pulse {
    open: f64,
    peak: f64,
    close: f64,
    peak_flow: f64,
    min_flow: f64,
    mfdr: f64,
    closes: bool,
}

/// The flow pulses between successive period starts: peak, the cycle's
/// minimum (over the neighbouring inter-peak gaps, at the instants the glottis
/// is closed when it closes there), opening (the first upward crossing of the
/// open level after the previous pulse fell below it) and closing (the first
/// downward crossing after the peak). `closed_at` marks the fine-grid instants
/// of a closed glottis; `closed` says whether a span of them reaches closure.
fn pulses(u: &BandLimited, du_dt: &[f64], starts: &[f64], level: f64, closed_at: &[bool], closed: &dyn Fn(usize, usize) -> bool) -> Vec<Pulse> {
    let peaks: Vec<(f64, f64)> = starts.windows(2).filter_map(|w| refined_max(&u.x, w[0].ceil() as usize..w[1].ceil() as usize)).collect();
    let span = |a: f64, b: f64| a.ceil() as usize..(b.floor() as usize + 1).min(u.x.len());
    let min_of = |a: f64, b: f64| u.x[span(a, b)].iter().cloned().fold(f64::INFINITY, f64::min);
    // The baseline is the closed phase's flow (Holmberg et al.'s minimum flow,
    // the leak): the median of the flow at the closed instants, which neither
    // the band limit's ringing around closure nor a reversed flow next to it
    // moves. A reversed flow just after opening (a quasi-steady flow law while
    // the tract's pressure is above the lungs') taken as the baseline put the
    // 10% level below the closed phase's flow and counted it as open.
    let mut closed_flow: Vec<f64> = Vec::new();
    let mut out = Vec::new();
    for w in peaks.windows(3) {
        let ((p0, _), (p, peak_flow), (p2, _)) = (w[0], w[1], w[2]);
        closed_flow.clear();
        closed_flow.extend(span(p0, p2).filter(|&i| closed_at[i]).map(|i| u.x[i]));
        let min_flow = if closed_flow.is_empty() { min_of(p0, p).min(min_of(p, p2)) } else { median(&mut closed_flow) };
        let thr = min_flow + level * (peak_flow - min_flow);
        let (a, b) = (p0.ceil() as usize, (p2.floor() as usize + 1).min(u.x.len()));
        let seg = &u.x[a..b];
        let off = |v: f64| v + a as f64;
        let rel = p - a as f64;
        let Some(&fell) = level_crossings(seg, thr, false).iter().find(|&&c| c < rel) else { continue };
        let Some(&open) = level_crossings(seg, thr, true).iter().find(|&&c| c > fell && c < rel) else { continue };
        let Some(&close) = level_crossings(seg, thr, false).iter().find(|&&c| c > rel) else { continue };
        let mfdr = du_dt[p.ceil() as usize..(p2.floor() as usize + 1).min(du_dt.len())].iter().map(|d| -d).fold(0.0, f64::max);
        let closes = closed(off(fell).floor() as usize, off(open).ceil() as usize);
        out.push(Pulse { open: off(open), peak: p, close: off(close), peak_flow, min_flow, mfdr, closes });
    }
    out
}

/// The median of a non-empty slice (reordered).
fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

fn mean(v: impl Iterator<Item = f64>) -> Option<f64> {
    let (s, n) = v.fold((0.0, 0usize), |(s, n), x| (s + x, n + 1));
    (n > 0).then(|| s / n as f64)
}

/// The band-limited signals the measures locate their instants on
/// ([`crate::bandlimit`]), computed once for [`measure_limited`] and the
/// perturbation measures of the same signals: the flow at the instants'
/// cutoff, its derivative at the MFDR's cutoff on the same grid (from the
/// same transform), and the folds' area, which times the cycles, with the
/// threshold of a sustained oscillation.
pub struct LimitedSignals {
    /// The flow (its `x` only).
    pub flow: BandLimited,
    /// d(flow)/dt at [`VoiceConfig::mfdr_cutoff_hz`], on the flow's grid.
    pub flow_dx_dt: Vec<f64>,
    /// The folds' area where there is one (`x` only); see [`LimitedSignals::timing`].
    pub area: Option<BandLimited>,
    /// The smallest peak-to-peak swing of the timing signal that counts as a cycle.
    pub timing_min_peak_to_peak: f64,
}

impl LimitedSignals {
    /// The band-limited signals of `s` at the cutoffs and grid of `cfg`.
    pub fn of(s: &VoiceSignals, cfg: &VoiceConfig) -> LimitedSignals {
        let fs = s.sample_rate_hz;
        let spectrum = EvenSpectrum::of(s.flow_cm3_s, fs);
        let flow = spectrum.band_limited(cfg.cutoff_hz, cfg.grid_rate_hz, Parts::Signal);
        let flow_dx_dt = spectrum.band_limited(cfg.mfdr_cutoff_hz, flow.rate_hz, Parts::Derivative).dx_dt;
        // The period comes from the folds' area where there is one: the flow
        // carries the tract's ripple on top, and (two_mass_a at 16 to 32 kHz) can
        // fall back almost to zero just after opening.
        let (area, timing_min_peak_to_peak) = match s.area_cm2 {
            Some(a) => (Some(band_limited_signal(a, fs, cfg)), 0.05 * a.iter().cloned().fold(0.0, f64::max) + 1e-6),
            // A sustained oscillation modulates the flow by 5% of its peak (+1 cm³/s):
            // the decaying tract ripple over a static glottis stays far below that.
            None => (None, 0.05 * s.flow_cm3_s.iter().cloned().reduce(f64::max).unwrap_or(0.0).abs() + 1.0),
        };
        LimitedSignals { flow, flow_dx_dt, area, timing_min_peak_to_peak }
    }

    /// The signal that times the cycles: the folds' area, else the flow.
    pub fn timing(&self) -> &BandLimited {
        self.area.as_ref().unwrap_or(&self.flow)
    }
}

/// `x` band-limited at the instants' cutoff, its samples only.
fn band_limited_signal(x: &[f64], fs: f64, cfg: &VoiceConfig) -> BandLimited {
    EvenSpectrum::of(x, fs).band_limited(cfg.cutoff_hz, cfg.grid_rate_hz, Parts::Signal)
}

/// All measures of `s` with the choices of `cfg` (docs/voice-measures.md).
pub fn measure(s: &VoiceSignals, cfg: &VoiceConfig) -> VoiceMeasures {
    measure_limited(s, cfg, &LimitedSignals::of(s, cfg))
}

/// [`measure`], on the band-limited signals `l` of `s` (`LimitedSignals::of(s, cfg)`).
pub fn measure_limited(s: &VoiceSignals, cfg: &VoiceConfig, l: &LimitedSignals) -> VoiceMeasures {
    let fs = s.sample_rate_hz;
    let (u, timing, min_pp) = (&l.flow, l.timing(), l.timing_min_peak_to_peak);
    let mut m = VoiceMeasures { peak_flow_cm3_s: s.flow_cm3_s.iter().cloned().reduce(f64::max), ..Default::default() };
    let per_cycle = ["f0_hz", "open_quotient", "speed_quotient", "max_flow_declination", "phase_lag_deg"];
    let p = match periods_or_reason(&timing.x, min_pp) {
        Ok(p) => p,
        Err(reason) => {
            let reason = format!("no sustained oscillation: {reason}");
            m.null_reasons = per_cycle.iter().filter(|k| **k != "phase_lag_deg" || s.edges_cm2.is_some()).map(|k| (*k, reason.clone())).collect();
            m.null_reasons.push(("min_flow_cm3_s", reason));
            return m;
        }
    };
    let rate = timing.rate_hz;
    m.f0_hz = Some(rate / p.period_samples);
    // Closure is judged on the raw samples between a pulse's fall and its next opening.
    let ratio = fs / rate;
    let (closure_signal, closure_level) = match s.area_cm2 {
        Some(area) => (area, cfg.closure_area_fraction * area.iter().cloned().fold(0.0, f64::max)),
        None => (s.flow_cm3_s, cfg.closure_flow_fraction * m.peak_flow_cm3_s.unwrap_or(0.0)),
    };
    let closed = |a: usize, b: usize| {
        let (a, b) = ((a as f64 * ratio) as usize, ((b as f64 * ratio).ceil() as usize + 1).min(s.flow_cm3_s.len()));
        closure_signal[a..b].iter().cloned().fold(f64::INFINITY, f64::min) <= closure_level
    };
    // Each fine-grid instant is closed when the raw sample it falls in is.
    let closed_at: Vec<bool> = (0..u.x.len()).map(|i| closure_signal.get((i as f64 * ratio) as usize).is_some_and(|&v| v <= closure_level)).collect();
    let pulses = pulses(u, &l.flow_dx_dt, &p.starts, cfg.open_level, &closed_at, &closed);
    m.n_cycles = pulses.len();
    if pulses.is_empty() {
        let r = "no flow pulse rises and falls through its open level between two periods".to_string();
        m.null_reasons.extend(["open_quotient", "speed_quotient", "max_flow_declination", "min_flow_cm3_s"].map(|k| (k, r.clone())));
    } else {
        m.peak_flow_cm3_s = mean(pulses.iter().map(|q| q.peak_flow));
        m.min_flow_cm3_s = mean(pulses.iter().map(|q| q.min_flow));
        m.max_flow_declination = mean(pulses.iter().map(|q| q.mfdr));
        let n_closed = pulses.iter().filter(|q| q.closes).count();
        if 2 * n_closed < pulses.len() {
            let reason = no_closure_reason(s, cfg, &m);
            m.null_reasons.extend(["open_quotient", "speed_quotient"].map(|k| (k, reason.clone())));
        } else {
            let closing: Vec<&Pulse> = pulses.iter().filter(|q| q.closes).collect();
            m.open_quotient = mean(closing.iter().map(|q| (q.close - q.open) / p.period_samples));
            m.speed_quotient = mean(closing.iter().map(|q| (q.peak - q.open) / (q.close - q.peak)));
        }
    }
    if let Some((lower, upper)) = s.edges_cm2 {
        m.phase_lag_deg = Some(if lower == upper { 0.0 } else { phase_lag(&band_limited_signal(lower, fs, cfg), &band_limited_signal(upper, fs, cfg), p.period_samples) });
    }
    m
}

/// The null reason of OQ and SQ for a glottis that does not close.
fn no_closure_reason(s: &VoiceSignals, cfg: &VoiceConfig, m: &VoiceMeasures) -> String {
    match s.area_cm2 {
        Some(a) => {
            let (lo, hi) = a.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), &v| (l.min(v), h.max(v)));
            format!(
                "the glottis never closes: its smallest area {lo:.4} cm² is {:.1}% of its peak {hi:.4} cm² (closure: at most {}%)",
                100.0 * lo / hi,
                100.0 * cfg.closure_area_fraction
            )
        }
        None => format!(
            "the flow never closes: its minimum {:.1} cm³/s is {:.1}% of its peak {:.1} cm³/s (closure: at most {}%)",
            m.min_flow_cm3_s.unwrap_or(f64::NAN),
            100.0 * m.min_flow_cm3_s.unwrap_or(f64::NAN) / m.peak_flow_cm3_s.unwrap_or(f64::NAN),
            m.peak_flow_cm3_s.unwrap_or(f64::NAN),
            100.0 * cfg.closure_flow_fraction
        ),
    }
}

/// Phase lag of `upper` behind `lower`, degrees in (−180, 180]: the mean delay
/// of each upward crossing of the upper edge's mean after the nearest one of the
/// lower edge's, as a fraction of the period.
fn phase_lag(lower: &BandLimited, upper: &BandLimited, period: f64) -> f64 {
    let (lo, up) = (upward_crossings(&lower.x), upward_crossings(&upper.x));
    let lags = lo.iter().filter_map(|&l| up.iter().find(|&&u| u > l - 0.5 * period).map(|&u| u - l)).filter(|d| d.abs() <= 0.5 * period);
    mean(lags).map_or(f64::NAN, |d| d / period * 360.0)
}

#[cfg(test)]
#[path = "voice_tests.rs"]
mod tests;
