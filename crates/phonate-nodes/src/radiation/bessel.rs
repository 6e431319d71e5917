//! The Bessel function J1, Y1 and the Struve function H1 of real argument, for
//! the exact radiation impedance of a baffled piston (Rayleigh).
//!
//! Two independent evaluations, switched at x = 20:
//! - below, the ascending power series, Abramowitz & Stegun (1964) 9.1.10 for J1
//!   and 12.1.3 for H1. Their largest term at x = 20 is ≈ 8·10⁶, so rounding
//!   costs ≈ 7 of the 16 digits: absolute accuracy ≈ 1e-9 at the switch and
//!   better than 1e-13 for x < 8 (2ka < 8 covers A ≤ 20 cm² up to 9 kHz).
//! - above, Hankel's asymptotic expansions, A&S 9.2.5–9.2.10 for J1 and Y1 and
//!   12.1.31 for H1 − Y1, summed until the terms stop decreasing; the smallest
//!   term of the H1 − Y1 series at x = 20 is ≈ 1e-9 (it falls like
//!   ((x/2)!)²(2/x)^x), the Bessel ones ≈ e^{−2x}.
//!
//! The two branches agree to ≈ 1e-9 at the switch (tested), and the series
//! agrees with Bessel's integral J1(x) = (1/π)∫₀^π cos(τ − x sin τ) dτ (tested by
//! the exponentially convergent trapezoidal rule). No code was taken from any
//! library.

use std::f64::consts::PI;

/// Argument above which the asymptotic expansions are used.
const SWITCH: f64 = 20.0;

/// Bessel function of the first kind of order 1.
pub fn bessel_j1(x: f64) -> f64 {
    if x < 0.0 {
        return -bessel_j1(-x);
    }
    if x < SWITCH {
        // J1(x) = Σ (−1)^k (x/2)^{2k+1} / (k!(k+1)!).
        let h = 0.5 * x;
        let h2 = h * h;
        let mut term = h;
        let mut sum = term;
        for k in 0..200 {
            let kf = k as f64;
            term *= -h2 / ((kf + 1.0) * (kf + 2.0));
            sum += term;
            if term.abs() < 1e-17 * sum.abs().max(1e-300) && kf > h {
                break;
            }
        }
        sum
    } else {
        let (p, q) = hankel_pq(x);
        let chi = x - 0.75 * PI;
        (2.0 / (PI * x)).sqrt() * (p * chi.cos() - q * chi.sin())
    }
}

/// Bessel function of the second kind of order 1, for x ≥ 20 only (asymptotic);
/// used for the Struve function. Returns NaN below the switch.
fn bessel_y1_asymptotic(x: f64) -> f64 {
    if x < SWITCH {
        return f64::NAN;
    }
    let (p, q) = hankel_pq(x);
    let chi = x - 0.75 * PI;
    (2.0 / (PI * x)).sqrt() * (p * chi.sin() + q * chi.cos())
}

/// Hankel's P(1, x) and Q(1, x) (A&S 9.2.9, 9.2.10) with μ = 4ν² = 4.
fn hankel_pq(x: f64) -> (f64, f64) {
    let mu = 4.0;
    let (mut p, mut q) = (1.0, 0.0);
    let mut a = 1.0; // a_k = Π_{j≤k} (μ − (2j−1)²) / (k! (8x)^k)
    let mut last = f64::INFINITY;
    for k in 1..100 {
        let kf = k as f64;
        let odd = 2.0 * kf - 1.0;
        a *= (mu - odd * odd) / (kf * 8.0 * x);
        if a.abs() >= last {
            break; // the asymptotic series starts to diverge
        }
        last = a.abs();
        // Signs: Q = a1 − a3 + a5 …, P = 1 − a2 + a4 …
        match k % 4 {
            1 => q += a,
            2 => p -= a,
            3 => q -= a,
            _ => p += a,
        }
        if a.abs() < 1e-17 {
            break;
        }
    }
    (p, q)
}

/// Struve function of order 1.
pub fn struve_h1(x: f64) -> f64 {
    if x < 0.0 {
        // H1 is even: (x/2)² times a series in x².
        return struve_h1(-x);
    }
    if x < SWITCH {
        // H1(x) = (x/2)² Σ (−1)^k (x/2)^{2k} / (Γ(k+3/2) Γ(k+5/2)); Γ(3/2)Γ(5/2) = 3π/8.
        let h = 0.5 * x;
        let h2 = h * h;
        let mut term = h2 / (3.0 * PI / 8.0);
        let mut sum = term;
        for k in 0..200 {
            let kf = k as f64;
            term *= -h2 / ((kf + 1.5) * (kf + 2.5));
            sum += term;
            if term.abs() < 1e-17 * sum.abs().max(1e-300) && kf > h {
                break;
            }
        }
        sum
    } else {
        // H1 − Y1 ≈ (1/π) Σ Γ(k+½)/Γ(3/2−k) (x/2)^{−2k}; term ratio (k+½)(½−k)(2/x)².
        let mut term = 2.0 / PI;
        let mut sum = term;
        let mut last = term.abs();
        let r = (2.0 / x) * (2.0 / x);
        for k in 0..100 {
            let kf = k as f64;
            let next = term * (kf + 0.5) * (0.5 - kf) * r;
            if next.abs() >= last {
                break;
            }
            term = next;
            last = term.abs();
            sum += term;
            if term.abs() < 1e-17 {
                break;
            }
        }
        bessel_y1_asymptotic(x) + sum
    }
}

/// The baffled-piston resistance function R1(x) = 1 − 2J1(x)/x, x = 2ka, summed
/// directly below the switch so that small x keeps full relative accuracy
/// (R1 ≈ x²/8).
pub fn piston_resistance_function(x: f64) -> f64 {
    let x = x.abs();
    if x < SWITCH {
        // 2J1(x)/x = Σ (−1)^k (x/2)^{2k}/(k!(k+1)!), so R1 = Σ_{k≥1} (−1)^{k+1} (x/2)^{2k}/(k!(k+1)!).
        let h2 = 0.25 * x * x;
        let mut term = h2 / 2.0;
        let mut sum = term;
        for k in 1..200 {
            let kf = k as f64;
            term *= -h2 / ((kf + 1.0) * (kf + 2.0));
            sum += term;
            if term.abs() < 1e-17 * sum.abs().max(1e-300) && kf > 0.5 * x {
                break;
            }
        }
        sum
    } else {
        1.0 - 2.0 * bessel_j1(x) / x
    }
}

/// The baffled-piston reactance function X1(x) = 2H1(x)/x, x = 2ka (≈ 4x/(3π) at small x).
pub fn piston_reactance_function(x: f64) -> f64 {
    let x = x.abs();
    if x == 0.0 {
        return 0.0;
    }
    2.0 * struve_h1(x) / x
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Bessel's integral by the trapezoidal rule, exact to rounding for n ≫ x
    /// (the integrand is periodic and entire, so the error falls like J_{2n}(x)).
    fn j1_integral(x: f64) -> f64 {
        let n = 256;
        let h = PI / n as f64;
        let mut s = 0.0;
        for i in 0..=n {
            let t = i as f64 * h;
            let w = if i == 0 || i == n { 0.5 } else { 1.0 };
            s += w * (t - x * t.sin()).cos();
        }
        s * h / PI
    }

    #[test]
    fn when_j1_by_series_and_asymptotics_expect_bessel_integral() {
        for i in 0..=400 {
            let x = i as f64 * 0.1;
            // 1e-10 below x = 8 (series rounding ≈ 1e-14); 5e-9 up to the switch
            // at 20, where the series' largest term is ≈ 8e6; e^{−2x} remainder above.
            let tol = if x < 8.0 { 1e-10 } else { 5e-9 };
            assert!((bessel_j1(x) - j1_integral(x)).abs() < tol, "x = {x}: {} vs {}", bessel_j1(x), j1_integral(x));
        }
        // Tabulated values (A&S Table 9.1): J1(1) = 0.4400505857, J1(10) = 0.0434727462.
        assert!((bessel_j1(1.0) - 0.440_050_585_744_933_5).abs() < 1e-14);
        assert!((bessel_j1(10.0) - 0.043_472_746_168_861_44).abs() < 1e-12);
    }

    #[test]
    fn when_struve_h1_either_side_of_the_switch_expect_continuity_and_table() {
        // The series and the asymptotic branch are independent; they agree at the switch.
        let x = SWITCH;
        let h2 = 0.25 * x * x;
        let mut term = h2 / (3.0 * PI / 8.0);
        let mut series = term;
        for k in 0..200 {
            let kf = k as f64;
            term *= -h2 / ((kf + 1.5) * (kf + 2.5));
            series += term;
        }
        // 5e-9: ≈ 8e6·1e-16 rounding of the series plus the ≈ 1e-9 asymptotic remainder.
        assert!((series - struve_h1(x)).abs() < 5e-9, "{series} vs {}", struve_h1(x));
        // Small-argument limit H1(x) → 2x²/(3π) (A&S 12.1.3, first term).
        let x = 1e-3;
        assert!((struve_h1(x) / (2.0 * x * x / (3.0 * PI)) - 1.0).abs() < 1e-6);
        // Large-argument limit H1(x) → 2/π (A&S 12.1.31) with Y1 → 0 on average.
        assert!((struve_h1(1000.0) - 2.0 / PI).abs() < 0.03);
    }
}
