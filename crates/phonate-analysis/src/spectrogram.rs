//! Short-time spectra (wideband spectrograms) of a sampled signal.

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
///
/// Frame k is centred on t = k·hop, from t = 0 to the last sample: the signal
/// is taken as zero for half a window before its start and after its end, so
/// the picture covers the whole run (the first and last frames see half a window).
pub fn spectrogram(x: &[f64], sample_rate_hz: f64, window_s: f64, hop_s: f64, f_max_hz: f64) -> Spectrogram {
    let n_win = ((window_s * sample_rate_hz).round() as usize).max(8);
    let hop = ((hop_s * sample_rate_hz).round() as usize).max(1);
    let n_fft = crate::spectrum::next_pow2(4 * n_win);
    let df = sample_rate_hz / n_fft as f64;
    let n_bins = ((f_max_hz / df).floor() as usize + 1).min(n_fft / 2 + 1);
    let mut sg = Spectrogram { times_s: Vec::new(), freqs_hz: (0..n_bins).map(|k| k as f64 * df).collect(), db: Vec::new() };
    let half = n_win / 2;
    let mut frame = vec![0.0; n_win];
    let mut centre = 0;
    while centre < x.len() {
        for (j, v) in frame.iter_mut().enumerate() {
            let i = (centre + j) as isize - half as isize;
            *v = if i >= 0 && (i as usize) < x.len() { x[i as usize] } else { 0.0 };
        }
        let m = crate::spectrum::magnitude_db_hann(&frame, n_fft);
        sg.db.push(m[..n_bins].to_vec());
        sg.times_s.push(centre as f64 / sample_rate_hz);
        centre += hop;
    }
    sg
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    const FS: f64 = 44100.0;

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
    fn when_spectrogram_of_a_run_expect_frames_from_t_0_to_its_end() {
        let x: Vec<f64> = (0..4410).map(|i| (2.0 * PI * 1000.0 * i as f64 / FS).sin()).collect();
        let sg = spectrogram(&x, FS, 0.004, 0.001, 5000.0);
        assert_eq!(sg.times_s[0], 0.0);
        // 0.1 s at 1 ms hops (44.1 samples rounded to 44): frames at 0..=0.09995 s.
        assert_eq!(sg.times_s.len(), 4410usize.div_ceil(44));
        // The first frame holds half a window of the tone: its 1 kHz bin is
        // within a few dB of a full frame's (Hann weight of the half is 1/2: −6 dB).
        let k = (1000.0 / sg.freqs_hz[1]).round() as usize;
        assert!((sg.db[0][k] - sg.db[20][k] + 6.0).abs() < 1.5, "{} vs {}", sg.db[0][k], sg.db[20][k]);
    }
}
