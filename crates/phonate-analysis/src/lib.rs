//! phonate-analysis: measures on simulated signals and responses: resonance
//! picking with −3 dB bandwidths, spectra and spectrograms, band-limited
//! interpolation, and (for voiced runs) F0, glottal-flow quotients and the
//! phase lag, and jitter and shimmer by Praat's definitions (docs/voice-measures.md).

pub mod bandlimit;
pub mod f0_track;
pub mod fft_plans;
pub mod hnr;
pub mod per_second;
pub mod perturbation;
pub mod resonance;
pub mod spectrogram;
pub mod spectrum;
pub mod voice;

pub use resonance::{resonances, Resonance};
