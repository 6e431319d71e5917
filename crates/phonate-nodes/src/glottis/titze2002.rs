//! Driving forces on the cover masses and the glottal flow of Titze (2002),
//! *JASA* 111(1):367–376, appendix eqs. (A5)–(A44), as LeTalker 1.22
//! (`calc_pressures.m`, `calcflow.m`) and pyLeTalker 0.1.0
//! (`LeTalkerVocalFolds.Runner.calc_forces`, `.calc_flow`) code them
//! (REFERENCE_NEXT §3.3, REFERENCE §4.1). The `body_cover` node uses them when
//! `driving_pressures` or `flow_law` is `Titze2002`.
//!
//! # Forces
//!
//! With ξ1, ξ2 the lower and upper half widths (rest plus displacement), T the
//! thickness, z_n the nodal point (height of the lower mass), L the length:
//!
//! ```text
//! ξ_n = (1 − z_n/T) ξ1 + (z_n/T) ξ2,   tanθ = (ξ1 − ξ2)/T
//! z_d = clamp(−0.2 ξ1/tanθ, 0, T)  (A28),   z_c = clamp(z_n + ξ_n/tanθ, 0, T)  (A44)
//! a1 = max(δ, 2Lξ1)  (A5),  a2 = max(δ, 2Lξ2)  (A6),  a_n = max(δ, 2Lξ_n)  (A27),  a_d = min(a2, 1.2 a1)  (A26)
//! k_e = 2 (a_d/A_e)(1 − a_d/A_e)  (A23),   p_kd = (P_s − P_e)/(1 − k_e)  (A25),   p_h = (P_s + P_e)/2  (A29)
//! ```
//!
//! then the table of REFERENCE_NEXT §3.3: open convergent (A18, A19), open
//! divergent with the detachment point below or above the nodal point
//! (A14–A17), upper contact (A31–A34), lower contact (A35–A38), both closed.
//! δ = 10⁻⁷ cm² is pyLeTalker's closed area. Every force is linear in (P_s,
//! P_e) once the geometry is fixed, so [`titze_forces`] returns the two
//! coefficients of each force: the node evaluates the geometry at the step's
//! predicted midpoint and keeps the pressures implicit.
//!
//! # Flow
//!
//! Titze's interactive flow (REFERENCE §4.1) is the quasi-steady Bernoulli
//! law P_s − P_e = k_t (ρ/2) U|U| / a_g² with a_g = min(a1, a2), k_t = 1 − k_e
//! (k_e at a_g), solved together with the characteristic impedances of the
//! adjoining wave-reflection tubes; in phonate's network the tubes are
//! elements of their own, so the glottis keeps only the Bernoulli law
//! ([`titze_kinetic_coefficient`]). The law has no viscous term and no
//! inertance. At or below the closed area δ the node passes no flow
//! (pyLeTalker floors a_g at δ, which passes δ·sqrt(2ΔP/ρ) ≈ 4·10⁻⁴ cm³/s).

use serde::{Deserialize, Serialize};

/// The aerodynamic law of the driving pressures or of the flow.
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize, PartialEq)]
pub enum AeroLaw {
    /// Ishizaka & Flanagan (1972): the orifice law of [`super::orifice`], or the
    /// eq. (13) pressures with the two-mass closure table.
    #[default]
    IshizakaFlanagan1972,
    /// Titze (2002) appendix as LeTalker and pyLeTalker code it ([`super::titze2002`]).
    Titze2002,
}

/// pyLeTalker's `LeTalkerVocalFolds.delta`: an area at or below this is closed, cm².
pub const CLOSED_AREA_CM2: f64 = 1e-7;

/// The geometry the force table needs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TitzeGeometry {
    pub length_cm: f64,
    /// Total thickness T of the cover, cm.
    pub thickness_cm: f64,
    /// Nodal point z_n (height of the lower mass), cm.
    pub nodal_point_cm: f64,
    /// Epilaryngeal (tract inlet) area A_e, cm².
    pub tract_area_cm2: f64,
}

/// Each force as (coefficient of P_s, coefficient of P_e), cm²: F = c[0]·P_s + c[1]·P_e.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct TitzeForces {
    pub lower: [f64; 2],
    pub upper: [f64; 2],
}

/// Sum of coefficient vectors, each scaled.
fn comb(terms: &[(f64, [f64; 2])]) -> [f64; 2] {
    terms.iter().fold([0.0; 2], |acc, (s, v)| [acc[0] + s * v[0], acc[1] + s * v[1]])
}

/// The forces of Titze (2002) at half widths `xi1`, `xi2` (cm), as linear
/// functions of (P_s, P_e); see the module docs for the equations.
pub fn titze_forces(g: &TitzeGeometry, xi1: f64, xi2: f64) -> TitzeForces {
    let (l, t, zn, ae) = (g.length_cm, g.thickness_cm, g.nodal_point_cm, g.tract_area_cm2);
    let delta = CLOSED_AREA_CM2;
    let znot = zn / t;
    let xin = (1.0 - znot) * xi1 + znot * xi2;
    let tangent = (xi1 - xi2) / t;
    // f64::max ignores NaN, so a parallel glottis (tanθ = 0) clamps as pyLeTalker's max() does.
    let zd = (-0.2 * xi1 / tangent).max(0.0).min(t);
    let zc = (zn + xin / tangent).max(0.0).min(t);
    let a1 = delta.max(2.0 * l * xi1);
    let a2 = delta.max(2.0 * l * xi2);
    let an = delta.max(2.0 * l * xin);
    let ad = a2.min(1.2 * a1);
    let ke = 2.0 * ad / ae * (1.0 - ad / ae);
    let ps = [1.0, 0.0];
    let pe = [0.0, 1.0];
    let ph = [0.5, 0.5];
    let pkd = [1.0 / (1.0 - ke), -1.0 / (1.0 - ke)];
    let (lower, upper) = match (a1 > delta, a2 > delta) {
        // Upper contact only (A31–A34).
        (true, false) if zc >= zn => (comb(&[(l * zn, ps)]), comb(&[(l * (zc - zn), ps), (l * (t - zc), ph)])),
        (true, false) => (comb(&[(l * zc, ps), (l * (zn - zc), ph)]), comb(&[(l * (t - zn), ph)])),
        // Lower contact only (A35–A38).
        (false, true) if zc < zn => (comb(&[(l * zc, ph), (l * (zn - zc), pe)]), comb(&[(l * (t - zn), pe)])),
        (false, true) => (comb(&[(l * zn, ph)]), comb(&[(l * (zc - zn), ph), (l * (t - zc), pe)])),
        (false, false) => (comb(&[(l * zn, ph)]), comb(&[(l * (t - zn), ph)])),
        // Open, divergent, detachment at or below the nodal point (A14, A15).
        (true, true) if a1 < a2 && zd <= zn => {
            (comb(&[(l * zn, ps), (-l * (zn - zd + ad / a1 * zd), pkd)]), comb(&[(l * (t - zn), ps), (-l * (t - zn), pkd)]))
        }
        // Open, divergent, detachment above the nodal point (A16, A17).
        (true, true) if a1 < a2 => {
            (comb(&[(l * zn, ps), (-l * zn * ad * ad / (an * a1), pkd)]), comb(&[(l * (t - zn), ps), (-l * ((t - zd) + ad / an * (zd - zn)), pkd)]))
        }
        // Open, convergent (A18, A19).
        (true, true) => (comb(&[(l * zn, ps), (-l * zn * a2 * a2 / (an * a1), pkd)]), comb(&[(l * (t - zn), ps), (-l * (t - zn) * a2 / an, pkd)])),
    };
    TitzeForces { lower, upper }
}

/// The kinetic coefficient k of Titze's flow law, P_s − P_e = k·U|U|, at the
/// (positive) glottal area `ag_cm2` and tract inlet area `ae_cm2`:
/// k = (ρ/2)(1 − k_e)/a_g², k_e = 2(a_g/A_e)(1 − a_g/A_e) (pressure recovery).
pub fn titze_kinetic_coefficient(rho_g_cm3: f64, ag_cm2: f64, ae_cm2: f64) -> f64 {
    let n = ag_cm2 / ae_cm2;
    0.5 * rho_g_cm3 * (1.0 - 2.0 * n * (1.0 - n)) / (ag_cm2 * ag_cm2)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// pyLeTalker's default geometry (act 0.2, ata 0.2, alc 0.5: L 1.568, T = 0.3/0.984,
    /// z_n = 0.4 T cm) with the /ɑ/ tract inlet 0.5625 cm².
    fn geometry() -> TitzeGeometry {
        TitzeGeometry { length_cm: 1.568, thickness_cm: 0.3048780487804878, nodal_point_cm: 0.12195121951219512, tract_area_cm2: 0.5625 }
    }

    #[test]
    fn when_titze_2002_force_table_expect_pyletalker_values() {
        // pyLeTalker 0.1.0's `Runner.calc_forces` at P_s = 7000, P_e = 500 dyn/cm²
        // (printed by tests/pyletalker/forces.py): one state per branch of the table.
        // The same arithmetic in another order: agreement to 1e-12 relative.
        let cases = [
            (0.05, 0.03, 600.1766128455066, 161.90494674791242),     // convergent
            (0.02, 0.06, -360.3328708111982, -419.15148791843615),   // divergent, z_d ≤ z_n
            (0.05, 0.06, -1648.6789993028701, -1726.2146027871242),  // divergent, z_d > z_n
            (0.03, -0.01, 1338.5365853658536, 1619.3902439024391),   // upper contact, z_c ≥ z_n
            (0.01, -0.03, 1105.4878048780488, 1075.6097560975609),   // upper contact, z_c < z_n
            (-0.01, 0.03, 484.0243902439025, 143.41463414634146),    // lower contact, z_c < z_n
            (-0.03, 0.01, 717.0731707317074, 687.1951219512194),     // lower contact, z_c ≥ z_n
            (-0.01, -0.02, 717.0731707317074, 1075.6097560975609),   // both closed
        ];
        let g = geometry();
        for (xi1, xi2, f1, f2) in cases {
            let f = titze_forces(&g, xi1, xi2);
            let got = [f.lower[0] * 7000.0 + f.lower[1] * 500.0, f.upper[0] * 7000.0 + f.upper[1] * 500.0];
            for (a, b) in got.iter().zip([f1, f2]) {
                assert!((a - b).abs() <= 1e-12 * b.abs().max(1.0), "({xi1}, {xi2}): {got:?} vs ({f1}, {f2})");
            }
        }
    }

    #[test]
    fn when_no_flow_expect_static_pressure_on_each_face() {
        // P_s = P_e = p (no transglottal drop): every branch gives L·T_j·p, the
        // hydrostatic load of the face (hand algebra: p_kd = 0, p_h = p).
        let g = geometry();
        for (xi1, xi2) in [(0.05, 0.03), (0.02, 0.06), (0.03, -0.01), (-0.01, 0.03), (-0.01, -0.02)] {
            let f = titze_forces(&g, xi1, xi2);
            let want = [g.length_cm * g.nodal_point_cm, g.length_cm * (g.thickness_cm - g.nodal_point_cm)];
            for (c, w) in [f.lower, f.upper].iter().zip(want) {
                assert!((c[0] + c[1] - w).abs() < 1e-12, "({xi1}, {xi2}): {c:?} vs {w}");
            }
        }
    }

    #[test]
    fn when_bernoulli_with_tube_impedances_expect_titze_interactive_flow() {
        // REFERENCE §4.1: u = (a c/k_t){−a/A* + sqrt((a/A*)² + 4k_t(P⁺ − P⁻)/(ρc²))}
        // solves k U² + (ρc/A*) U = 2(P⁺ − P⁻); check it against our k by the residual.
        let (rho, c, a, a_s, a_e, dp): (f64, f64, f64, f64, f64, f64) = (1.14e-3, 3.5e4, 0.2, 0.313, 0.5625, 4000.0);
        let kt = 1.0 - 2.0 * (a / a_e) * (1.0 - a / a_e);
        let a_star = a_s * a_e / (a_s + a_e);
        let u = a * c / kt * (-a / a_star + ((a / a_star).powi(2) + 4.0 * kt * dp / (rho * c * c)).sqrt());
        let k = titze_kinetic_coefficient(rho, a, a_e);
        let residual = k * u * u + rho * c / a_star * u - 2.0 * dp;
        // Rounding of a difference of terms of size 2·dp: 1e-9 relative.
        assert!(residual.abs() < 1e-9 * 2.0 * dp, "{residual} (u = {u})");
    }
}
