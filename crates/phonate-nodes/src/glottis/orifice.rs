//! The glottal orifice of Ishizaka & Flanagan (1972), eqs. (5)–(10), as in
//! Childers Fig. A10.24 (REFERENCE §2.4): the pressure drop from the trachea to
//! the tract inlet for a volume velocity U through two constrictions of areas A1
//! (lower, entry) and A2 (upper, exit):
//!
//! ```text
//! P_s − P_1 = (ρ/2)·U|U|·[0.37/A1² + (1 − 2(A2/A_t)(1 − A2/A_t))/A2²]   (Rc + R12 + Re)
//!           + 12μ·lg²·(d1/A1³ + d2/A2³)·U                                  (Rv1 + Rv2)
//!           + ρ·(d1/A1 + d2/A2)·dU/dt                                      (Lg1 + Lg2)
//! ```
//!
//! 1.37 = 1 + 0.37 (van den Berg's vena-contracta loss at the entry), the last
//! kinetic term is the pressure recovery into the tract of inlet area A_t. The
//! entry inertance L_c is neglected, as IF72 do (p.1242).
//!
//! Areas enter through a smooth positive part A⁺ = ½(A + sqrt(A² + ε²)) with
//! ε = [`AREA_EPSILON_CM2`]: the flow law needs A > 0, while the mass models
//! allow negative areas during collision (IF72 p.1251). At closure A⁺ ≈ ε/2 and
//! the viscous term (∝ 1/A³) drives U to ~1e-12 cm³/s, so the glottis closes
//! without a switch that Newton would have to cross.

/// Smoothing width of the positive part of an area, cm² (1e-6 cm² = 0.1 mm²·1e-2;
/// far below any open glottis, whose areas are 0.01–0.3 cm²).
pub const AREA_EPSILON_CM2: f64 = 1e-6;

/// Smooth positive part of an area and its derivative dA⁺/dA.
pub fn positive_area(a: f64) -> (f64, f64) {
    let e2 = AREA_EPSILON_CM2 * AREA_EPSILON_CM2;
    let r = (a * a + e2).sqrt();
    if a >= 0.0 {
        (0.5 * (a + r), 0.5 * (1.0 + a / r))
    } else {
        // Same values without the cancellation of a + r for a < 0.
        (0.5 * e2 / (r - a), 0.5 * e2 / ((r - a) * r))
    }
}

/// Fixed geometry and air constants of an orifice.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OrificeGeometry {
    /// Effective length of the glottis l_g, cm.
    pub length_cm: f64,
    /// Thickness of the lower (entry) part d1, cm.
    pub d1_cm: f64,
    /// Thickness of the upper (exit) part d2, cm.
    pub d2_cm: f64,
    /// Tract inlet area A_t for the pressure recovery, cm².
    pub tract_area_cm2: f64,
    pub rho_g_cm3: f64,
    pub mu_poise: f64,
}

/// The orifice terms at one (U, A1, A2), with their partial derivatives.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct OrificeTerms {
    /// Resistive pressure drop (kinetic + viscous), dyn/cm².
    pub dp: f64,
    pub ddp_du: f64,
    pub ddp_da1: f64,
    pub ddp_da2: f64,
    /// Total inertance L_g1 + L_g2, g/cm⁴.
    pub inertance: f64,
    pub dl_da1: f64,
    pub dl_da2: f64,
    /// Individual elements of Fig. A10.24 at this flow (for probes and tests).
    pub r_c: f64,
    pub r_v1: f64,
    pub r_12: f64,
    pub r_v2: f64,
    pub r_e: f64,
    pub l_g1: f64,
    pub l_g2: f64,
}

/// The parts of the orifice law that depend on the areas alone: with areas
/// fixed before the step (predicted, see two_mass "Explicit decision") they are constant over a step's Newton
/// iterations, so a glottis computes them once per step.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct OrificeAreas {
    /// The areas these values are for (before the positive part), cm².
    pub a1: f64,
    pub a2: f64,
    /// A⁺ and dA⁺/dA of each.
    pub p1: f64,
    pub dp1: f64,
    pub p2: f64,
    pub dp2: f64,
    /// A2⁺/A_t.
    pub n: f64,
    /// Kinetic coefficient k (dp_kin = k·U|U|) and its derivatives by A⁺.
    pub k: f64,
    pub dk_dp1: f64,
    pub dk_dp2: f64,
    /// Viscous resistances R_v1, R_v2 and inertances L_g1, L_g2.
    pub rv1: f64,
    pub rv2: f64,
    pub l1: f64,
    pub l2: f64,
}

/// The area-dependent parts at (A1, A2); the areas may be ≤ 0 (they pass
/// through [`positive_area`]).
pub fn orifice_areas(g: &OrificeGeometry, a1: f64, a2: f64) -> OrificeAreas {
    let (p1, dp1) = positive_area(a1);
    let (p2, dp2) = positive_area(a2);
    let rho = g.rho_g_cm3;
    let at = g.tract_area_cm2;
    let n = p2 / at;
    // Kinetic coefficient k(A1, A2) with dp_kin = k·U|U|.
    let k = 0.5 * rho * (0.37 / (p1 * p1) + (1.0 - 2.0 * n * (1.0 - n)) / (p2 * p2));
    let dk_dp1 = 0.5 * rho * (-0.74 / (p1 * p1 * p1));
    // d/dA2 of (1 − 2n + 2n²)/A2² with n = A2/At: (−2/At + 4A2/At²)/A2² − 2(1 − 2n + 2n²)/A2³.
    let dk_dp2 = 0.5 * rho * ((-2.0 / at + 4.0 * p2 / (at * at)) / (p2 * p2) - 2.0 * (1.0 - 2.0 * n + 2.0 * n * n) / (p2 * p2 * p2));
    let lg2 = g.length_cm * g.length_cm;
    let rv1 = 12.0 * g.mu_poise * lg2 * g.d1_cm / (p1 * p1 * p1);
    let rv2 = 12.0 * g.mu_poise * lg2 * g.d2_cm / (p2 * p2 * p2);
    let l1 = rho * g.d1_cm / p1;
    let l2 = rho * g.d2_cm / p2;
    OrificeAreas { a1, a2, p1, dp1, p2, dp2, n, k, dk_dp1, dk_dp2, rv1, rv2, l1, l2 }
}

/// Evaluates the orifice law; `a1`, `a2` may be ≤ 0 (they pass through [`positive_area`]).
pub fn orifice_terms(g: &OrificeGeometry, u: f64, a1: f64, a2: f64) -> OrificeTerms {
    orifice_terms_for(g, &orifice_areas(g, a1, a2), u)
}

/// The orifice law at flow `u` from its area-dependent parts.
pub fn orifice_terms_for(g: &OrificeGeometry, ar: &OrificeAreas, u: f64) -> OrificeTerms {
    let OrificeAreas { p1, dp1, p2, dp2, n, k, dk_dp1, dk_dp2, rv1, rv2, l1, l2, .. } = *ar;
    let rho = g.rho_g_cm3;
    let at = g.tract_area_cm2;
    let uu = u * u.abs();
    let dp = k * uu + (rv1 + rv2) * u;
    let ddp_du = 2.0 * k * u.abs() + rv1 + rv2;
    let ddp_da1 = (dk_dp1 * uu - 3.0 * rv1 / p1 * u) * dp1;
    let ddp_da2 = (dk_dp2 * uu - 3.0 * rv2 / p2 * u) * dp2;
    let au = u.abs();
    OrificeTerms {
        dp,
        ddp_du,
        ddp_da1,
        ddp_da2,
        inertance: l1 + l2,
        dl_da1: -l1 / p1 * dp1,
        dl_da2: -l2 / p2 * dp2,
        r_c: 1.37 * 0.5 * rho * au / (p1 * p1),
        r_v1: rv1,
        r_12: 0.5 * rho * (1.0 / (p2 * p2) - 1.0 / (p1 * p1)) * au,
        r_v2: rv2,
        r_e: -0.5 * rho * (2.0 / (p2 * at)) * (1.0 - n) * au,
        l_g1: l1,
        l_g2: l2,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn geometry() -> OrificeGeometry {
        OrificeGeometry { length_cm: 1.4, d1_cm: 0.25, d2_cm: 0.05, tract_area_cm2: 5.0, rho_g_cm3: 1.14e-3, mu_poise: 1.86e-4 }
    }

    #[test]
    fn when_if72_typical_values_expect_reference_worked_elements() {
        // REFERENCE §2.13 worked values (A1 = A2 = 0.05 cm², U = 300 cm³/s); the
        // smoothing ε changes areas by ε²/(4A) ~ 5e-12 relative, far below 1e-5.
        let t = orifice_terms(&geometry(), 300.0, 0.05, 0.05);
        let close = |a: f64, b: f64| (a / b - 1.0).abs() < 1e-5;
        assert!(close(t.r_v1, 8.74944), "{}", t.r_v1);
        assert!(close(t.r_v2, 1.74989), "{}", t.r_v2);
        assert!(close(t.l_g1, 5.70e-3) && close(t.l_g2, 1.14e-3));
        assert!(close(t.r_c, 93.708), "{}", t.r_c);
        assert!(t.r_12.abs() < 1e-9);
        assert!(close(t.r_e, -1.35432), "{}", t.r_e);
        // The total equals the sum of the Fig. A10.24 elements times U.
        let sum = (t.r_c + t.r_v1 + t.r_12 + t.r_v2 + t.r_e) * 300.0;
        assert!((t.dp / sum - 1.0).abs() < 1e-12);
    }

    #[test]
    fn when_differentiating_expect_central_differences() {
        let g = geometry();
        for &(u, a1, a2) in &[(250.0, 0.08, 0.03), (-40.0, 0.02, 0.11), (10.0, 0.004, 0.05)] {
            let t = orifice_terms(&g, u, a1, a2);
            let h = 1e-6;
            let fd = |f: &dyn Fn(f64) -> f64, x: f64, s: f64| (f(x + s) - f(x - s)) / (2.0 * s);
            let du = fd(&|x| orifice_terms(&g, x, a1, a2).dp, u, h * u.abs().max(1.0));
            let da1 = fd(&|x| orifice_terms(&g, u, x, a2).dp, a1, 1e-6 * a1.abs());
            let da2 = fd(&|x| orifice_terms(&g, u, a1, x).dp, a2, 1e-6 * a2.abs());
            let dl1 = fd(&|x| orifice_terms(&g, u, x, a2).inertance, a1, 1e-6 * a1.abs());
            // Central differences of smooth functions: relative error ~1e-6 here.
            for (an, num) in [(t.ddp_du, du), (t.ddp_da1, da1), (t.ddp_da2, da2), (t.dl_da1, dl1)] {
                assert!((an - num).abs() <= 1e-5 * num.abs().max(1e-6), "case ({u}, {a1}, {a2}): analytic {an} vs numeric {num}");
            }
        }
    }
}

#[cfg(test)]
mod closure_tests {
    use super::*;

    #[test]
    fn when_area_negative_expect_positive_part_tiny_and_flow_blocked() {
        // A⁺(−0.01) = ε²/(4·0.01) to first order = 2.5e-11 cm².
        let (p, _) = positive_area(-0.01);
        assert!((p / 2.5e-11 - 1.0).abs() < 1e-6, "{p}");
        let g = OrificeGeometry { length_cm: 1.4, d1_cm: 0.25, d2_cm: 0.05, tract_area_cm2: 5.0, rho_g_cm3: 1.14e-3, mu_poise: 1.86e-4 };
        // With one edge closed, 8 cm H2O drives less than 1e-12 cm³/s through the viscous term.
        let t = orifice_terms(&g, 1.0, -0.01, 0.05);
        assert!(7845.3 / t.ddp_du < 1e-12);
    }
}
