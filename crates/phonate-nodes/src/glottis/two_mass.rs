//! The Ishizaka & Flanagan (1972) two-mass model of the vocal folds, *Bell Syst.
//! Tech. J.* 51(6):1233–1268 (Childers A10.5, Figs. A10.23–A10.24; REFERENCE §2),
//! solved in the same implicit step as the tract.
//!
//! # Equations
//!
//! One fold is modelled (bilateral symmetry). Lower mass m1 (thickness d1) and
//! upper mass m2 (thickness d2) move laterally, coupled by the spring kc
//! (IF72 eq. 15, p.1245):
//!
//! ```text
//! m_j x_j'' + r_j x_j' + s_j(x_j) + kc (x_j − x_k) = F_j
//! s_j(x) = k_j (x + η_kj x³)                                          (hardening spring, eq. 1)
//!        + h_j {(x − x_jmin) + η_hj (x − x_jmin)³}   when x ≤ x_jmin  (contact spring, eq. 2)
//! r_j    = 2 ζ_j sqrt(m_j k_j),  ζ = 0.1 / 0.6 open, 1.1 / 1.6 in contact (eqs. 3–4)
//! A_gj   = A_g0j + 2 l_g x_j,    x_jmin = −A_g0j / (2 l_g)
//! ```
//!
//! The glottal volume velocity U obeys the orifice law of
//! [`super::orifice`] (Rc, Rv1, R12, Rv2, Re, Lg1, Lg2 of Fig. A10.24):
//! `P_s − P_1 = Δp(U, A_g1, A_g2) + (L_g1 + L_g2)·dU/dt`. The driving forces are
//! F_j = l_g d_j P_mj with the mean intraglottal pressures of IF72 eq. (13)
//! (REFERENCE §2.5):
//!
//! ```text
//! P_m1 = P_s − 1.37 (ρ/2) U|U| / A_g1² − ½ (R_v1 U + L_g1 dU/dt)
//! P_m2 = P_m1 − ½{(R_v1 + R_v2) U + (L_g1 + L_g2) dU/dt} − (ρ/2) U|U| (1/A_g2² − 1/A_g1²)
//! ```
//!
//! and the closure table of IF72 eq. (14): lower edge closed → (P_s, 0); only the
//! upper edge closed → (P_s, P_s); both closed → (P_s, 0). U|U| replaces IF72's
//! U² so the kinetic terms stay odd in U during brief flow reversals.
//!
//! # Unknowns and the implicit step
//!
//! x1, v1, x2, v2 and U are unknowns of the system; every row is loaded with its
//! analytic Jacobian and Newton converges the folds, the flow and the tract
//! together at each step (a unit test checks the Jacobian against central
//! differences).
//!
//! **Inertance as a storage term.** The inertive drop is written
//! d/dt(L_g(A)·U) = ρ d/dt ∫u dz, the unsteady-Bernoulli term of a channel whose
//! area changes in time, and the inertive parts of P_m1, P_m2 likewise
//! (½ d(L_g1 U)/dt and d((L_g1 + ½L_g2)U)/dt). IF72's L_g·dU/dt drops the U·dL_g/dt
//! part, which matters only near closure where U → 0. The storage form was
//! chosen because an auxiliary unknown w = dU/dt, differentiated by the
//! trapezoidal rule, carries an undamped (−1)ⁿ mode that L_g ∝ 1/A amplifies into
//! a divergence at the first closure (observed: p_out → 1e19 dyn/cm² at 17.5 ms).
//!
//! **Explicit decision.** Two things are fixed before each step's Newton
//! solve, at the step's midpoint as predicted from the last two accepted
//! steps, x_j,n+½ = x_j,n + ½(x_j,n − x_j,n−1) (IF72 take them at the previous
//! sample, eq. 18, p.1247):
//! 1. the contact flags (x_j ≤ x_jmin), and with them the damping-ratio switch
//!    and the closure table of the driving pressures;
//! 2. the areas inside the glottal elements (R_c, R_v, R_12, R_e, L_g and the
//!    coefficients of P_m1, P_m2).
//!
//! U, x_j, v_j and the tract pressures remain unknowns of one Newton solve, so
//! the flow responds within the step to the pressures and the masses to the flow.
//! A coefficient held constant over a step is second-order accurate at the
//! step's midpoint; IF72's previous-sample value is half a step late, a
//! first-order error that moved F0 of `two_mass_a.ron` by 2.2% between 16 and
//! 96 kHz (146.8 to 150.0 Hz). With the midpoint the spread is 0.71% (149.0 to
//! 150.1 Hz, tests/tests/voice_measures.rs). Why not the current iterate: with
//! current areas, the step in which an edge closes extrapolates R_v ∝ 1/A³
//! across A = 0; the Newton iterate of U overshoots, R_v·U in P_m becomes
//! ~1e17 dyn/cm² and Newton cycles (observed on `two_mass_a.ron` at 33.7 ms).
//! Why flags and not the fraction of the step in contact (tried): the
//! crossing time has a gain of 1/|Δx| at a grazing contact, which turned
//! 1e-12 Newton differences into 1e-8 of the peak on `two_mass_schwa.ron`.
//! The current-area variant stays available as
//! [`MassGlottis::lag_areas`](super::mass_model::MassGlottis::lag_areas) = false
//! (its Jacobian is tested too). The contact *spring* is not predicted: its force
//! is continuous at x_jmin (only its slope jumps, by h_j ≪ m_j/Δt²), so it is
//! evaluated at the current iterate.
//!
//! # Tension parameter Q (IF72 p.1259–1260, REFERENCE §2.9)
//!
//! m_j → m_j/Q, d_j → d_j/Q, k_j → Q k_j, h_j → Q h_j, kc → Q^e kc. The exponent
//! e (`kc_tension_exponent`) defaults to 1, IF72's own scaling (p.1259, used for
//! their Fig. 15 F0-vs-Q); e = 2 is the "more realistic" alternative of p.1260
//! (Sondhi & Schroeter 1987, VocalTractLab).
//!
//! # Ports (sign convention)
//!
//! - `in`: subglottal side (trachea top or the lung source), pressure P_s.
//! - `out`: tract inlet, pressure P_1. Positive U flows from `in` to `out`.
//!
//! The tract inlet area A_1 for the pressure recovery term is the area of the
//! tube connected at `out` (so `--set tract.areas_file=…` updates it), unless
//! `tract_inlet_area_cm2` is given.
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
//! Defaults are IF72's "Fig. 6b" set (p.1250; REFERENCE §2.8); the table with
//! units and ranges is on [`TwoMassSpec`] and in `phonate nodes`.

use phonate_core::element::Element;
use phonate_core::spec::{BuildCtx, BuildElement, Checks, FieldProblem};

use super::mass_model::{FoldParams, FoldSource, MassGlottis, GLOTTIS_PORTS};
use super::gap::GlottalLeak;
use super::orifice::OrificeGeometry;
use crate::noise::NoiseLaw;

/// The two-mass glottis of Ishizaka & Flanagan (1972); see the module docs.
#[phonate_core::node(
    kind = "two_mass",
    summary = "Self-oscillating two-mass vocal folds (Ishizaka-Flanagan 1972) with the glottal flow circuit of Fig. A10.24",
    citation = "Ishizaka & Flanagan (1972) Bell Syst. Tech. J. 51:1233-1268, eqs. (1)-(15); Childers A10.5",
    ports = GLOTTIS_PORTS,
    example = r#"{"two_mass": (tension_q: 1.0, rest_area_cm2: 0.05)}"#
)]
#[derive(Clone, Debug, PartialEq)]
pub struct TwoMassSpec {
    /// lower mass m1 (before Q scaling)
    #[param(unit = "g", range = positive, default = 0.125, varies, typical = between(0.005, 1.0))] // fold masses 0.01 g (Story-Titze 1995, §5) to 0.125 g (IF72, REFERENCE.md §2.8)
    pub mass1_g: f64,
    /// upper mass m2
    #[param(unit = "g", range = positive, default = 0.025, varies, typical = between(0.005, 1.0))] // as m1 (REFERENCE.md §2.8, §5)
    pub mass2_g: f64,
    /// lower-mass thickness d1
    #[param(unit = "cm", range = positive, default = 0.25)]
    pub thickness1_cm: f64,
    /// upper-mass thickness d2
    #[param(unit = "cm", range = positive, default = 0.05)]
    pub thickness2_cm: f64,
    /// effective glottal length l_g
    #[param(unit = "cm", range = positive, default = 1.4)]
    pub length_cm: f64,
    /// lower linear stiffness k1
    #[param(unit = "dyn/cm", range = positive, default = 80_000.0)]
    pub k1_dyn_cm: f64,
    /// upper linear stiffness k2 (k1/10)
    #[param(unit = "dyn/cm", range = positive, default = 8_000.0)]
    pub k2_dyn_cm: f64,
    /// coupling stiffness kc
    #[param(unit = "dyn/cm", range = non_negative, default = 25_000.0)]
    pub kc_dyn_cm: f64,
    /// cubic hardening of spring 1
    #[param(unit = "1/cm^2", range = non_negative, default = 100.0)]
    pub eta_k1_per_cm2: f64,
    /// cubic hardening of spring 2
    #[param(unit = "1/cm^2", range = non_negative, default = 100.0)]
    pub eta_k2_per_cm2: f64,
    /// h_j / k_j of the contact springs
    #[param(unit = "-", range = non_negative, default = 3.0)]
    pub contact_stiffness_ratio: f64,
    /// cubic hardening of contact spring 1
    #[param(unit = "1/cm^2", range = non_negative, default = 500.0)]
    pub eta_h1_per_cm2: f64,
    /// cubic hardening of contact spring 2
    #[param(unit = "1/cm^2", range = non_negative, default = 500.0)]
    pub eta_h2_per_cm2: f64,
    /// damping ratio of m1, open
    #[param(unit = "-", range = non_negative, default = 0.1)]
    pub zeta1_open: f64,
    /// damping ratio of m2, open
    #[param(unit = "-", range = non_negative, default = 0.6)]
    pub zeta2_open: f64,
    /// damping ratio of m1 in contact
    #[param(unit = "-", range = non_negative, default = 1.1)]
    pub zeta1_closed: f64,
    /// damping ratio of m2 in contact
    #[param(unit = "-", range = non_negative, default = 1.6)]
    pub zeta2_closed: f64,
    /// rest (phonation-neutral) area of both masses
    #[param(unit = "cm^2", range = between(-1.0, 1.0), default = 0.05, varies)]
    pub rest_area_cm2: f64,
    /// rest area A_g01 (overrides rest_area_cm2)
    #[param(unit = "cm^2", range = between(-1.0, 1.0), varies)]
    pub rest_area1_cm2: Option<f64>,
    /// rest area A_g02 (overrides rest_area_cm2)
    #[param(unit = "cm^2", range = between(-1.0, 1.0), varies)]
    pub rest_area2_cm2: Option<f64>,
    /// tension Q: m, d divided by Q; k, h multiplied by Q
    #[param(unit = "-", range = between(0.1, 10.0), default = 1.0, varies, typical = between(0.5, 2.5))] // IF72 Fig. 15 spans Q = 0.75-1.5 (REFERENCE.md §2.10)
    pub tension_q: f64,
    /// kc scales as Q^e (1: IF72 p.1259; 2: p.1260)
    #[param(unit = "-", range = between(0.0, 3.0), default = 1.0)]
    pub kc_tension_exponent: f64,
    /// A_1 for the pressure recovery (default: tube at `out`)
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

impl BuildElement for TwoMassSpec {
    fn build_element(&self, ctx: &BuildCtx, checks: Checks) -> Result<Box<dyn Element>, Vec<FieldProblem>> {
        Ok(Box::new(self.build_glottis(ctx, checks)?))
    }
}

impl TwoMassSpec {
    /// Builds the concrete element (Q scaling applied); `c` holds the problems
    /// of the declared ranges ([`TwoMassSpec::param_checks`]).
    pub fn build_glottis(&self, ctx: &BuildCtx, mut c: Checks) -> Result<MassGlottis, Vec<FieldProblem>> {
        let leak = GlottalLeak::build(ctx, &mut c, self.gap_area_cm2, self.gap_length_cm, self.aspiration.as_ref());
        let mut g = MassGlottis::build("two_mass", Box::new(self.clone()), ctx, c, self.tract_inlet_area_cm2)?;
        g.leak = leak;
        Ok(g)
    }
}

impl FoldSource for TwoMassSpec {
    fn set(&mut self, field: &str, value: f64) -> bool {
        match field {
            "tension_q" => self.tension_q = value,
            "rest_area_cm2" => self.rest_area_cm2 = value,
            "rest_area1_cm2" => self.rest_area1_cm2 = Some(value),
            "rest_area2_cm2" => self.rest_area2_cm2 = Some(value),
            "mass1_g" => self.mass1_g = value,
            "mass2_g" => self.mass2_g = value,
            _ => return false,
        }
        true
    }

    fn fold(&self, air: &OrificeGeometry) -> (FoldParams, OrificeGeometry) {
        let q = self.tension_q;
        let params = FoldParams {
            n_masses: 2,
            mass_g: [self.mass1_g / q, self.mass2_g / q],
            thickness_cm: [self.thickness1_cm / q, self.thickness2_cm / q],
            k_dyn_cm: [self.k1_dyn_cm * q, self.k2_dyn_cm * q],
            h_dyn_cm: [self.contact_stiffness_ratio * self.k1_dyn_cm * q, self.contact_stiffness_ratio * self.k2_dyn_cm * q],
            eta_k_per_cm2: [self.eta_k1_per_cm2, self.eta_k2_per_cm2],
            eta_h_per_cm2: [self.eta_h1_per_cm2, self.eta_h2_per_cm2],
            zeta_open: [self.zeta1_open, self.zeta2_open],
            zeta_closed: [self.zeta1_closed, self.zeta2_closed],
            rest_area_cm2: [self.rest_area1_cm2.unwrap_or(self.rest_area_cm2), self.rest_area2_cm2.unwrap_or(self.rest_area_cm2)],
            kc_dyn_cm: self.kc_dyn_cm * q.powf(self.kc_tension_exponent),
            length_cm: self.length_cm,
        };
        let geometry = OrificeGeometry { length_cm: self.length_cm, d1_cm: params.thickness_cm[0], d2_cm: params.thickness_cm[1], ..*air };
        (params, geometry)
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::glottis::mass_model::tests::{check_jacobian, ctx_with_tract};
    use crate::glottis::mass_model::{V1, V2};
    use phonate_core::NodeSpec;

    pub(crate) fn element(spec: &TwoMassSpec) -> MassGlottis {
        let k = phonate_core::PhysicalConstants::default();
        spec.build_glottis(&ctx_with_tract(&k, &[None, Some(5.0)]), spec.param_checks()).expect("valid")
    }

    #[test]
    fn when_differentiating_two_mass_residual_expect_central_differences() {
        let mut g = element(&TwoMassSpec::default());
        // Open, reversed flow, lower edge closed (contact spring active), both flag states.
        let states = [[7845.0, 300.0, 250.0, 0.02, 15.0, -0.005, -8.0], [7000.0, 900.0, -30.0, 0.01, -20.0, 0.03, 5.0], [7845.0, -200.0, 5.0, -0.025, -3.0, 0.004, 12.0]];
        for lag in [false, true] {
            g.lag_areas = lag;
            g.area_step_cm2 = [0.07, 0.03];
            for contact in [[false, false], [true, false], [false, true], [true, true]] {
                g.step_contact = contact;
                for s in &states {
                    check_jacobian(&g, s);
                }
            }
        }
    }

    #[test]
    fn when_static_pressure_no_flow_expect_equilibrium_of_linear_spring() {
        // With U = w = 0 the mean pressures are P_s, and the static balance of the
        // residual is k1 x1 (1 + η x1²) + kc (x1 − x2) = l_g d1 P_s.
        let g = element(&TwoMassSpec::default());
        let s = [1000.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0];
        let l = g.local_load(&s);
        assert!((l.f[V1] + 1.4 * 0.25 * 1000.0).abs() < 1e-9);
        assert!((l.f[V2] + 1.4 * 0.05 * 1000.0).abs() < 1e-9);
    }

    #[test]
    fn when_bad_fields_expect_every_problem_reported() {
        let spec = TwoMassSpec { mass1_g: -1.0, tension_q: 0.0, rest_area_cm2: 5.0, zeta2_open: -0.1, ..Default::default() };
        let k = phonate_core::PhysicalConstants::default();
        let problems = spec.build(&ctx_with_tract(&k, &[None, None])).err().expect("invalid");
        let fields: Vec<_> = problems.iter().filter_map(|p| p.field.clone()).collect();
        for f in ["mass1_g", "tension_q", "rest_area_cm2", "zeta2_open", "tract_inlet_area_cm2"] {
            assert!(fields.iter().any(|x| x == f), "{f} not reported: {fields:?}");
        }
    }

    #[test]
    fn when_tension_q_2_expect_if72_p1259_scaling_and_kc_exponent() {
        // IF72 p.1259: m/Q, d/Q, k·Q, h·Q; kc·Q^e with e = 1 (default) or 2 (p.1260).
        let g = element(&TwoMassSpec { tension_q: 2.0, ..Default::default() });
        let p = &g.params;
        assert_eq!(p.mass_g, [0.0625, 0.0125]);
        assert_eq!(p.thickness_cm, [0.125, 0.025]);
        assert_eq!(p.k_dyn_cm, [160_000.0, 16_000.0]);
        assert_eq!(p.h_dyn_cm, [480_000.0, 48_000.0]);
        assert_eq!(p.kc_dyn_cm, 50_000.0);
        assert_eq!(g.geometry.d1_cm, 0.125);
        let g2 = element(&TwoMassSpec { tension_q: 2.0, kc_tension_exponent: 2.0, ..Default::default() });
        assert_eq!(g2.params.kc_dyn_cm, 100_000.0);
        // Per-mass rest areas override the shared one.
        let g3 = element(&TwoMassSpec { rest_area2_cm2: Some(0.02), ..Default::default() });
        assert_eq!(g3.params.rest_area_cm2, [0.05, 0.02]);
    }
}
