//! FFT plans kept per thread. Planning a length (its twiddles, by sin and
//! cos) cost more than the transforms themselves in a sweep's voice
//! measures, which band-limit signals of the same few lengths run after run
//! (callgrind on `phonate sweep` of two_mass_a: a quarter of all
//! instructions). A plan for a length is the one a fresh planner makes, so
//! every transform is as before, to the bit.

use std::cell::RefCell;
use std::sync::Arc;

use rustfft::{Fft, FftDirection, FftPlanner};

/// Plans kept before the cache starts again, so a long session that
/// analyses many lengths holds at most this many.
const MAX_PLANS: usize = 64;

type Plans = Vec<(usize, FftDirection, Arc<dyn Fft<f64>>)>;

thread_local! {
    static PLANS: RefCell<Plans> = const { RefCell::new(Vec::new()) };
}

/// The FFT of length `len` in `direction`, planned once per thread.
pub fn plan(len: usize, direction: FftDirection) -> Arc<dyn Fft<f64>> {
    PLANS.with(|plans| {
        let mut plans = plans.borrow_mut();
        if let Some((_, _, fft)) = plans.iter().find(|(l, d, _)| *l == len && *d == direction) {
            return Arc::clone(fft);
        }
        if plans.len() >= MAX_PLANS {
            plans.clear();
        }
        let fft = FftPlanner::new().plan_fft(len, direction);
        plans.push((len, direction, Arc::clone(&fft)));
        fft
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use rustfft::num_complex::Complex64;

    #[test]
    fn when_a_plan_is_reused_expect_the_transform_of_a_fresh_planner_to_the_bit() {
        // An impulse response of a damped cosine: a signal with every bin nonzero.
        for len in [882, 1000, 1024, 1764] {
            let x: Vec<Complex64> = (0..len).map(|i| Complex64::new((-(i as f64) / 90.0).exp() * (0.3 * i as f64).cos(), 0.0)).collect();
            for direction in [FftDirection::Forward, FftDirection::Inverse] {
                let mut fresh = x.clone();
                FftPlanner::new().plan_fft(len, direction).process(&mut fresh);
                for _ in 0..2 {
                    let mut cached = x.clone();
                    plan(len, direction).process(&mut cached);
                    assert!(cached.iter().zip(&fresh).all(|(a, b)| a.re.to_bits() == b.re.to_bits() && a.im.to_bits() == b.im.to_bits()), "{len} {direction:?}");
                }
            }
        }
        // Distinct plans beyond the bound start the cache again.
        for len in 1..=(MAX_PLANS + 3) {
            plan(len, FftDirection::Forward);
        }
        PLANS.with(|p| assert!(p.borrow().len() <= MAX_PLANS));
    }
}
