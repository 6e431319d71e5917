//! The voice measures of each second of a run (`voice.per_second` in
//! summary.json; docs/voice-measures.md): speech that changes (a glide, an
//! onset) has no single F0 or OQ, so each second of run time [k, k + 1) s is
//! measured by itself, with the definitions of [`crate::voice::measure`].
//! F0 of a second is the mean of the per-cycle F0 of [`crate::f0_track`]
//! whose cycle middles fall in it, so it follows a glide (the steady part's
//! F0 needs a jitter below 10%, which a gliding second need not have).

use std::collections::BTreeMap;

use serde::Serialize;

use crate::voice::{measure, VoiceConfig, VoiceSignals};

/// A final partial second is measured when it holds at least this many
/// cycles of the F0 track (the steady measures need 3 whole periods).
pub const MIN_PARTIAL_CYCLES: usize = 3;

/// The measures of one second of a run; a null has its reason in `null_reasons`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SecondMeasures {
    pub t_start_s: f64,
    pub t_end_s: f64,
    /// Mean of the F0 track over the cycles whose middles fall in the second, Hz.
    pub f0_hz: Option<f64>,
    pub open_quotient: Option<f64>,
    pub speed_quotient: Option<f64>,
    pub peak_flow_cm3_s: Option<f64>,
    pub min_flow_cm3_s: Option<f64>,
    pub max_flow_declination: Option<f64>,
    pub phase_lag_deg: Option<f64>,
    /// Flow pulses the per-cycle flow measures average over.
    pub cycles: usize,
    /// Cycles of the F0 track in the second.
    pub f0_cycles: usize,
    pub null_reasons: BTreeMap<String, String>,
}

/// Whole seconds of run time, and a final partial second with at least
/// [`MIN_PARTIAL_CYCLES`] cycles of `track`. `s` holds the signals from run
/// time `t0_s` on (a streamed run keeps a window that may start late: a
/// second that began before the window is left out); `track` is the F0 track
/// (t_s, f0_hz) of those signals, times from their first sample.
pub fn per_second(s: &VoiceSignals, track: &[(f64, f64)], t0_s: f64, cfg: &VoiceConfig) -> Vec<SecondMeasures> {
    let fs = s.sample_rate_hz;
    let n = s.flow_cm3_s.len();
    let t_end_run = t0_s + n as f64 / fs;
    let mut out = Vec::new();
    let mut k = t0_s.ceil();
    while k < t_end_run {
        let (a, b) = (k, (k + 1.0).min(t_end_run));
        let in_second: Vec<f64> = track.iter().filter(|(t, _)| (a..b).contains(&(t0_s + t))).map(|p| p.1).collect();
        let whole = b == k + 1.0;
        if !whole && in_second.len() < MIN_PARTIAL_CYCLES {
            break;
        }
        // Sample i is at run time t0 + i/fs; the second holds i in [i_a, i_b).
        let (i_a, i_b) = ((((a - t0_s) * fs).round() as usize).min(n), (((b - t0_s) * fs).round() as usize).min(n));
        let slice = |x: &[f64]| x[i_a..i_b].to_vec();
        let (flow, area) = (slice(s.flow_cm3_s), s.area_cm2.map(slice));
        let edges = s.edges_cm2.map(|(l, u)| (slice(l), slice(u)));
        let sig = VoiceSignals { sample_rate_hz: fs, flow_cm3_s: &flow, area_cm2: area.as_deref(), edges_cm2: edges.as_ref().map(|(l, u)| (l.as_slice(), u.as_slice())) };
        let m = measure(&sig, cfg);
        let mut null_reasons: BTreeMap<String, String> = m.null_reasons.iter().filter(|(k, _)| *k != "f0_hz").map(|(k, v)| (k.to_string(), v.clone())).collect();
        let f0_hz = (!in_second.is_empty()).then(|| in_second.iter().sum::<f64>() / in_second.len() as f64);
        if f0_hz.is_none() {
            null_reasons.insert("f0_hz".into(), "no cycle of the F0 track in this second (unvoiced)".into());
        }
        out.push(SecondMeasures {
            t_start_s: a,
            t_end_s: b,
            f0_hz,
            open_quotient: m.open_quotient,
            speed_quotient: m.speed_quotient,
            peak_flow_cm3_s: m.peak_flow_cm3_s,
            min_flow_cm3_s: m.min_flow_cm3_s,
            max_flow_declination: m.max_flow_declination,
            phase_lag_deg: m.phase_lag_deg.filter(|x| x.is_finite()),
            cycles: m.n_cycles,
            f0_cycles: in_second.len(),
            null_reasons,
        });
        k += 1.0;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::TAU;

    #[test]
    fn when_a_flow_glides_over_two_and_a_half_seconds_expect_each_second_its_mean_track_f0() {
        // Half-wave rectified sine pulses (closed half the cycle) whose
        // frequency rises as f = 100 + 40t Hz over 2.5 s at 8 kHz. The
        // per-cycle F0 at a cycle's middle is f there to 1e-4 (f0_track's
        // test), and a second holds ∫f dt cycles, so the mean over its cycles
        // is the cycle-weighted mean ∫f² dt / ∫f dt (121.1, 160.8 and, over
        // 2..2.5 s, 190.2 Hz); 0.1% covers the track's 1e-4 and the cycle
        // that straddles each boundary.
        let fs = 8000.0;
        let n = (2.5 * fs) as usize;
        let flow: Vec<f64> = (0..n).map(|i| i as f64 / fs).map(|t| 500.0 * (TAU * (100.0 * t + 20.0 * t * t)).sin().max(0.0)).collect();
        let s = VoiceSignals { sample_rate_hz: fs, flow_cm3_s: &flow, area_cm2: None, edges_cm2: None };
        let track = crate::f0_track::f0_track(&flow, fs);
        let secs = per_second(&s, &track, 0.0, &VoiceConfig::default());
        assert_eq!(secs.iter().map(|m| (m.t_start_s, m.t_end_s)).collect::<Vec<_>>(), [(0.0, 1.0), (1.0, 2.0), (2.0, 2.5)]);
        let weighted = |a: f64, b: f64| {
            let (f1, f2) = (|t: f64| 100.0 * t + 20.0 * t * t, |t: f64| (100.0 + 40.0 * t).powi(3) / 120.0);
            (f2(b) - f2(a)) / (f1(b) - f1(a))
        };
        for (m, want) in secs.iter().zip([weighted(0.0, 1.0), weighted(1.0, 2.0), weighted(2.0, 2.5)]) {
            let f = m.f0_hz.unwrap();
            assert!((f / want - 1.0).abs() < 1e-3, "{}..{} s: {f} Hz, expected {want}", m.t_start_s, m.t_end_s);
            let mean: f64 = track.iter().filter(|p| p.0 >= m.t_start_s && p.0 < m.t_end_s).map(|p| p.1).sum::<f64>() / m.f0_cycles as f64;
            assert_eq!(f, mean);
        }
        // The pulses are closed half of each cycle: OQ near 0.5 in every second.
        for m in &secs {
            let oq = m.open_quotient.unwrap_or_else(|| panic!("{:?}", m.null_reasons));
            assert!((oq - 0.5).abs() < 0.06, "OQ {oq}");
        }
    }

    #[test]
    fn when_a_partial_second_has_too_few_cycles_or_no_voice_expect_it_left_out_or_null() {
        let fs = 8000.0;
        // 1.002 s: the last 2 ms hold no cycle, so one whole second only.
        let flow: Vec<f64> = (0..8016).map(|i| 500.0 * (TAU * 120.0 * i as f64 / fs).sin().max(0.0)).collect();
        let s = VoiceSignals { sample_rate_hz: fs, flow_cm3_s: &flow, area_cm2: None, edges_cm2: None };
        let secs = per_second(&s, &crate::f0_track::f0_track(&flow, fs), 0.0, &VoiceConfig::default());
        assert_eq!(secs.len(), 1);
        // Silence: the second is there, its F0 null with a reason.
        let quiet = vec![0.0; 8000];
        let s = VoiceSignals { sample_rate_hz: fs, flow_cm3_s: &quiet, area_cm2: None, edges_cm2: None };
        let secs = per_second(&s, &[], 0.0, &VoiceConfig::default());
        assert_eq!(secs.len(), 1);
        assert_eq!(secs[0].f0_hz, None);
        assert!(secs[0].null_reasons.contains_key("f0_hz") && secs[0].null_reasons.contains_key("open_quotient"), "{:?}", secs[0].null_reasons);
    }
}
