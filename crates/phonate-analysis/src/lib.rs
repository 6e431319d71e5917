//! phonate-analysis: measures on simulated signals and responses: resonance
//! picking with −3 dB bandwidths, spectra, and (for voiced runs) F0 and
//! glottal-flow quotients.

pub mod resonance;
pub mod spectrum;
pub mod voice;

pub use resonance::{resonances, Resonance};
