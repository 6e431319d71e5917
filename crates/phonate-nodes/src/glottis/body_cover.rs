//! The body-cover model of the vocal folds, Story & Titze (1995), *JASA*
//! 97(2):1249–1260 (REFERENCE §5), with the muscle-activation rules of Titze
//! & Story (2002) ([`super::body_cover_rules`]), solved in the same implicit
//! step as the tract.
//!
//! # Equations
//!
//! One fold (bilateral symmetry). Lower (1) and upper (2) cover masses ride on
//! one body mass b; x is measured from the prephonatory position, whose half
//! widths are ξ0j (ST95 eqs. 1–11):
//!
//! ```text
//! m_j x_j'' = −k_j[(x_j − x_b) + η (x_j − x_b)³] − d_j (x_j' − x_b') − k_c (x_j − x_k) − F_col,j + L T_j P_j
//! m_b x_b'' = −k_b[x_b + η x_b³] − d_b x_b' + Σ_j {k_j[(x_j − x_b) + η (x_j − x_b)³] + d_j (x_j' − x_b')}
//! F_col,j  = h_j[z_j + η_col z_j³]  when z_j = ξ0j + x_j ≤ 0,  h_j = 3 k_j
//! d_j = 2 (ζ_j + Δζ·contact_j) sqrt(m_j k_j),   d_b = 2 ζ_b sqrt(m_b k_b)
//! A_gj = 2 L (ξ0j + x_j)
//! ```
//!
//! η = 100 cm⁻², η_col = 500 cm⁻², h = 3k are the ST95 values (as a-TBCM codes
//! them); ζ = 0.1 / 0.6 / 0.1 are LeTalker's `rules_consconv.m` values and the
//! contact increment Δζ = 1.0 is a-TBCM's (the ST95 notes are inconsistent,
//! REFERENCE §5 ⚠).
//!
//! **Flow and driving pressures.** `driving_pressures` and `flow_law` choose
//! between two published laws. `IshizakaFlanagan1972` (the default for both)
//! is the orifice law of [`super::orifice`] and the mean pressures of IF72
//! eq. (13) with the closure table of [`super::two_mass`]
//! (`mass_model::mass_pressures_for`), with d1 = z_n and d2 = T − z_n: shared
//! code with the two-mass node. `Titze2002` is Titze's (2002) appendix as
//! LeTalker and pyLeTalker code it ([`super::titze2002`]): the force table with
//! the nodal, detachment and contact points, and the quasi-steady flow through
//! the smaller of the two areas with pressure recovery (no inertance). Its
//! forces depend on P_s and P_e (the `in` and `out` pressures), its geometry
//! is that of the step's midpoint. With both set to `Titze2002`,
//! `eta_per_cm2: 0`, `contact_stiffness_ratio: 0` and `contact_zeta_increment: 0`
//! the node is LeTalker's linear three-mass model (`eom_3m.m`), which is how
//! `graphs/body_cover_letalker.ron` reproduces pyLeTalker.
//!
//! **Explicit decision** (the same as the two-mass node, see there for why):
//! the contact flags, the areas inside the glottal elements and the Titze
//! (2002) geometry are those of the step's midpoint,
//! x_j,n+½ = x_j,n + ½(x_j,n − x_j,n−1). The collision
//! springs are evaluated at the current iterate (continuous force).
//!
//! # Parameters
//!
//! `rules: TitzeStory2002(act, ata, alc)` (the default, at pyLeTalker's
//! activations 0.2 / 0.2 / 0.5) derives the length, the thicknesses (z_n and
//! T − z_n), the masses and the stiffnesses; giving any of those fields as
//! well is an error. `rules: Explicit` takes them all from the fields. The
//! prephonatory half widths are inputs in both cases, as in LeTalker's
//! "constant convergence" rules (default pyLeTalker's x0 = [0.011, 0.010] cm).

use phonate_core::element::{ContourPoint, Element, Entry, LinearStamp, OutputInfo, ParamEffect, ParamUpdate, Quantity, Setup, Unknown, View};
use phonate_core::spec::{BuildCtx, BuildElement, Checks, FieldProblem};

use phonate_glottogram::glottogram::DEFAULT_BOUNDARY_CM;
use phonate_glottogram::mass_panels::panel_contact_area_cm2;
use phonate_glottogram::{ContactCorrection, EggParams};

pub use super::body_cover_rules::BodyCoverRules;
use super::body_cover_rules::{contour_point, titze_story_2002};
use super::mass_model::{mass_pressures_for, tract_inlet_area, MidpointPredictor, PressureTerm, GLOTTIS_PORTS};
use super::orifice::{orifice_areas, orifice_terms_for, OrificeAreas, OrificeGeometry};
pub use super::titze2002::AeroLaw;
use super::titze2002::{titze_forces, titze_kinetic_coefficient, TitzeForces, TitzeGeometry, CLOSED_AREA_CM2};

/// The body-cover glottis of Story & Titze (1995); see the module docs.
#[phonate_core::node(
    kind = "body_cover",
    summary = "Self-oscillating three-mass body-cover vocal folds (Story-Titze 1995) driven by muscle activations (Titze-Story 2002)",
    citation = "Story & Titze (1995) JASA 97:1249-1260, eqs. (1)-(11); Titze & Story (2002) JASA 112:1064-1076 (as coded in LeTalker 1.22)",
    ports = GLOTTIS_PORTS,
    example = r#"{"body_cover": (rules: TitzeStory2002(act: 0.2, ata: 0.2, alc: 0.5))}"#
)]
#[derive(Clone, Debug, PartialEq)]
pub struct BodyCoverSpec {
    /// source of the masses, stiffnesses and geometry; under TitzeStory2002
    /// the activations may follow a contour (points `TitzeStory2002(act: …, ata: …, alc: …)`)
    #[param(unit = "-", range = "TitzeStory2002(act, ata, alc) | Explicit", default, default_text = "TitzeStory2002(act: 0.2, ata: 0.2, alc: 0.5)", varies)]
    pub rules: BodyCoverRules,
    /// lower cover mass m1 (Explicit only)
    #[param(unit = "g", range = positive, default_text = "from rules")]
    pub mass1_g: Option<f64>,
    /// upper cover mass m2 (Explicit only)
    #[param(unit = "g", range = positive, default_text = "from rules")]
    pub mass2_g: Option<f64>,
    /// body mass m_b (Explicit only)
    #[param(unit = "g", range = positive, default_text = "from rules")]
    pub mass_body_g: Option<f64>,
    /// lower cover stiffness k1 (Explicit only)
    #[param(unit = "dyn/cm", range = positive, default_text = "from rules")]
    pub k1_dyn_cm: Option<f64>,
    /// upper cover stiffness k2 (Explicit only)
    #[param(unit = "dyn/cm", range = positive, default_text = "from rules")]
    pub k2_dyn_cm: Option<f64>,
    /// body stiffness k_b (Explicit only)
    #[param(unit = "dyn/cm", range = positive, default_text = "from rules")]
    pub k_body_dyn_cm: Option<f64>,
    /// cover coupling stiffness k_c (Explicit only)
    #[param(unit = "dyn/cm", range = non_negative, default_text = "from rules")]
    pub kc_dyn_cm: Option<f64>,
    /// lower-mass thickness T1 = z_n (Explicit only)
    #[param(unit = "cm", range = positive, default_text = "from rules")]
    pub thickness1_cm: Option<f64>,
    /// upper-mass thickness T2 = T − z_n (Explicit only)
    #[param(unit = "cm", range = positive, default_text = "from rules")]
    pub thickness2_cm: Option<f64>,
    /// glottal length L (Explicit only)
    #[param(unit = "cm", range = positive, default_text = "from rules")]
    pub length_cm: Option<f64>,
    /// prephonatory half width of the lower mass ξ01
    #[param(unit = "cm", range = between(-1.0, 1.0), default = 0.011, varies)]
    pub rest_half_width1_cm: f64,
    /// prephonatory half width of the upper mass ξ02
    #[param(unit = "cm", range = between(-1.0, 1.0), default = 0.010, varies)]
    pub rest_half_width2_cm: f64,
    /// damping ratio of the lower mass
    #[param(unit = "-", range = non_negative, default = 0.1)]
    pub zeta1: f64,
    /// damping ratio of the upper mass
    #[param(unit = "-", range = non_negative, default = 0.6)]
    pub zeta2: f64,
    /// damping ratio of the body
    #[param(unit = "-", range = non_negative, default = 0.1)]
    pub zeta_body: f64,
    /// added to ζ1, ζ2 while that mass is in contact
    #[param(unit = "-", range = non_negative, default = 1.0)]
    pub contact_zeta_increment: f64,
    /// cubic hardening η of every tissue spring
    #[param(unit = "1/cm^2", range = non_negative, default = 100.0)]
    pub eta_per_cm2: f64,
    /// h_j / k_j of the collision springs
    #[param(unit = "-", range = non_negative, default = 3.0)]
    pub contact_stiffness_ratio: f64,
    /// cubic hardening of the collision springs
    #[param(unit = "1/cm^2", range = non_negative, default = 500.0)]
    pub eta_contact_per_cm2: f64,
    /// law of the pressures that drive the cover masses
    #[param(unit = "-", range = "IshizakaFlanagan1972 | Titze2002", default, default_text = "IshizakaFlanagan1972")]
    pub driving_pressures: AeroLaw,
    /// law of the glottal flow
    #[param(unit = "-", range = "IshizakaFlanagan1972 | Titze2002", default, default_text = "IshizakaFlanagan1972")]
    pub flow_law: AeroLaw,
    /// A_1 for the pressure recovery (default: tube at `out`)
    #[param(unit = "cm^2", range = "> 0")]
    pub tract_inlet_area_cm2: Option<f64>,
}

/// Mechanical parameters after the rules (index 0 lower, 1 upper, 2 body).
#[derive(Clone, Debug, PartialEq)]
pub struct BodyCoverParams {
    pub mass_g: [f64; 3],
    pub k_dyn_cm: [f64; 3],
    pub kc_dyn_cm: f64,
    pub thickness_cm: [f64; 2],
    pub length_cm: f64,
    pub zeta: [f64; 3],
    pub contact_zeta_increment: f64,
    pub eta_per_cm2: f64,
    pub contact_stiffness_ratio: f64,
    pub eta_contact_per_cm2: f64,
    pub rest_half_width_cm: [f64; 2],
    pub driving_pressures: AeroLaw,
    pub flow_law: AeroLaw,
}

/// The derived fields, in the order of [`BodyCoverSpec::derived`].
const DERIVED: [&str; 10] = ["mass1_g", "mass2_g", "mass_body_g", "k1_dyn_cm", "k2_dyn_cm", "k_body_dyn_cm", "kc_dyn_cm", "thickness1_cm", "thickness2_cm", "length_cm"];

impl BodyCoverSpec {
    fn derived(&self) -> [Option<f64>; 10] {
        [self.mass1_g, self.mass2_g, self.mass_body_g, self.k1_dyn_cm, self.k2_dyn_cm, self.k_body_dyn_cm, self.kc_dyn_cm, self.thickness1_cm, self.thickness2_cm, self.length_cm]
    }

    /// The activations' range and the rules/fields exclusivity, into `c`.
    fn check_rules(&self, c: &mut Checks) {
        match &self.rules {
            BodyCoverRules::TitzeStory2002 { act, ata, alc } => {
                for (name, v) in [("act", *act), ("ata", *ata), ("alc", *alc)] {
                    if !(v.is_finite() && (0.0..=1.0).contains(&v)) {
                        c.push("rules", format!("TitzeStory2002 {name} must be between 0 and 1, got {v}"));
                    }
                }
                for (name, v) in DERIVED.iter().zip(self.derived()) {
                    if v.is_some() {
                        c.push(name, "is derived by rules: TitzeStory2002; give rules: Explicit to set it");
                    }
                }
            }
            BodyCoverRules::Explicit => {
                for (name, v) in DERIVED.iter().zip(self.derived()) {
                    if v.is_none() {
                        c.push(name, "required with rules: Explicit");
                    }
                }
            }
        }
    }

    /// The parameters (the spec is checked).
    pub fn params(&self) -> BodyCoverParams {
        let v = match &self.rules {
            BodyCoverRules::TitzeStory2002 { act, ata, alc } => {
                let r = titze_story_2002(*act, *ata, *alc);
                [r.m1_g, r.m2_g, r.mb_g, r.k1_dyn_cm, r.k2_dyn_cm, r.kb_dyn_cm, r.kc_dyn_cm, r.zn_cm, r.thickness_cm - r.zn_cm, r.length_cm]
            }
            BodyCoverRules::Explicit => self.derived().map(|x| x.unwrap_or(f64::NAN)),
        };
        BodyCoverParams {
            mass_g: [v[0], v[1], v[2]],
            k_dyn_cm: [v[3], v[4], v[5]],
            kc_dyn_cm: v[6],
            thickness_cm: [v[7], v[8]],
            length_cm: v[9],
            zeta: [self.zeta1, self.zeta2, self.zeta_body],
            contact_zeta_increment: self.contact_zeta_increment,
            eta_per_cm2: self.eta_per_cm2,
            contact_stiffness_ratio: self.contact_stiffness_ratio,
            eta_contact_per_cm2: self.eta_contact_per_cm2,
            rest_half_width_cm: [self.rest_half_width1_cm, self.rest_half_width2_cm],
            driving_pressures: self.driving_pressures,
            flow_law: self.flow_law,
        }
    }

    /// Builds the concrete element; `c` holds the declared-range problems.
    pub fn build_glottis(&self, ctx: &BuildCtx, mut c: Checks) -> Result<BodyCover, Vec<FieldProblem>> {
        self.check_rules(&mut c);
        let at = tract_inlet_area(&mut c, ctx, self.tract_inlet_area_cm2);
        c.into_result()?;
        let air = OrificeGeometry { length_cm: 0.0, d1_cm: 0.0, d2_cm: 0.0, tract_area_cm2: at.expect("checked"), rho_g_cm3: ctx.constants.rho_g_cm3, mu_poise: ctx.constants.mu_poise };
        Ok(BodyCover::new(self.clone(), air))
    }
}

impl BuildElement for BodyCoverSpec {
    fn build_element(&self, ctx: &BuildCtx, checks: Checks) -> Result<Box<dyn Element>, Vec<FieldProblem>> {
        Ok(Box::new(self.build_glottis(ctx, checks)?))
    }
}

/// Local unknown indices.
const IN: usize = 0;
const OUT: usize = 1;
const U: usize = 2;
const X1: usize = 3;
const V1: usize = 4;
const X2: usize = 5;
const V2: usize = 6;
const XB: usize = 7;
const VB: usize = 8;
const N: usize = 9;

/// Constant terms (row, column, dF, dQ): KCL and the kinematics dx/dt − v = 0.
const LINEAR_TERMS: [(usize, usize, f64, f64); 8] =
    [(IN, U, 1.0, 0.0), (OUT, U, -1.0, 0.0), (X1, X1, 0.0, 1.0), (X1, V1, -1.0, 0.0), (X2, X2, 0.0, 1.0), (X2, V2, -1.0, 0.0), (XB, XB, 0.0, 1.0), (XB, VB, -1.0, 0.0)];
const NONLINEAR_ROWS: [usize; 4] = [U, V1, V2, VB];

/// Residual terms in local (dense) form.
#[derive(Clone, Debug, PartialEq)]
pub struct LocalLoad {
    pub f: [f64; N],
    pub q: [f64; N],
    pub df: [[f64; N]; N],
    pub dq: [[f64; N]; N],
}

/// The runtime body-cover glottis.
pub struct BodyCover {
    pub params: BodyCoverParams,
    pub geometry: OrificeGeometry,
    /// Contact flags of the last accepted step (the `contact1`/`contact2` probes).
    pub contact: [bool; 2],
    /// Contact flags of the step being solved, at its predicted midpoint.
    pub step_contact: [bool; 2],
    /// Raw areas the glottal elements use in the step being solved, cm².
    pub area_step_cm2: [f64; 2],
    /// Predicts the step's midpoint from the last two accepted steps.
    predictor: MidpointPredictor,
    step_orifice: OrificeAreas,
    /// Titze (2002) forces at the step's midpoint, as coefficients of (P_s, P_e).
    step_forces: TitzeForces,
    /// Titze (2002) kinetic coefficient k at the step's midpoint (ΔP = k·U|U|); None: closed.
    step_titze_k: Option<f64>,
    unknowns: [Unknown; N],
    entries: Vec<(usize, usize, Entry)>,
    linear_entries: Vec<(Entry, f64, f64)>,
    spec: BodyCoverSpec,
}

impl BodyCover {
    fn new(spec: BodyCoverSpec, air: OrificeGeometry) -> Self {
        let params = spec.params();
        let geometry = OrificeGeometry { length_cm: params.length_cm, d1_cm: params.thickness_cm[0], d2_cm: params.thickness_cm[1], ..air };
        let mut g = BodyCover {
            params,
            geometry,
            contact: [false; 2],
            step_contact: [false; 2],
            area_step_cm2: [0.0; 2],
            predictor: MidpointPredictor::default(),
            step_orifice: OrificeAreas::default(),
            step_forces: TitzeForces::default(),
            step_titze_k: None,
            unknowns: [Unknown::GROUND; N],
            entries: Vec::new(),
            linear_entries: Vec::new(),
            spec,
        };
        g.reset_contact();
        g
    }

    fn reset_contact(&mut self) {
        self.predictor = MidpointPredictor::default();
        self.contact = self.params.rest_half_width_cm.map(|w| w <= 0.0);
        self.predict_step();
    }

    /// Areas and contact flags at the step's predicted midpoint (see two_mass).
    fn predict_step(&mut self) {
        let x_mid = self.predictor.midpoint();
        self.area_step_cm2 = [0, 1].map(|j| self.area(j, x_mid[j]));
        self.step_contact = self.area_step_cm2.map(|a| a <= 0.0);
        let [a1, a2] = self.area_step_cm2.map(|a| a.max(0.0));
        self.step_orifice = orifice_areas(&self.geometry, a1, a2);
        let p = &self.params;
        let g = &self.geometry;
        let tg = TitzeGeometry { length_cm: p.length_cm, thickness_cm: p.thickness_cm[0] + p.thickness_cm[1], nodal_point_cm: p.thickness_cm[0], tract_area_cm2: g.tract_area_cm2 };
        self.step_forces = titze_forces(&tg, p.rest_half_width_cm[0] + x_mid[0], p.rest_half_width_cm[1] + x_mid[1]);
        // Titze's a_g = min(a1, a2); at or below pyLeTalker's closed area δ no
        // flow (pyLeTalker's floor a_g = δ passes δ·sqrt(2ΔP/ρ) ≈ 4e-4 cm³/s).
        let ag = self.area_step_cm2[0].min(self.area_step_cm2[1]);
        self.step_titze_k = (ag > CLOSED_AREA_CM2).then(|| titze_kinetic_coefficient(g.rho_g_cm3, ag, g.tract_area_cm2));
    }

    /// Raw area 2 L (ξ0j + x) of cover mass j, cm².
    fn area(&self, j: usize, x: f64) -> f64 {
        2.0 * self.params.length_cm * (self.params.rest_half_width_cm[j] + x)
    }

    /// F, Q and their Jacobians at the local state `s`.
    pub fn local_load(&self, s: &[f64; N]) -> LocalLoad {
        let p = &self.params;
        let mut l = LocalLoad { f: [0.0; N], q: [0.0; N], df: [[0.0; N]; N], dq: [[0.0; N]; N] };
        let (ps, p1, u) = (s[IN], s[OUT], s[U]);
        for &(r, c, df, dq) in &LINEAR_TERMS {
            l.f[r] += df * s[c];
            l.df[r][c] += df;
            l.q[r] += dq * s[c];
            l.dq[r][c] += dq;
        }
        // Flow row: Δp(U, A) + d/dt(L(A)·U) − (P_s − P_1) = 0 at the step's areas.
        let ar = &self.step_orifice;
        let t = orifice_terms_for(&self.geometry, ar, u);
        if p.flow_law == AeroLaw::Titze2002 {
            // Quasi-steady Bernoulli with recovery, no inertance (Titze 2002);
            // closed, the row is U = 0 (in dyn/cm² per cm³/s, the scale is arbitrary).
            if let Some(k) = self.step_titze_k {
                l.f[U] = k * u * u.abs() - ps + p1;
                l.df[U][U] += 2.0 * k * u.abs();
                l.df[U][IN] -= 1.0;
                l.df[U][OUT] += 1.0;
            } else {
                l.f[U] = u;
                l.df[U][U] += 1.0;
            }
        } else {
            l.df[U][IN] -= 1.0;
            l.df[U][OUT] += 1.0;
            l.f[U] = t.dp - ps + p1;
            l.df[U][U] += t.ddp_du;
            l.q[U] = t.inertance * u;
            l.dq[U][U] += t.inertance;
        }

        // Driving pressures with the two-mass closure table (IF72 eq. 14).
        let (pm1, pm2) = mass_pressures_for(&self.geometry, ar, ps, u);
        let sub = PressureTerm { value: ps, d_ps: 1.0, ..Default::default() };
        let contact = self.step_contact;
        let (f1, f2) = match (contact[0], contact[1]) {
            (false, false) => (pm1, pm2),
            (true, _) => (sub, PressureTerm::default()),
            (false, true) => (sub, sub),
        };
        let open = !contact[0] && !contact[1];
        let titze = p.driving_pressures == AeroLaw::Titze2002;
        // Inertive parts of P_m1, P_m2 as storage terms (coefficients of L_g1, L_g2).
        let inertive = [(0.5, 0.0), (1.0, 0.5)];
        let (xb, vb) = (s[XB], s[VB]);
        let eta = p.eta_per_cm2;
        for j in 0..2 {
            let (xr, vr, xo) = if j == 0 { (X1, V1, X2) } else { (X2, V2, X1) };
            let (x, v) = (s[xr], s[vr]);
            let (m, k) = (p.mass_g[j], p.k_dyn_cm[j]);
            let zeta = p.zeta[j] + if contact[j] { p.contact_zeta_increment } else { 0.0 };
            let d = 2.0 * zeta * (m * k).sqrt();
            // Tissue spring to the body and its slope.
            let y = x - xb;
            let (sk, dsk) = (k * (y + eta * y * y * y), k * (1.0 + 3.0 * eta * y * y));
            // Collision spring beyond the midline.
            let z = p.rest_half_width_cm[j] + x;
            let (col, dcol) = if z <= 0.0 {
                let h = p.contact_stiffness_ratio * k;
                let ec = p.eta_contact_per_cm2;
                (h * (z + ec * z * z * z), h * (1.0 + 3.0 * ec * z * z))
            } else {
                (0.0, 0.0)
            };
            l.q[vr] = m * v;
            l.dq[vr][vr] = m;
            l.f[vr] = d * (v - vb) + sk + p.kc_dyn_cm * (x - s[xo]) + col;
            l.df[vr][vr] += d;
            l.df[vr][VB] -= d;
            l.df[vr][xr] += dsk + p.kc_dyn_cm + dcol;
            l.df[vr][XB] -= dsk;
            l.df[vr][xo] -= p.kc_dyn_cm;
            let fa = p.length_cm * p.thickness_cm[j];
            if titze {
                let c = if j == 0 { self.step_forces.lower } else { self.step_forces.upper };
                l.f[vr] -= c[0] * ps + c[1] * p1;
                l.df[vr][IN] -= c[0];
                l.df[vr][OUT] -= c[1];
            } else {
                let pr = if j == 0 { f1 } else { f2 };
                l.f[vr] -= fa * pr.value;
                l.df[vr][IN] -= fa * pr.d_ps;
                l.df[vr][U] -= fa * pr.d_u;
            }
            if open && !titze {
                let (c1, c2) = inertive[j];
                let li = c1 * t.l_g1 + c2 * t.l_g2;
                l.q[vr] += fa * li * u;
                l.dq[vr][U] += fa * li;
            }
            // The reaction on the body.
            l.f[VB] -= sk + d * (v - vb);
            l.df[VB][XB] += dsk;
            l.df[VB][xr] -= dsk;
            l.df[VB][VB] += d;
            l.df[VB][vr] -= d;
        }
        let (mb, kb) = (p.mass_g[2], p.k_dyn_cm[2]);
        let db = 2.0 * p.zeta[2] * (mb * kb).sqrt();
        l.q[VB] = mb * vb;
        l.dq[VB][VB] = mb;
        l.f[VB] += db * vb + kb * (xb + eta * xb * xb * xb);
        l.df[VB][VB] += db;
        l.df[VB][XB] += kb * (1.0 + 3.0 * eta * xb * xb);
        l
    }

    /// The structurally non-zero (row, col) pairs of the local Jacobian.
    fn pattern(&self) -> Vec<(usize, usize)> {
        let mut v: Vec<(usize, usize)> = LINEAR_TERMS.iter().map(|t| (t.0, t.1)).collect();
        v.extend([(U, U), (U, IN), (U, OUT)]);
        for (xr, vr, xo) in [(X1, V1, X2), (X2, V2, X1)] {
            v.extend([(vr, vr), (vr, VB), (vr, xr), (vr, XB), (vr, xo), (vr, IN), (vr, U), (VB, xr), (VB, vr)]);
            // Titze's forces depend on P_e; the Ishizaka-Flanagan pattern stays as it was.
            if self.params.driving_pressures == AeroLaw::Titze2002 {
                v.push((vr, OUT));
            }
        }
        v.extend([(VB, VB), (VB, XB)]);
        v
    }

    fn state(&self, view: &View) -> [f64; N] {
        self.unknowns.map(|u| view.x(u))
    }
}

impl Element for BodyCover {
    fn contour_point(&self, field: &str, point: ContourPoint) -> Result<Vec<f64>, String> {
        contour_point(&self.spec.rules, field, point)
    }
    fn set_param(&mut self, u: &ParamUpdate) -> Result<ParamEffect, String> {
        match (u.field(), u.value()) {
            ("rest_half_width1_cm", _) => self.spec.rest_half_width1_cm = u.scalar(),
            ("rest_half_width2_cm", _) => self.spec.rest_half_width2_cm = u.scalar(),
            ("rules", &[act, ata, alc]) => self.spec.rules = BodyCoverRules::TitzeStory2002 { act, ata, alc },
            (f, _) => return Err(format!("`{f}` cannot follow a contour")),
        }
        // Re-derive as at build; the accepted displacements are state.
        self.params = self.spec.params();
        self.predict_step();
        Ok(ParamEffect::Local)
    }
    fn setup(&mut self, s: &mut Setup) {
        self.unknowns[IN] = s.port(0);
        self.unknowns[OUT] = s.port(1);
        self.unknowns[U] = s.unknown("u_glottis", Quantity::Flow);
        for (i, name) in [(X1, "x1"), (X2, "x2"), (XB, "xb")] {
            self.unknowns[i] = s.unknown(name, Quantity::Displacement);
        }
        for (i, name) in [(V1, "v1"), (V2, "v2"), (VB, "vb")] {
            self.unknowns[i] = s.unknown(name, Quantity::Velocity);
        }
        self.entries.clear();
        self.linear_entries.clear();
        for (r, c) in self.pattern() {
            let (a, b) = (self.unknowns[r], self.unknowns[c]);
            if let Some(&(_, _, df, dq)) = LINEAR_TERMS.iter().find(|t| (t.0, t.1) == (r, c)) {
                self.linear_entries.push((s.linear_entry(a, b), df, dq));
            } else {
                self.entries.push((r, c, s.entry(a, b)));
            }
        }
    }
    fn stamp_linear(&self, s: &mut LinearStamp) {
        for &(e, df, dq) in &self.linear_entries {
            s.g(e, df);
            s.c(e, dq);
        }
    }
    fn is_nonlinear(&self) -> bool {
        true
    }
    fn load(&self, ctx: &mut phonate_core::element::Load) {
        let s = self.unknowns.map(|u| ctx.x(u));
        let l = self.local_load(&s);
        for &i in &NONLINEAR_ROWS {
            ctx.f(self.unknowns[i], l.f[i]);
            ctx.q(self.unknowns[i], l.q[i]);
        }
        for &(r, c, e) in &self.entries {
            ctx.df(e, l.df[r][c]);
            ctx.dq(e, l.dq[r][c]);
        }
    }
    fn accept(&mut self, view: &View) {
        let s = self.state(view);
        self.contact = [self.area(0, s[X1]) <= 0.0, self.area(1, s[X2]) <= 0.0];
        self.predictor.accept([s[X1], s[X2]]);
        self.predict_step();
    }
    fn reset(&mut self) {
        self.reset_contact();
    }
    fn outputs(&self) -> Vec<OutputInfo> {
        ["ag1", "ag2", "min_area"].into_iter().map(|n| OutputInfo::instant(n, "cm2")).chain([OutputInfo::instant("flow", "cm3_s")])
            .chain(["x1", "x2"].map(|n| OutputInfo::instant(n, "cm")))
            .chain(["contact1", "contact2"].map(|n| OutputInfo::instant(n, "flag")))
            .chain([OutputInfo::instant("contact_area", "cm2"), OutputInfo::instant("egg", "rel"), OutputInfo::instant("xb", "cm")])
            .collect()
    }
    fn output(&self, idx: usize, view: &View) -> f64 {
        let s = self.state(view);
        let (a1, a2) = (self.area(0, s[X1]), self.area(1, s[X2]));
        match idx {
            0 => a1.max(0.0),
            1 => a2.max(0.0),
            2 => a1.min(a2).max(0.0),
            3 => s[U],
            4 => s[X1],
            5 => s[X2],
            6 => f64::from(u8::from(self.contact[0])),
            7 => f64::from(u8::from(self.contact[1])),
            10 => s[XB],
            _ => {
                // The cover masses as two panels along the length (Childers A10.5.4).
                let p = &self.params;
                let c = panel_contact_area_cm2(a1, a2, p.length_cm, p.thickness_cm[0], p.thickness_cm[1], &ContactCorrection::Incompressible { boundary_cm: DEFAULT_BOUNDARY_CM });
                if idx == 8 {
                    c
                } else {
                    EggParams::default().egg(c)
                }
            }
        }
    }
    fn metadata(&self) -> Vec<(&'static str, String)> {
        let p = &self.params;
        vec![
            ("model", "body_cover".to_string()),
            ("mass_g", format!("{:?}", p.mass_g)),
            ("k_dyn_cm", format!("{:?}", p.k_dyn_cm)),
            ("kc_dyn_cm", format!("{}", p.kc_dyn_cm)),
            ("thickness_cm", format!("{:?}", p.thickness_cm)),
            ("length_cm", format!("{}", p.length_cm)),
            ("tract_inlet_area_cm2", format!("{}", self.geometry.tract_area_cm2)),
            ("explicit", "contact flags, damping switch, closure table and glottal-element areas at the step's midpoint, predicted from the last two accepted steps".into()),
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::glottis::mass_model::tests::ctx_with_tract;
    use phonate_core::NodeSpec;

    fn element(spec: &BodyCoverSpec) -> BodyCover {
        let k = phonate_core::PhysicalConstants::default();
        spec.build_glottis(&ctx_with_tract(&k, &[None, Some(5.0)]), spec.param_checks()).expect("valid")
    }

    fn check_jacobian(g: &BodyCover, s: &[f64; N]) {
        let base = g.local_load(s);
        let pat = g.pattern();
        for c in 0..N {
            let scale = if matches!(c, X1 | X2 | XB) { 1e-3 } else { 1.0 };
            let h = 1e-6 * s[c].abs().max(scale);
            let (mut sp, mut sm) = (*s, *s);
            sp[c] += h;
            sm[c] -= h;
            let (lp, lm) = (g.local_load(&sp), g.local_load(&sm));
            for r in 0..N {
                let fd_f = (lp.f[r] - lm.f[r]) / (2.0 * h);
                let fd_q = (lp.q[r] - lm.q[r]) / (2.0 * h);
                // Central differences of smooth terms have a relative error ~1e-7 at this
                // step; 1e-5 leaves margin for the cubic springs. The absolute part is the
                // rounding error of the difference quotient.
                let round = 1e-13 * (lp.f[r].abs().max(lm.f[r].abs()) + lp.q[r].abs().max(lm.q[r].abs())) / h;
                let tol = |a: f64, b: f64| (a - b).abs() <= 1e-5 * a.abs().max(b.abs()) + 1e-9 + round;
                assert!(tol(base.df[r][c], fd_f), "dF[{r}][{c}] analytic {} vs numeric {fd_f} (state {s:?})", base.df[r][c]);
                assert!(tol(base.dq[r][c], fd_q), "dQ[{r}][{c}] analytic {} vs numeric {fd_q}", base.dq[r][c]);
                if base.df[r][c] != 0.0 || base.dq[r][c] != 0.0 {
                    assert!(pat.contains(&(r, c)), "({r},{c}) missing from the pattern");
                }
            }
        }
    }

    #[test]
    fn when_differentiating_body_cover_residual_expect_central_differences() {
        for (driving_pressures, flow_law) in [(AeroLaw::IshizakaFlanagan1972, AeroLaw::IshizakaFlanagan1972), (AeroLaw::Titze2002, AeroLaw::Titze2002), (AeroLaw::Titze2002, AeroLaw::IshizakaFlanagan1972)] {
            check_jacobian_states(&mut element(&BodyCoverSpec { driving_pressures, flow_law, ..Default::default() }));
        }
    }

    fn check_jacobian_states(g: &mut BodyCover) {
        // Open with forward and reversed flow, and both masses past the midline
        // (collision springs active); every contact-flag state of the step.
        let states = [
            [7845.0, 300.0, 250.0, 0.02, 15.0, -0.005, -8.0, 0.004, 3.0],
            [7000.0, 900.0, -30.0, 0.01, -20.0, 0.03, 5.0, -0.01, -2.0],
            [7845.0, -200.0, 5.0, -0.025, -3.0, -0.02, 12.0, 0.002, 0.5],
        ];
        for contact in [[false, false], [true, false], [false, true], [true, true]] {
            g.step_contact = contact;
            for s in &states {
                check_jacobian(g, s);
            }
        }
        // A closed Titze (2002) glottis: the flow row is U = 0.
        g.step_titze_k = None;
        for s in &states {
            check_jacobian(g, s);
        }
    }

    #[test]
    fn when_static_pressure_no_flow_expect_hand_balance_of_three_springs() {
        // U = 0, P_s = 1000 on open folds: each cover mass carries L·T_j·P_s, the
        // body carries both. With the cover at x_j = x_b + y_j the body row
        // reduces to k_b x_b(1 + η x_b²) − Σ k_j y_j(1 + η y_j²) (hand algebra).
        let g = element(&BodyCoverSpec::default());
        let p = g.params.clone();
        let s = [1000.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0];
        let l = g.local_load(&s);
        assert!((l.f[V1] + p.length_cm * p.thickness_cm[0] * 1000.0).abs() < 1e-9);
        assert!((l.f[V2] + p.length_cm * p.thickness_cm[1] * 1000.0).abs() < 1e-9);
        let s = [0.0, 0.0, 0.0, 0.003, 0.0, 0.003, 0.0, 0.001, 0.0];
        let l = g.local_load(&s);
        let spring = |k: f64, y: f64| k * (y + 100.0 * y * y * y);
        let want = spring(p.k_dyn_cm[2], 0.001) - spring(p.k_dyn_cm[0], 0.002) - spring(p.k_dyn_cm[1], 0.002);
        assert!((l.f[VB] - want).abs() < 1e-9 * want.abs().max(1.0), "{} vs {want}", l.f[VB]);
    }

    #[test]
    fn when_rules_default_expect_pyletalker_default_rule_values_in_params() {
        // pyLeTalker's default activations 0.2/0.2/0.5: the second row of
        // ts2002_rules_testvectors.csv (m1 0.0599001 g, k_b 165564 dyn/cm, L 1.568 cm).
        let g = element(&BodyCoverSpec::default());
        assert!((g.params.mass_g[0] - 0.0599001).abs() < 5e-8);
        assert!((g.params.k_dyn_cm[2] - 165564.0).abs() < 0.5);
        assert!((g.geometry.length_cm - 1.568).abs() < 1e-12);
    }

    #[test]
    fn when_bad_activation_or_conflicting_fields_expect_every_problem_reported() {
        let k = phonate_core::PhysicalConstants::default();
        let ctx = ctx_with_tract(&k, &[None, Some(5.0)]);
        let spec = BodyCoverSpec { rules: BodyCoverRules::TitzeStory2002 { act: 1.2, ata: -0.1, alc: 0.5 }, mass1_g: Some(0.1), ..Default::default() };
        let problems = spec.build(&ctx).err().expect("invalid");
        let text: Vec<String> = problems.iter().map(|p| format!("{:?}", p)).collect();
        assert!(text.iter().any(|t| t.contains("act must be between 0 and 1, got 1.2")), "{text:?}");
        assert!(text.iter().any(|t| t.contains("ata must be between 0 and 1, got -0.1")), "{text:?}");
        assert!(problems.iter().any(|p| p.field.as_deref() == Some("mass1_g")), "{text:?}");
        let explicit = BodyCoverSpec { rules: BodyCoverRules::Explicit, ..Default::default() };
        let problems = explicit.build(&ctx).err().expect("invalid");
        for f in DERIVED {
            assert!(problems.iter().any(|p| p.field.as_deref() == Some(f)), "{f} not reported");
        }
    }
}
