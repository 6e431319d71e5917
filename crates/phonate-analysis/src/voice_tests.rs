//! Unit tests of the voice measures on synthetic pulses with known quotients.

use super::*;
use std::f64::consts::PI;

const RATES_HZ: [f64; 5] = [16000.0, 22050.0, 32000.0, 44100.0, 96000.0];

/// Rosenberg (1971) pulse, shape B (raised-cosine rise over Tp, quarter-cosine
/// fall over Tn), of open quotient `oq` = (Tp + Tn)/T and speed quotient `sq` = Tp/Tn.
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

fn pulses_at(fs: f64, f0: f64, oq: f64, sq: f64, dur: f64) -> Vec<f64> {
    // A phase offset so the pulses do not start on a sample.
    (0..(dur * fs) as usize).map(|i| 500.0 * rosenberg(i as f64 / fs + 0.37e-3, 1.0 / f0, oq, sq)).collect()
}

/// The quotients of a Rosenberg pulse measured at `level` of its peak:
/// the rise reaches it at Tp·acos(1 − 2·level)/π, the fall at Tp + Tn·2acos(level)/π.
fn rosenberg_at_level(oq: f64, sq: f64, level: f64) -> (f64, f64) {
    let tp = oq * sq / (1.0 + sq);
    let tn = oq / (1.0 + sq);
    let open = tp * (1.0 - 2.0 * level).acos() / PI;
    let close = tp + tn * 2.0 * level.acos() / PI;
    ((close - open), (tp - open) / (close - tp))
}

fn flow_only(x: &[f64], fs: f64) -> VoiceMeasures {
    measure(&VoiceSignals { sample_rate_hz: fs, flow_cm3_s: x, area_cm2: None, edges_cm2: None }, &VoiceConfig::default())
}

#[test]
fn when_sinusoid_137hz_expect_f0_within_0_01_percent() {
    // Interpolated crossings of a pure tone: error ~ (ωΔt)²/… ≪ 1e-4.
    let fs = 44100.0;
    let x: Vec<f64> = (0..13230).map(|i| (2.0 * PI * 137.3 * i as f64 / fs).sin()).collect();
    let f0 = f0_hz(&x, fs, 1e-3).unwrap();
    assert!((f0 / 137.3 - 1.0).abs() < 1e-4, "{f0}");
}

#[test]
fn when_decaying_or_flat_expect_no_f0_and_a_reason() {
    let fs = 44100.0;
    let decaying: Vec<f64> = (0..13230).map(|i| 100.0 * (-(i as f64) / 2000.0).exp() * (2.0 * PI * 150.0 * i as f64 / fs).sin().max(0.0)).collect();
    let m = flow_only(&decaying, fs);
    assert_eq!(m.f0_hz, None);
    assert!(m.null_reasons.iter().any(|(k, r)| *k == "f0_hz" && r.contains("decays")), "{:?}", m.null_reasons);
    let flat = vec![0.05; 5000];
    let m = flow_only(&flat, fs);
    assert_eq!((m.f0_hz, m.open_quotient, m.speed_quotient), (None, None, None));
    assert!(m.null_reasons.iter().any(|(k, r)| *k == "open_quotient" && r.contains("no oscillation")), "{:?}", m.null_reasons);
}

#[test]
fn when_rosenberg_pulses_at_16_to_96_khz_expect_their_open_and_speed_quotients() {
    for (oq, sq) in [(0.6, 2.0), (0.5, 3.0), (0.7, 1.0)] {
        let (expected_oq, expected_sq) = rosenberg_at_level(oq, sq, VoiceConfig::default().open_level);
        let mut first = None;
        for fs in RATES_HZ {
            let x = pulses_at(fs, 125.0, oq, sq, 0.3);
            let m = flow_only(&x, fs);
            let (moq, msq) = (m.open_quotient.unwrap(), m.speed_quotient.unwrap());
            eprintln!("OQ {oq} SQ {sq} at {fs} Hz: OQ {moq:.4} (exp {expected_oq:.4}), SQ {msq:.4} (exp {expected_sq:.4}), F0 {:.4}", m.f0_hz.unwrap());
            // Sub-sample crossings on the interpolated signal: F0 to 1e-4.
            assert!((m.f0_hz.unwrap() / 125.0 - 1.0).abs() < 1e-4);
            // The 2 kHz band limit rounds the closing corner (the fall ends with
            // a slope and a kink) over about 1/(2·2 kHz): the 10% crossing of the
            // fall comes ≈ 0.1 ms later, 11% of the shortest closing time here
            // (0.94 ms, SQ 3) and 1.3% of the period, plus a little at the onset.
            // This bias is the measure's definition (docs/voice-measures.md).
            assert!((moq / expected_oq - 1.0).abs() < 0.03, "OQ at {fs}: {moq} vs {expected_oq}");
            assert!((msq / expected_sq - 1.0).abs() < 0.12, "SQ at {fs}: {msq} vs {expected_sq}");
            // What depends on the rate is only where the samples fall: 0.5%.
            let (ref_oq, ref_sq) = *first.get_or_insert((moq, msq));
            assert!((moq / ref_oq - 1.0).abs() < 5e-3 && (msq / ref_sq - 1.0).abs() < 5e-3, "{fs}: {moq} {msq} vs {ref_oq} {ref_sq}");
        }
    }
}

#[test]
fn when_rosenberg_pulses_expect_peak_minimum_and_max_flow_declination() {
    let (oq, sq, f0) = (0.6, 2.0, 125.0);
    let tn = oq / (1.0 + sq) / f0;
    // Steepest fall of A·cos(π t/(2Tn)): A·π/(2Tn), at the end of the fall.
    let expected = 500.0 * PI / (2.0 * tn);
    let mut first = None;
    for fs in RATES_HZ {
        let m = flow_only(&pulses_at(fs, f0, oq, sq, 0.3), fs);
        let mfdr = m.max_flow_declination.unwrap();
        eprintln!("{fs}: MFDR {mfdr:.4e} vs {expected:.4e}, peak {:?}, min {:?}", m.peak_flow_cm3_s, m.min_flow_cm3_s);
        // The slope jumps to zero at closure; the band-limited slope overshoots
        // that jump (the filter's step response), measured +6.6% at every rate;
        // 8% bounds it. The measure is the band-limited one, so across rates it
        // agrees to 0.5%.
        assert!(mfdr > expected && mfdr / expected - 1.0 < 0.08, "{fs}: {mfdr} vs {expected}");
        let reference = *first.get_or_insert(mfdr);
        assert!((mfdr / reference - 1.0).abs() < 5e-3, "{fs}: {mfdr} vs {reference}");
        // The peak is smooth (band-limited exactly): within 0.5%.
        assert!((m.peak_flow_cm3_s.unwrap() / 500.0 - 1.0).abs() < 5e-3);
        // The closed phase is exactly 0; the band limit rings around it by < 2% of the peak.
        assert!(m.min_flow_cm3_s.unwrap().abs() < 10.0, "{:?}", m.min_flow_cm3_s);
    }
}

#[test]
fn when_the_flow_never_closes_expect_null_quotients_with_a_reason() {
    let fs = 44100.0;
    // A pulse on a DC leak of 40% of the peak: no closed phase.
    let x: Vec<f64> = pulses_at(fs, 125.0, 0.6, 2.0, 0.3).iter().map(|v| 200.0 + v).collect();
    let m = flow_only(&x, fs);
    assert!(m.f0_hz.is_some());
    assert_eq!((m.open_quotient, m.speed_quotient), (None, None));
    let reason = &m.null_reasons.iter().find(|(k, _)| *k == "open_quotient").unwrap().1;
    assert!(reason.contains("never closes"), "{reason}");
    // The flow measures stay defined: the minimum flow is the leak.
    assert!((m.min_flow_cm3_s.unwrap() / 200.0 - 1.0).abs() < 0.03, "{:?}", m.min_flow_cm3_s);
}

#[test]
fn when_upper_edge_lags_lower_by_55_degrees_expect_55_at_every_rate() {
    for fs in RATES_HZ {
        let f0 = 150.0;
        let n = (0.3 * fs) as usize;
        let edge = |lag: f64| (0..n).map(|i| 0.2 * (2.0 * PI * f0 * i as f64 / fs - lag.to_radians()).sin().max(0.0)).collect::<Vec<f64>>();
        let (lower, upper) = (edge(0.0), edge(55.0));
        let area: Vec<f64> = lower.iter().zip(&upper).map(|(a, b)| a.min(*b)).collect();
        let flow: Vec<f64> = area.iter().map(|a| 2000.0 * a).collect();
        let s = VoiceSignals { sample_rate_hz: fs, flow_cm3_s: &flow, area_cm2: Some(&area), edges_cm2: Some((&lower, &upper)) };
        let m = measure(&s, &VoiceConfig::default());
        let lag = m.phase_lag_deg.unwrap();
        // Interpolated crossings of two identical shapes: the delay is exact to
        // the band limit's symmetric effect on both, far below 0.2°.
        assert!((lag - 55.0).abs() < 0.2, "{fs}: {lag}");
        assert!((m.f0_hz.unwrap() / f0 - 1.0).abs() < 1e-4);
    }
}

#[test]
fn when_the_flow_reverses_just_after_opening_expect_the_closed_phase_as_baseline() {
    // A Rosenberg pulse (OQ 0.6, SQ 2) whose first 15% of the rise carries a
    // reversed flow of −60 cm³/s (a half sine), over an area that is open for
    // the same 60% of the cycle: the closed phase's flow is 0, so the open
    // level is 10% of the peak above 0 and the quotients are the plain pulse's
    // (the dip ends where the pulse is at 5% of its peak, before the 10% level).
    // Taking the dip as the baseline put the level below the closed phase's 0
    // and read OQ ≈ 0.97 (body_cover at act 0.1, ata 0.1: issue 21).
    let (fs, f0, oq, sq) = (44100.0, 125.0, 0.6, 2.0);
    let period = 1.0 / f0;
    let tp = oq * period * sq / (1.0 + sq);
    let t = |i: usize| i as f64 / fs + 0.37e-3;
    let dip = |t: f64| {
        let tau = t.rem_euclid(period);
        if tau < 0.15 * tp {
            60.0 * (PI * tau / (0.15 * tp)).sin()
        } else {
            0.0
        }
    };
    let n = (0.3 * fs) as usize;
    let flow: Vec<f64> = (0..n).map(|i| 500.0 * rosenberg(t(i), period, oq, sq) - dip(t(i))).collect();
    let area: Vec<f64> = (0..n).map(|i| 0.2 * rosenberg(t(i), period, oq, sq)).collect();
    let m = measure(&VoiceSignals { sample_rate_hz: fs, flow_cm3_s: &flow, area_cm2: Some(&area), edges_cm2: None }, &VoiceConfig::default());
    let (expected_oq, expected_sq) = rosenberg_at_level(oq, sq, VoiceConfig::default().open_level);
    eprintln!("OQ {:?} (exp {expected_oq:.4}), SQ {:?} (exp {expected_sq:.4}), min {:?}", m.open_quotient, m.speed_quotient, m.min_flow_cm3_s);
    // The tolerances of the plain Rosenberg test (the band limit's rounding of
    // the closing corner: OQ 3%, SQ 12%).
    assert!((m.open_quotient.unwrap() / expected_oq - 1.0).abs() < 0.03, "{m:?}");
    assert!((m.speed_quotient.unwrap() / expected_sq - 1.0).abs() < 0.12, "{m:?}");
    // The minimum flow is the closed phase's 0 (ringing < 2% of the peak), not the dip's −60.
    assert!(m.min_flow_cm3_s.unwrap().abs() < 10.0, "{m:?}");
}
