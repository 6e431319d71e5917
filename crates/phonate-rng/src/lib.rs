//! The one seeded random generator of the workspace: splitmix64 (Steele, Lea &
//! Flood 2014) expands a seed, xoshiro256** (Blackman & Vigna 2018) draws.
//!
//! Our own 40 lines rather than `rand`: the streams stay identical bit for bit
//! across platforms and dependency upgrades (rand's `StdRng` promises no such
//! stability), which the fit's restarts, the testkit's probes and the solver's
//! kernel check rely on. Every crate that draws uses this one, so a seed means
//! the same thing everywhere.

use std::f64::consts::PI;

/// splitmix64: one step of the seed expander (also a fine generator by itself).
pub fn splitmix64(state: &mut u64) -> u64 {
    *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// An independent stream `index` under a master `seed` (restarts, lanes, nodes):
/// the index is mixed by an odd constant, then expanded by splitmix64.
pub fn stream_seed(seed: u64, index: u64) -> u64 {
    let mut st = seed ^ index.wrapping_mul(0xD1B5_4A32_D192_ED03);
    splitmix64(&mut st)
}

/// xoshiro256**, seeded by splitmix64.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Xoshiro256 {
    s: [u64; 4],
}

impl Xoshiro256 {
    pub fn seed_from_u64(seed: u64) -> Self {
        let mut st = seed;
        Xoshiro256 { s: [splitmix64(&mut st), splitmix64(&mut st), splitmix64(&mut st), splitmix64(&mut st)] }
    }

    pub fn next_u64(&mut self) -> u64 {
        let result = self.s[1].wrapping_mul(5).rotate_left(7).wrapping_mul(9);
        let t = self.s[1] << 17;
        self.s[2] ^= self.s[0];
        self.s[3] ^= self.s[1];
        self.s[1] ^= self.s[2];
        self.s[0] ^= self.s[3];
        self.s[2] ^= t;
        self.s[3] = self.s[3].rotate_left(45);
        result
    }

    /// Uniform in [0, 1) with 53 random bits.
    pub fn next_f64(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// Uniform in [−1, 1).
    pub fn symmetric(&mut self) -> f64 {
        2.0 * self.next_f64() - 1.0
    }

    /// Standard normal (Box–Muller; one value per call, so the stream position is simple).
    pub fn normal(&mut self) -> f64 {
        let u1 = 1.0 - self.next_f64(); // (0, 1]
        let u2 = self.next_f64();
        (-2.0 * u1.ln()).sqrt() * (2.0 * PI * u2).cos()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn when_splitmix_from_zero_expect_reference_stream() {
        // First outputs of splitmix64 from state 0 (Vigna's reference
        // implementation, also the test vector of the rand_xoshiro crate).
        let mut s = 0u64;
        assert_eq!(splitmix64(&mut s), 0xE220_A839_7B1D_CDAF);
        assert_eq!(splitmix64(&mut s), 0x6E78_9E6A_A1B9_65F4);
        assert_eq!(splitmix64(&mut s), 0x06C4_5D18_8009_454F);
    }

    #[test]
    fn when_xoshiro_from_known_state_expect_reference_outputs() {
        // xoshiro256** from state [1, 2, 3, 4]: the first outputs of the
        // reference C implementation (rand_xoshiro's test vector).
        let mut r = Xoshiro256 { s: [1, 2, 3, 4] };
        let expected = [11520u64, 0, 1509978240, 1215971899390074240];
        for e in expected {
            assert_eq!(r.next_u64(), e);
        }
    }

    #[test]
    fn when_drawing_uniform_and_normal_expect_their_moments() {
        // Means within 4σ of the population's: σ = 1/√(12n) for U[0,1), 1/√n for N(0,1);
        // the normal's variance within 4·√(2/n).
        let mut r = Xoshiro256::seed_from_u64(7);
        let n = 100_000;
        let mean = (0..n).map(|_| r.next_f64()).sum::<f64>() / n as f64;
        assert!((mean - 0.5).abs() < 4.0 / (12.0 * n as f64).sqrt(), "{mean}");
        let z: Vec<f64> = (0..n).map(|_| r.normal()).collect();
        let m = z.iter().sum::<f64>() / n as f64;
        let v = z.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / n as f64;
        assert!(m.abs() < 4.0 / (n as f64).sqrt(), "{m}");
        assert!((v - 1.0).abs() < 4.0 * (2.0 / n as f64).sqrt(), "{v}");
    }

    #[test]
    fn when_streams_differ_by_index_expect_different_draws() {
        let a = Xoshiro256::seed_from_u64(stream_seed(42, 0)).next_u64();
        let b = Xoshiro256::seed_from_u64(stream_seed(42, 1)).next_u64();
        assert_ne!(a, b);
    }
}
