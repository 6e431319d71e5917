//! Glottograms of a two-mass model (Ishizaka & Flanagan 1972) drawn as two
//! panels along the length, as Childers does for Chapter 9 (A10.5.4: "the two
//! masses are shown as two semirigid, connected panels or ribbons").
//!
//! Each fold is a lower panel (mass 1, depth d1, z ∈ [0, d1]) and an upper
//! panel (mass 2, depth d2, z ∈ [d1, d1 + d2]), each of length l_g and uniform
//! along it. With the IF72 areas A_gi = A_g0i + 2 l_g x_i (REFERENCE §2.1), the
//! medial half-width of panel i is ξ_i = A_g0i/(2 l_g) + x_i, and the
//! glottograms of [`crate::glottogram`] reduce to closed forms:
//!
//! ```text
//! projected  A_p = 2 l_g max(0, min(ξ1, ξ2)) = max(0, min(A_g1, A_g2))   (A10.7.1.3)
//! minimum    A_m = min_i 2 l_g max(0, ξ_i)   = A_p (uniform panels)     (A10.7.1.4)
//! contact    A_c = l_g Σ_i d_i h(ξ_i)                                     (A10.7.2.1–2)
//! EGG        = k1/(A_c + k2)                                               (A10.7.3.1)
//! ```
//!
//! h is [`ContactCorrection::weight`]: 1 for a panel in contact (ξ_i ≤ 0), or
//! (D − ξ_i)/D with the incompressibility correction; 0 when open.

use crate::glottogram::{ContactCorrection, EggParams, Glottograms};

/// Rest geometry of a two-mass glottis.
///
/// | field | unit | IF72 value |
/// |---|---|---|
/// | `rest_area1_cm2` | cm² | A_g01 = 0.05 |
/// | `rest_area2_cm2` | cm² | A_g02 = 0.05 |
/// | `length_cm` | cm | l_g = 1.4 |
/// | `d1_cm` | cm | 0.25 |
/// | `d2_cm` | cm | 0.05 |
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TwoMassGeometry {
    pub rest_area1_cm2: f64,
    pub rest_area2_cm2: f64,
    pub length_cm: f64,
    pub d1_cm: f64,
    pub d2_cm: f64,
}

impl TwoMassGeometry {
    /// Half-widths (ξ1, ξ2) of the two panels for mass displacements x1, x2, cm.
    pub fn half_widths_cm(&self, x1_cm: f64, x2_cm: f64) -> (f64, f64) {
        let w = 2.0 * self.length_cm;
        (self.rest_area1_cm2 / w + x1_cm, self.rest_area2_cm2 / w + x2_cm)
    }
}

/// Contact area of the two panels at one instant, cm² (A10.7.2.1–2), from the
/// areas A_g1, A_g2 (which may be negative: ξ_i = A_gi/(2 l_g)) and the panel
/// depths. Allocation-free, for a node's per-step outputs.
pub fn panel_contact_area_cm2(a1_cm2: f64, a2_cm2: f64, length_cm: f64, d1_cm: f64, d2_cm: f64, contact: &ContactCorrection) -> f64 {
    let w = 2.0 * length_cm;
    length_cm * (d1_cm * contact.weight(a1_cm2 / w) + d2_cm * contact.weight(a2_cm2 / w))
}

/// Glottograms of a two-mass model from its mass displacements `x1_cm[i]`,
/// `x2_cm[i]` (cm, positive = lateral, IF72 sign) at each sample; `t_s` of the
/// result is left empty (the caller owns the time axis). Inputs of unequal
/// length are not an error: the shorter one sets the number of samples.
pub fn two_mass_glottograms(x1_cm: &[f64], x2_cm: &[f64], g: &TwoMassGeometry, contact: &ContactCorrection, egg: &EggParams) -> Glottograms {
    let mut out = Glottograms::default();
    for (&x1, &x2) in x1_cm.iter().zip(x2_cm) {
        let (xi1, xi2) = g.half_widths_cm(x1, x2);
        let projected = 2.0 * g.length_cm * xi1.min(xi2).max(0.0);
        let minimum = (2.0 * g.length_cm * xi1.max(0.0)).min(2.0 * g.length_cm * xi2.max(0.0));
        let c = g.length_cm * (g.d1_cm * contact.weight(xi1) + g.d2_cm * contact.weight(xi2));
        out.projected_area_cm2.push(projected);
        out.minimum_area_cm2.push(minimum);
        out.contact_area_cm2.push(c);
        out.egg.push(egg.egg(c));
    }
    out
}
