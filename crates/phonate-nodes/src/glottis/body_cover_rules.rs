//! The muscle-activation rules of Titze & Story (2002), *JASA* 112(3):1064–1076,
//! "with constant convergence", as coded in LeTalker 1.22 (`rules_consconv.m`,
//! `calc_stress.m`) and pyLeTalker 0.1.0 (`LeTalkerVocalFolds.rules_consconv`);
//! REFERENCE_NEXT §3.2 (equation numbers are those of the code comments, the
//! paper was not reached). They map the cricothyroid (act), thyroarytenoid
//! (ata) and lateral cricoarytenoid (alc) activations to the length,
//! thickness, nodal point, masses, stiffnesses and damping of the Story &
//! Titze (1995) body-cover model. Male constants (L0 1.6 cm, T0 0.3 cm).
//!
//! Where the three implementations disagree (REFERENCE_NEXT §3.2 table) this
//! follows LeTalker / pyLeTalker: H = 0.2, μ_b = 5000 dyn/cm², σ2 (mucosa)
//! = 300 000 dyn/cm², L = L0(1 + ε), and the passive stress stays linear
//! below ε1.

use std::f64::consts::PI;

use serde::{Deserialize, Serialize};

/// Where the mechanical parameters come from.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub enum BodyCoverRules {
    /// Titze & Story (2002) from the cricothyroid, thyroarytenoid and lateral
    /// cricoarytenoid activations, each 0–1.
    TitzeStory2002 { act: f64, ata: f64, alc: f64 },
    /// Every mechanical field given explicitly.
    Explicit,
}

/// A contour point of `rules` on a node built with `built`: the activations
/// (act, ata, alc), which interpolate one by one; the rules then derive the
/// masses, stiffnesses and geometry at each step. Only TitzeStory2002 points
/// on a TitzeStory2002 node: `Explicit` takes given fields, not derived ones.
fn activations_point(built: &BodyCoverRules, t: &phonate_core::element::TextPoint) -> Result<Vec<f64>, String> {
    match (built, t.parse::<BodyCoverRules>()?) {
        (BodyCoverRules::TitzeStory2002 { .. }, BodyCoverRules::TitzeStory2002 { act, ata, alc }) => {
            for (name, v) in [("act", act), ("ata", ata), ("alc", alc)] {
                if !(v.is_finite() && (0.0..=1.0).contains(&v)) {
                    return Err(format!("TitzeStory2002 {name} must be between 0 and 1, got {v}"));
                }
            }
            Ok(vec![act, ata, alc])
        }
        (BodyCoverRules::Explicit, _) => Err("the node was built with `rules: Explicit`, whose fields are given, not derived; build it with `rules: TitzeStory2002(…)` for the activations to follow a contour".into()),
        (_, BodyCoverRules::Explicit) => Err("`Explicit` cannot be a contour point: it would change which fields the node takes; points are `TitzeStory2002(act: …, ata: …, alc: …)`".into()),
    }
}

/// The body-cover node's contour points: activations for `rules`
/// ([`activations_point`]), numbers for the fields that take numbers.
pub(crate) fn contour_point(rules: &BodyCoverRules, field: &str, point: phonate_core::element::ContourPoint) -> Result<Vec<f64>, String> {
    use phonate_core::element::ContourPoint;
    match (field, point) {
        ("rules", ContourPoint::Text(t)) => activations_point(rules, &t),
        ("rules", _) => Err("points of `rules` are `TitzeStory2002(act: …, ata: …, alc: …)`".into()),
        (_, ContourPoint::Numbers(v)) => Ok(v.to_vec()),
        (_, ContourPoint::Text(t)) => Err(format!("`{}` is not a number", t.text())),
    }
}

impl Default for BodyCoverRules {
    fn default() -> Self {
        // pyLeTalker 0.1.0's default activations (REFERENCE_NEXT §3.2).
        BodyCoverRules::TitzeStory2002 { act: 0.2, ata: 0.2, alc: 0.5 }
    }
}


/// Strain gains G, R, H of eq. (55).
const G: f64 = 0.2;
const R: f64 = 3.0;
const H: f64 = 0.2;
/// Rest length and thickness (male), cm.
const L0_CM: f64 = 1.6;
const T0_CM: f64 = 0.3;
/// Rest depths of TA muscle, ligament and mucosa (cover), cm.
const D_MO_CM: f64 = 0.4;
const D_LO_CM: f64 = 0.2;
const D_CO_CM: f64 = 0.2;
/// Tissue density, g/cm³, and the shear moduli of cover and body, dyn/cm².
const RHO_T: f64 = 1.04;
const MU_C: f64 = 5000.0;
const MU_B: f64 = 5000.0;
/// Maximum active TA stress (dyn/cm²), its optimal strain and its width b.
const SIGMA_AM: f64 = 1.05e6;
const EPS_M: f64 = 0.4;
const B_ACT: f64 = 1.07;
/// Damping ratios (lower, upper, body) of `rules_consconv.m`.
pub const ZETA_RULES: [f64; 3] = [0.1, 0.6, 0.1];

/// Passive stress-strain curve (ε1, ε2, σ0, σ2, C) of one tissue, dyn/cm².
struct Passive {
    eps1: f64,
    eps2: f64,
    sigma0: f64,
    sigma2: f64,
    c: f64,
}

const MUCOSA: Passive = Passive { eps1: -0.5, eps2: -0.35, sigma0: 5000.0, sigma2: 300_000.0, c: 4.4 };
const LIGAMENT: Passive = Passive { eps1: -0.5, eps2: 0.0, sigma0: 4000.0, sigma2: 13_930.0, c: 17.0 };
const TA_MUSCLE: Passive = Passive { eps1: -0.5, eps2: -0.05, sigma0: 10_000.0, sigma2: 15_000.0, c: 6.5 };

impl Passive {
    /// σ_p(ε) = −(σ0/ε1)(ε − ε1) + σ2[e^{C(ε−ε2)} − 1 − C(ε−ε2)], the
    /// exponential part only for ε > ε2.
    fn stress(&self, eps: f64) -> f64 {
        let mut s = -(self.sigma0 / self.eps1) * (eps - self.eps1);
        if eps > self.eps2 {
            let y = self.c * (eps - self.eps2);
            s += self.sigma2 * (y.exp() - 1.0 - y);
        }
        s
    }
}

/// Everything the rules give; subscript 1 = lower cover mass, 2 = upper.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RuleValues {
    pub eps: f64,
    pub length_cm: f64,
    pub thickness_cm: f64,
    /// Nodal point z_n from the bottom: the thickness of the lower mass.
    pub zn_cm: f64,
    pub depth_cover_cm: f64,
    pub depth_body_cm: f64,
    pub sigma_cover_dyn_cm2: f64,
    pub sigma_body_dyn_cm2: f64,
    pub m1_g: f64,
    pub m2_g: f64,
    pub mb_g: f64,
    pub k1_dyn_cm: f64,
    pub k2_dyn_cm: f64,
    pub kb_dyn_cm: f64,
    pub kc_dyn_cm: f64,
    pub b1_dyn_s_cm: f64,
    pub b2_dyn_s_cm: f64,
    pub bb_dyn_s_cm: f64,
}

/// The rules at activations `act`, `ata`, `alc` (each 0–1, checked by the caller).
pub fn titze_story_2002(act: f64, ata: f64, alc: f64) -> RuleValues {
    // Strain, length, thickness, nodal point, depths: eqs. (55), (58)–(61).
    let eps = G * (R * act - ata) - H * alc;
    let l = L0_CM * (1.0 + eps);
    let t = T0_CM / (1.0 + 0.8 * eps);
    let zn = t * (1.0 + ata) / 3.0;
    let db = (ata * D_MO_CM + 0.5 * D_LO_CM) / (1.0 + 0.2 * eps);
    let dc = (D_CO_CM + 0.5 * D_LO_CM) / (1.0 + 0.2 * eps);
    // Stresses: the TA muscle adds its active part to the passive curve.
    let active = ata * SIGMA_AM * (1.0 - B_ACT * (eps - EPS_M).powi(2)).max(0.0);
    let sigma_m = active + TA_MUSCLE.stress(eps);
    let sigma_lig = LIGAMENT.stress(eps);
    let sigma_b = (0.5 * sigma_lig * D_LO_CM + sigma_m * D_MO_CM) / db;
    let sigma_c = (MUCOSA.stress(eps) * D_CO_CM + 0.5 * sigma_lig * D_LO_CM) / dc;
    // Cover stiffnesses split at the nodal point, eqs. (44)–(46).
    let a = zn / t;
    let k = 2.0 * MU_C * l * t / dc;
    let kt = k + PI * PI * sigma_c * dc * t / l;
    let (k1, k2) = (kt * a, kt * (1.0 - a));
    let kc = (0.5 * MU_C * l * dc / t / (1.0 / 3.0 - a * (1.0 - a)) - k) * a * (1.0 - a);
    // Masses, eqs. (47), (48), (50); body stiffness, eq. (49).
    let m = RHO_T * l * t * dc;
    let (m1, m2) = (m * a, m * (1.0 - a));
    let kb = 2.0 * MU_B * l * t / db + PI * PI * sigma_b * db * t / l;
    let mb = RHO_T * l * t * db;
    let damp = |zeta: f64, m: f64, k: f64| 2.0 * zeta * (m * k).sqrt();
    RuleValues {
        eps,
        length_cm: l,
        thickness_cm: t,
        zn_cm: zn,
        depth_cover_cm: dc,
        depth_body_cm: db,
        sigma_cover_dyn_cm2: sigma_c,
        sigma_body_dyn_cm2: sigma_b,
        m1_g: m1,
        m2_g: m2,
        mb_g: mb,
        k1_dyn_cm: k1,
        k2_dyn_cm: k2,
        kb_dyn_cm: kb,
        kc_dyn_cm: kc,
        b1_dyn_s_cm: damp(ZETA_RULES[0], m1, k1),
        b2_dyn_s_cm: damp(ZETA_RULES[1], m2, k2),
        bb_dyn_s_cm: damp(ZETA_RULES[2], mb, kb),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The LeTalker/pyLeTalker rows of `data/ts2002_rules_testvectors.csv`
    /// (REFERENCE_NEXT §3.2; equal to pyLeTalker 0.1.0's output to 6 digits),
    /// copied here so the test does not depend on the shared reference tree.
    /// Columns: act, ata, alc, eps, L, T, zn, Dc, Db, σc, σb, m1, m2, M, k1, k2, K, kc, b1, b2, B.
    const VECTORS: [[f64; 21]; 9] = [
        [0.25, 0.25, 0.5, 0.0, 1.6, 0.3, 0.125, 0.3, 0.2, 429585.0, 458891.0, 0.0624, 0.08736, 0.09984, 106038.0, 148453.0, 193840.0, 6880.34, 16.2687, 136.657, 27.823],
        [0.2, 0.2, 0.5, -0.02, 1.568, 0.304878, 0.121951, 0.301205, 0.180723, 366936.0, 401117.0, 0.0599001, 0.0898501, 0.0898501, 91186.9, 136780.0, 165564.0, 6149.46, 14.7812, 133.031, 24.3934],
        [0.0, 0.0, 0.5, -0.1, 1.44, 0.326087, 0.108696, 0.306122, 0.102041, 180875.0, 34496.0, 0.0498314, 0.0996628, 0.0498314, 46363.0, 92726.0, 53884.5, 3350.49, 9.61319, 115.358, 10.3637],
        [0.5, 0.25, 0.5, 0.15, 1.84, 0.267857, 0.111607, 0.291262, 0.194175, 1.25047e6, 642767.0, 0.0622053, 0.0870874, 0.0995284, 225089.0, 315125.0, 204703.0, 9353.92, 23.6658, 198.792, 28.5474],
        [1.0, 0.25, 0.5, 0.45, 2.32, 0.220588, 0.0919118, 0.275229, 0.183486, 1.69774e7, 1.72028e7, 0.0610362, 0.0854506, 0.0976579, 1.83479e6, 2.56871e6, 2.98997e6, 14964.0, 66.9294, 562.207, 108.073],
        [0.25, 0.5, 0.5, -0.05, 1.52, 0.3125, 0.15625, 0.30303, 0.30303, 285995.0, 555912.0, 0.0748485, 0.0748485, 0.149697, 95764.3, 95764.3, 357496.0, 7135.8, 16.9326, 101.596, 46.2671],
        [0.25, 1.0, 0.5, -0.15, 1.36, 0.340909, 0.227273, 0.309278, 0.515464, 106163.0, 557045.0, 0.0994189, 0.0497095, 0.248547, 64148.1, 32074.0, 719370.0, 2837.76, 15.9719, 47.9157, 84.5689],
        [0.5, 0.5, 0.5, 0.1, 1.76, 0.277778, 0.138889, 0.294118, 0.294118, 888450.0, 690126.0, 0.0747712, 0.0747712, 0.149542, 211832.0, 211832.0, 332802.0, 9820.92, 25.1706, 151.023, 44.6175],
        [0.25, 0.1, 0.5, 0.03, 1.648, 0.292969, 0.107422, 0.298211, 0.139165, 539043.0, 299646.0, 0.0549043, 0.0948347, 0.0698782, 109351.0, 188879.0, 107858.0, 5871.97, 15.4969, 160.604, 17.3631],
    ];

    #[test]
    fn when_letalker_activations_expect_pyletalker_rule_values_to_printed_precision() {
        for v in VECTORS {
            let r = titze_story_2002(v[0], v[1], v[2]);
            let got = [
                r.eps, r.length_cm, r.thickness_cm, r.zn_cm, r.depth_cover_cm, r.depth_body_cm, r.sigma_cover_dyn_cm2, r.sigma_body_dyn_cm2, r.m1_g, r.m2_g, r.mb_g, r.k1_dyn_cm, r.k2_dyn_cm,
                r.kb_dyn_cm, r.kc_dyn_cm, r.b1_dyn_s_cm, r.b2_dyn_s_cm, r.bb_dyn_s_cm,
            ];
            for (i, (&g, &want)) in got.iter().zip(&v[3..]).enumerate() {
                // The table prints 6 significant digits: the rounding error is at most
                // half a unit of the 6th digit (plus float noise for the exact zeros,
                // and for values whose printed form has fewer digits, like 0.0624).
                let half_unit = if want == 0.0 { 1e-12 } else { 0.5 * 10f64.powi(want.abs().log10().floor() as i32 - 5) };
                assert!((g - want).abs() <= half_unit * 1.0001 + 1e-12, "vector {v:?}, column {}: got {g}, table {want}", i + 3);
            }
        }
    }

    #[test]
    fn when_strain_zero_expect_rest_geometry_and_eq_46_by_hand() {
        // act = ata = 0.25, alc = 0.5: ε = 0.2(0.75 − 0.25) − 0.1 = 0 exactly, so
        // L = L0, T = T0 and z_n = T·1.25/3; m = ρ L T D_c splits at a = z_n/T.
        let r = titze_story_2002(0.25, 0.25, 0.5);
        assert!(r.eps.abs() < 1e-15);
        assert!((r.zn_cm - 0.125).abs() < 1e-15);
        assert!((r.m1_g + r.m2_g - 1.04 * 1.6 * 0.3 * 0.3).abs() < 1e-15);
    }
}
