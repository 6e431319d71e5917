//! A one-mass vocal-fold model after Flanagan & Landgraf (1968), IEEE Trans.
//! Audio Electroacoust. AU-16:57–64, with the glottal flow circuit and
//! intraglottal pressures of Ishizaka & Flanagan (1972) (Childers A10.5).
//!
//! # Source of the constants
//!
//! Flanagan & Landgraf's own parameter table is not available to this project
//! (REFERENCE §3 and §10.1). IF72 state that "the two-mass model becomes a
//! one-mass model if kc is increased to a large value" (p.1258) and that a
//! one-mass model with their intraglottal pressure distribution performs
//! acceptably (p.1266). phonate therefore uses the kc → ∞ limit of the IF72
//! Fig. 6b set: the two masses move as one, so masses, thicknesses, stiffnesses
//! and damping coefficients add:
//!
//! ```text
//! m = m1 + m2 = 0.15 g          d = d1 + d2 = 0.3 cm       k = k1 + k2 = 88 000 dyn/cm
//! h = h1 + h2 = 3 k             η_k = 100, η_h = 500 1/cm² (same on both masses)
//! r = r1 + r2 = 2·0.1·sqrt(m1 k1) + 2·0.6·sqrt(m2 k2) = 36.97 dyn·s/cm
//!   → ζ = r / (2 sqrt(m k)) = 0.16 open (IF72's ζ_equi, footnote p.1250)
//! closed: 2·1.1·sqrt(m1 k1) + 2·1.6·sqrt(m2 k2) → ζ = 1.15
//! ```
//!
//! # Equations
//!
//! ```text
//! m x'' + r x' + s(x) = l_g d P_m,    A_g = A_g0 + 2 l_g x
//! P_m = P_s − 1.37 (ρ/2) U|U| / A_g² − ½ (R_v U + L_g dU/dt)      (open)
//! P_m = P_s                                                     (closed, x ≤ −A_g0/2l_g)
//! ```
//!
//! with s(x) and the flow law exactly as in [`super::two_mass`] with A_g1 = A_g2
//! (R_v = 12 μ l_g² d / A_g³, L_g = ρ d / A_g). The open-glottis force equals the
//! kc → ∞ limit of the two-mass forces l_g(d1 P_m1 + d2 P_m2) exactly (the viscous
//! and inertive drops are linear in depth). When closed, the single mass takes
//! the lower mass's row of IF72's closure table (force P_s·l_g·d); the strict
//! limit would use d1 instead of d, 5/6 of it. The contact flag, the damping
//! switch and the closure force are lagged one accepted step, as in the two-mass
//! node. Q scales m and d by 1/Q and k, h by Q.
//!
//! # Ports
//!
//! `in` (subglottal, P_s) and `out` (tract inlet, P_1); positive U runs in → out.
//! Probes are those of the two-mass node, with ag1 = ag2 and x1 = x2.
//!
//! # Parameters
//!
//! | field | unit | range | default |
//! |---|---|---|---|
//! | `mass_g` | g | > 0 | 0.15 |
//! | `thickness_cm` | cm | > 0 | 0.3 |
//! | `length_cm` | cm | > 0 | 1.4 |
//! | `k_dyn_cm` | dyn/cm | > 0 | 88000 |
//! | `eta_k_per_cm2` | 1/cm² | ≥ 0 | 100 |
//! | `contact_stiffness_ratio` | – | ≥ 0 | 3 |
//! | `eta_h_per_cm2` | 1/cm² | ≥ 0 | 500 |
//! | `zeta_open`, `zeta_closed` | – | ≥ 0 | 0.16, 1.15 |
//! | `rest_area_cm2` | cm² | −1 to 1 | 0.05 |
//! | `tension_q` | – | 0.1 to 10 | 1 |
//! | `tract_inlet_area_cm2` | cm² | > 0 | None (adjacent tube) |
//!
//! ```ron
//! {"one_mass": (tension_q: 1.0, rest_area_cm2: 0.05)}
//! ```

use phonate_core::element::Element;
use phonate_core::spec::{BuildCtx, Checks, FieldProblem};
use phonate_core::{NodeInfo, NodeKind, NodeSpec, ParamInfo};
use serde::{Deserialize, Serialize};

use super::orifice::OrificeGeometry;
use super::two_mass::{check_common, d_eta_h, d_eta_k, d_h_ratio, d_q, d_rest_area, FoldParams, MassGlottis, GLOTTIS_PORTS};

fn d_mass() -> f64 {
    0.15
}
fn d_thickness() -> f64 {
    0.3
}
fn d_length() -> f64 {
    1.4
}
fn d_k() -> f64 {
    88_000.0
}
fn d_zeta_open() -> f64 {
    0.16
}
fn d_zeta_closed() -> f64 {
    1.15
}

/// The one-mass glottis (kc → ∞ limit of IF72); see the module docs.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct OneMassSpec {
    #[serde(default = "d_mass")]
    pub mass_g: f64,
    #[serde(default = "d_thickness")]
    pub thickness_cm: f64,
    #[serde(default = "d_length")]
    pub length_cm: f64,
    #[serde(default = "d_k")]
    pub k_dyn_cm: f64,
    #[serde(default = "d_eta_k")]
    pub eta_k_per_cm2: f64,
    #[serde(default = "d_h_ratio")]
    pub contact_stiffness_ratio: f64,
    #[serde(default = "d_eta_h")]
    pub eta_h_per_cm2: f64,
    #[serde(default = "d_zeta_open")]
    pub zeta_open: f64,
    #[serde(default = "d_zeta_closed")]
    pub zeta_closed: f64,
    #[serde(default = "d_rest_area")]
    pub rest_area_cm2: f64,
    #[serde(default = "d_q")]
    pub tension_q: f64,
    #[serde(default)]
    pub tract_inlet_area_cm2: Option<f64>,
}

impl Default for OneMassSpec {
    fn default() -> Self {
        OneMassSpec {
            mass_g: d_mass(),
            thickness_cm: d_thickness(),
            length_cm: d_length(),
            k_dyn_cm: d_k(),
            eta_k_per_cm2: d_eta_k(),
            contact_stiffness_ratio: d_h_ratio(),
            eta_h_per_cm2: d_eta_h(),
            zeta_open: d_zeta_open(),
            zeta_closed: d_zeta_closed(),
            rest_area_cm2: d_rest_area(),
            tension_q: d_q(),
            tract_inlet_area_cm2: None,
        }
    }
}

pub fn one_mass_info() -> NodeInfo {
    NodeInfo {
        kind: "one_mass",
        summary: "Self-oscillating one-mass vocal folds (Flanagan-Landgraf 1968 form; constants = kc -> infinity limit of IF72)",
        citation: "Flanagan & Landgraf (1968) IEEE AU-16:57-64; constants from Ishizaka & Flanagan (1972) p.1250, 1258",
        ports: GLOTTIS_PORTS,
        ports_conduct: true,
        params: &[
            ParamInfo { name: "mass_g", unit: "g", range: "> 0", default: "0.15", doc: "fold mass (m1 + m2 of IF72)" },
            ParamInfo { name: "thickness_cm", unit: "cm", range: "> 0", default: "0.3", doc: "fold thickness (d1 + d2)" },
            ParamInfo { name: "length_cm", unit: "cm", range: "> 0", default: "1.4", doc: "effective glottal length l_g" },
            ParamInfo { name: "k_dyn_cm", unit: "dyn/cm", range: "> 0", default: "88000", doc: "linear stiffness (k1 + k2)" },
            ParamInfo { name: "eta_k_per_cm2", unit: "1/cm^2", range: ">= 0", default: "100", doc: "cubic hardening of the spring" },
            ParamInfo { name: "contact_stiffness_ratio", unit: "-", range: ">= 0", default: "3", doc: "h / k of the contact spring" },
            ParamInfo { name: "eta_h_per_cm2", unit: "1/cm^2", range: ">= 0", default: "500", doc: "cubic hardening of the contact spring" },
            ParamInfo { name: "zeta_open", unit: "-", range: ">= 0", default: "0.16", doc: "damping ratio, open (IF72 zeta_equi)" },
            ParamInfo { name: "zeta_closed", unit: "-", range: ">= 0", default: "1.15", doc: "damping ratio in contact" },
            ParamInfo { name: "rest_area_cm2", unit: "cm^2", range: "-1 to 1", default: "0.05", doc: "rest (phonation-neutral) area" },
            ParamInfo { name: "tension_q", unit: "-", range: "0.1 to 10", default: "1", doc: "tension Q: m, d divided by Q; k, h multiplied by Q" },
            ParamInfo { name: "tract_inlet_area_cm2", unit: "cm^2", range: "> 0", default: "None", doc: "A_1 for the pressure recovery (default: tube at `out`)" },
        ],
        example: r#"{"one_mass": (tension_q: 1.0, rest_area_cm2: 0.05)}"#,
        set_replaces: &[],
    }
}
phonate_core::inventory::submit! { NodeKind { info: one_mass_info } }

impl OneMassSpec {
    /// Validates every field and builds the concrete element (Q scaling applied).
    pub fn build_glottis(&self, ctx: &BuildCtx) -> Result<MassGlottis, Vec<FieldProblem>> {
        let mut c = Checks::default();
        c.positive("mass_g", self.mass_g);
        c.positive("thickness_cm", self.thickness_cm);
        c.positive("length_cm", self.length_cm);
        c.positive("k_dyn_cm", self.k_dyn_cm);
        for (n, v) in [
            ("eta_k_per_cm2", self.eta_k_per_cm2),
            ("contact_stiffness_ratio", self.contact_stiffness_ratio),
            ("eta_h_per_cm2", self.eta_h_per_cm2),
            ("zeta_open", self.zeta_open),
            ("zeta_closed", self.zeta_closed),
        ] {
            c.non_negative(n, v);
        }
        c.range("rest_area_cm2", self.rest_area_cm2, -1.0, 1.0);
        let at = check_common(&mut c, ctx, self.tension_q, self.tract_inlet_area_cm2);
        c.into_result()?;
        let q = self.tension_q;
        let (m, d, k) = (self.mass_g / q, self.thickness_cm / q, self.k_dyn_cm * q);
        let params = FoldParams {
            n_masses: 1,
            mass_g: [m; 2],
            thickness_cm: [d; 2],
            k_dyn_cm: [k; 2],
            h_dyn_cm: [self.contact_stiffness_ratio * k; 2],
            eta_k_per_cm2: [self.eta_k_per_cm2; 2],
            eta_h_per_cm2: [self.eta_h_per_cm2; 2],
            zeta_open: [self.zeta_open; 2],
            zeta_closed: [self.zeta_closed; 2],
            rest_area_cm2: [self.rest_area_cm2; 2],
            kc_dyn_cm: 0.0,
            length_cm: self.length_cm,
        };
        // The whole thickness is the "lower" part of the orifice (A_g1 = A_g2, so the
        // split does not change the total drop).
        let geometry = OrificeGeometry {
            length_cm: self.length_cm,
            d1_cm: d,
            d2_cm: 0.0,
            tract_area_cm2: at.expect("checked"),
            rho_g_cm3: ctx.constants.rho_g_cm3,
            mu_poise: ctx.constants.mu_poise,
        };
        Ok(MassGlottis::new("one_mass", params, geometry))
    }
}

#[typetag::serde(name = "one_mass")]
impl NodeSpec for OneMassSpec {
    fn info(&self) -> NodeInfo {
        one_mass_info()
    }
    fn build(&self, ctx: &BuildCtx) -> Result<Box<dyn Element>, Vec<FieldProblem>> {
        Ok(Box::new(self.build_glottis(ctx)?))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::glottis::two_mass::tests::{check_jacobian, ctx_with_tract};

    #[test]
    fn when_differentiating_one_mass_residual_expect_central_differences() {
        let k = phonate_core::PhysicalConstants::default();
        let mut g = OneMassSpec::default().build_glottis(&ctx_with_tract(&k, &[None, Some(5.0)])).unwrap();
        for (lag, contact) in [(false, false), (false, true), (true, false), (true, true)] {
            g.lag_areas = lag;
            g.area_prev_cm2 = [0.04; 2];
            g.contact = [contact; 2];
            for s in [[7845.0, 300.0, 250.0, 0.02, 15.0, 0.0, 0.0], [7845.0, -50.0, -3.0, -0.03, -4.0, 0.0, 0.0]] {
                check_jacobian(&g, &s);
            }
        }
    }

    #[test]
    fn when_if72_masses_combined_expect_equivalent_damping_016() {
        // IF72 footnote p.1250: ζ_equi ≈ 0.16; r1 + r2 over 2 sqrt(m k) of the sums.
        let r = 2.0 * 0.1 * (0.125f64 * 80_000.0).sqrt() + 2.0 * 0.6 * (0.025f64 * 8_000.0).sqrt();
        let zeta = r / (2.0 * (0.15f64 * 88_000.0).sqrt());
        assert!((zeta - d_zeta_open()).abs() < 0.005, "{zeta}");
        let rc = 2.0 * 1.1 * (0.125f64 * 80_000.0).sqrt() + 2.0 * 1.6 * (0.025f64 * 8_000.0).sqrt();
        assert!((rc / (2.0 * (0.15f64 * 88_000.0).sqrt()) - d_zeta_closed()).abs() < 0.005);
    }
}
