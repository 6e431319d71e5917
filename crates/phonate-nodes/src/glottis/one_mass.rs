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
//! limit would use d1 instead of d, 5/6 of it. The contact flag (with the damping
//! switch and the closure force) and the areas of the glottal elements are
//! taken at the step's predicted midpoint, as in the two-mass node
//! ("Explicit decision"). Q scales m and d by 1/Q and k, h by Q.
//!
//! # Ports
//!
//! `in` (subglottal, P_s) and `out` (tract inlet, P_1); positive U runs in → out.
//! Probes are those of the two-mass node, with ag1 = ag2 and x1 = x2.
//!
//! # Posterior gap and aspiration (optional)
//!
//! `gap_area_cm2` > 0 adds a parallel chink with its own flow between `in`
//! and `out` (Cranen & Schroeter 1996; Bernoulli, Poiseuille and inertance
//! terms, [`super::gap`]); `flow` is then the membranous plus the gap flow,
//! `gap_flow` the leak alone. `aspiration: (…)` adds the turbulence-noise law
//! of [`crate::noise`] as a pressure source at the glottal exit, in series
//! with that flow. The defaults (0, None) add no unknown and no term, so a
//! graph without them runs exactly as before.
//!
//! # Parameters
//!
//! The table with units, ranges and defaults is on [`OneMassSpec`] and in
//! `phonate nodes`.

use phonate_core::element::Element;
use phonate_core::spec::{BuildCtx, BuildElement, Checks, FieldProblem};

use super::mass_model::{FoldParams, FoldSource, MassGlottis, GLOTTIS_PORTS};
use super::gap::GlottalLeak;
use super::orifice::OrificeGeometry;
use crate::noise::NoiseLaw;

/// The one-mass glottis (kc → ∞ limit of IF72); see the module docs.
#[phonate_core::node(
    kind = "one_mass",
    summary = "Self-oscillating one-mass vocal folds (Flanagan-Landgraf 1968 form; constants = kc -> infinity limit of IF72)",
    citation = "Flanagan & Landgraf (1968) IEEE AU-16:57-64; constants from Ishizaka & Flanagan (1972) p.1250, 1258",
    ports = GLOTTIS_PORTS,
    example = r#"{"one_mass": (tension_q: 1.0, rest_area_cm2: 0.05)}"#
)]
#[derive(Clone, Debug, PartialEq)]
pub struct OneMassSpec {
    /// fold mass (m1 + m2 of IF72)
    #[param(unit = "g", range = positive, default = 0.15, varies, typical = between(0.005, 1.0))] // fold masses 0.01 g (Story-Titze 1995, §5) to 0.15 g (IF72, REFERENCE.md §2.8)
    pub mass_g: f64,
    /// fold thickness (d1 + d2)
    #[param(unit = "cm", range = positive, default = 0.3, varies)]
    pub thickness_cm: f64,
    /// effective glottal length l_g
    #[param(unit = "cm", range = positive, default = 1.4, varies)]
    pub length_cm: f64,
    /// linear stiffness (k1 + k2)
    #[param(unit = "dyn/cm", range = positive, default = 88_000.0, varies)]
    pub k_dyn_cm: f64,
    /// cubic hardening of the spring
    #[param(unit = "1/cm^2", range = non_negative, default = 100.0, varies)]
    pub eta_k_per_cm2: f64,
    /// h / k of the contact spring
    #[param(unit = "-", range = non_negative, default = 3.0, varies)]
    pub contact_stiffness_ratio: f64,
    /// cubic hardening of the contact spring
    #[param(unit = "1/cm^2", range = non_negative, default = 500.0, varies)]
    pub eta_h_per_cm2: f64,
    /// damping ratio, open (IF72 zeta_equi)
    #[param(unit = "-", range = non_negative, default = 0.16, varies)]
    pub zeta_open: f64,
    /// damping ratio in contact
    #[param(unit = "-", range = non_negative, default = 1.15, varies)]
    pub zeta_closed: f64,
    /// rest (phonation-neutral) area
    #[param(unit = "cm^2", range = between(-1.0, 1.0), default = 0.05, varies)]
    pub rest_area_cm2: f64,
    /// tension Q: m, d divided by Q; k, h multiplied by Q
    #[param(unit = "-", range = between(0.1, 10.0), default = 1.0, varies, typical = between(0.5, 2.5))] // IF72 Fig. 15 spans Q = 0.75-1.5 (REFERENCE.md §2.10)
    pub tension_q: f64,
    /// A_1 for the pressure recovery (default: tube at `out`); fixed for the
    /// run: the mass models keep the inlet area of the build (following the
    /// tract's first area is the tract's contour)
    #[param(unit = "cm^2", range = "> 0")]
    pub tract_inlet_area_cm2: Option<f64>,
    /// posterior glottal gap: a parallel leak area beside the folds (0: none)
    #[param(unit = "cm^2", range = non_negative, default = 0.0, typical = between(0.0, 0.3))] // chink areas 0-0.25 cm² (data/glottal_leak_areas.csv: Hanson 1995, VocalTractLab)
    pub gap_area_cm2: f64,
    /// length T of the gap duct along the flow
    #[param(unit = "cm", range = positive, default = 0.3)]
    pub gap_length_cm: f64,
    /// aspiration noise at the glottal exit: the turbulence_noise law, each field defaulting to that node's (2e-5, 1700, 4000 Hz, seed 1)
    #[param(unit = "-", range = "None | (gain_dyn_cm2, critical_reynolds, cutoff_hz, seed)")]
    pub aspiration: Option<NoiseLaw>,
}

impl OneMassSpec {
    /// Builds the concrete element (Q scaling applied); `c` holds the problems
    /// of the declared ranges ([`OneMassSpec::param_checks`]).
    pub fn build_glottis(&self, ctx: &BuildCtx, mut c: Checks) -> Result<MassGlottis, Vec<FieldProblem>> {
        let leak = GlottalLeak::build(ctx, &mut c, self.gap_area_cm2, self.gap_length_cm, self.aspiration.as_ref());
        let mut g = MassGlottis::build("one_mass", Box::new(self.clone()), ctx, c, self.tract_inlet_area_cm2)?;
        g.leak = leak;
        Ok(g)
    }
}

impl FoldSource for OneMassSpec {
    fn set(&mut self, field: &str, value: f64) -> bool {
        match field {
            "tension_q" => self.tension_q = value,
            "rest_area_cm2" => self.rest_area_cm2 = value,
            "mass_g" => self.mass_g = value,
            "thickness_cm" => self.thickness_cm = value,
            "length_cm" => self.length_cm = value,
            "k_dyn_cm" => self.k_dyn_cm = value,
            "eta_k_per_cm2" => self.eta_k_per_cm2 = value,
            "contact_stiffness_ratio" => self.contact_stiffness_ratio = value,
            "eta_h_per_cm2" => self.eta_h_per_cm2 = value,
            "zeta_open" => self.zeta_open = value,
            "zeta_closed" => self.zeta_closed = value,
            _ => return false,
        }
        true
    }

    fn fold(&self, air: &OrificeGeometry) -> (FoldParams, OrificeGeometry) {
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
        let geometry = OrificeGeometry { length_cm: self.length_cm, d1_cm: d, d2_cm: 0.0, ..*air };
        (params, geometry)
    }
}

impl BuildElement for OneMassSpec {
    fn build_element(&self, ctx: &BuildCtx, checks: Checks) -> Result<Box<dyn Element>, Vec<FieldProblem>> {
        Ok(Box::new(self.build_glottis(ctx, checks)?))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::glottis::mass_model::tests::{check_jacobian, ctx_with_tract};

    #[test]
    fn when_differentiating_one_mass_residual_expect_central_differences() {
        let k = phonate_core::PhysicalConstants::default();
        let spec = OneMassSpec::default();
        let mut g = spec.build_glottis(&ctx_with_tract(&k, &[None, Some(5.0)]), spec.param_checks()).unwrap();
        for (lag, contact) in [(false, false), (false, true), (true, false), (true, true)] {
            g.lag_areas = lag;
            g.area_step_cm2 = [0.04; 2];
            g.step_contact = [contact; 2];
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
        assert!((zeta - OneMassSpec::default().zeta_open).abs() < 0.005, "{zeta}");
        let rc = 2.0 * 1.1 * (0.125f64 * 80_000.0).sqrt() + 2.0 * 1.6 * (0.025f64 * 8_000.0).sqrt();
        assert!((rc / (2.0 * (0.15f64 * 88_000.0).sqrt()) - OneMassSpec::default().zeta_closed).abs() < 0.005);
    }
}
