//! The runtime of the mass models of the vocal folds, shared by the two-mass
//! (Ishizaka & Flanagan 1972) and one-mass nodes: the fold parameters after
//! the Q scaling, the intraglottal pressures of IF72 eq. (13), the local
//! residual with its Jacobian and the [`Element`] that stamps it. The
//! equations, the lagging decision and the unknowns are explained in
//! [`super::two_mass`]; the specs and their Q scaling live there and in
//! [`super::one_mass`].

use phonate_core::element::{ParamEffect, ParamUpdate, Element, Entry, LinearStamp, OutputInfo, Quantity, Setup, Unknown, View};
use phonate_core::spec::{BuildCtx, Checks, FieldProblem};
use phonate_core::PortInfo;

use phonate_glottogram::glottogram::DEFAULT_BOUNDARY_CM;
use phonate_glottogram::mass_panels::panel_contact_area_cm2;
use phonate_glottogram::{ContactCorrection, EggParams};

use super::gap::GlottalLeak;
use super::mass_step::{StepTerms, ROW_SLOT};
use super::orifice::{orifice_areas, orifice_terms_for, OrificeAreas, OrificeGeometry};

pub(crate) const GLOTTIS_PORTS: &[PortInfo] = &[
    PortInfo { name: "in", doc: "subglottal side (pressure P_s); positive flow runs in → out", grounded: false },
    PortInfo { name: "out", doc: "tract inlet (pressure P_1, area A_1 from the tube connected here)", grounded: false },
];

/// The tract inlet area A_1 of a mass model: `tract_inlet_area_cm2` when given
/// (checked > 0), else the area of the tube at `out`; None with a problem in `c`.
pub(crate) fn tract_inlet_area(c: &mut Checks, ctx: &BuildCtx, tract_inlet_area_cm2: Option<f64>) -> Option<f64> {
    match tract_inlet_area_cm2 {
        Some(a) => {
            c.positive("tract_inlet_area_cm2", a);
            Some(a)
        }
        None => match ctx.adjacent_area_cm2.get(1).copied().flatten() {
            Some(a) => Some(a),
            None => {
                c.push("tract_inlet_area_cm2", "no tube is connected at `out`: give tract_inlet_area_cm2 (the area A_1 of the pressure recovery)");
                None
            }
        },
    }
}

/// Mechanical parameters of the folds after the Q scaling (one or two masses).
#[derive(Clone, Debug, PartialEq)]
pub struct FoldParams {
    /// 1 (one-mass) or 2 (two-mass).
    pub n_masses: usize,
    pub mass_g: [f64; 2],
    pub thickness_cm: [f64; 2],
    pub k_dyn_cm: [f64; 2],
    pub h_dyn_cm: [f64; 2],
    pub eta_k_per_cm2: [f64; 2],
    pub eta_h_per_cm2: [f64; 2],
    pub zeta_open: [f64; 2],
    pub zeta_closed: [f64; 2],
    pub rest_area_cm2: [f64; 2],
    pub kc_dyn_cm: f64,
    pub length_cm: f64,
}

impl FoldParams {
    /// Displacement at which mass j touches the plane of symmetry, cm.
    pub fn x_min_cm(&self, j: usize) -> f64 {
        -self.rest_area_cm2[j] / (2.0 * self.length_cm)
    }
}

/// A pressure and its partial derivatives with respect to (P_s, U, A1, A2).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PressureTerm {
    pub value: f64,
    pub d_ps: f64,
    pub d_u: f64,
    pub d_a1: f64,
    pub d_a2: f64,
}

/// The resistive (non-inertive) parts of the mean pressures on the lower and
/// upper masses, IF72 eq. (13), open glottis (no closure table), for `ps` = P_s,
/// flow `u` and raw areas `a1`, `a2` (which pass through the smooth positive part
/// of the orifice law). The inertive parts are storage terms, see [`MassGlottis`].
pub fn mass_pressures(g: &OrificeGeometry, ps: f64, u: f64, a1: f64, a2: f64) -> (PressureTerm, PressureTerm) {
    mass_pressures_for(g, &orifice_areas(g, a1, a2), ps, u)
}

/// [`mass_pressures`] from the orifice's area-dependent parts.
pub fn mass_pressures_for(g: &OrificeGeometry, ar: &OrificeAreas, ps: f64, u: f64) -> (PressureTerm, PressureTerm) {
    let rho = g.rho_g_cm3;
    let OrificeAreas { p1, dp1, p2, dp2, rv1, rv2, .. } = *ar;
    let uu = u * u.abs();
    let au = u.abs();
    // Lower mass: entry loss 1.37(ρ/2)U|U|/A1² then half the lower-mass drop.
    let kin1 = 1.37 * 0.5 * rho / (p1 * p1);
    let drop1 = rv1 * u;
    let m1 = PressureTerm {
        value: ps - kin1 * uu - 0.5 * drop1,
        d_ps: 1.0,
        d_u: -2.0 * kin1 * au - 0.5 * rv1,
        // d/dA1: kin1 ∝ A1⁻², rv1 ∝ A1⁻³.
        d_a1: (2.0 * kin1 * uu / p1 + 1.5 * rv1 * u / p1) * dp1,
        d_a2: 0.0,
    };
    // Upper mass: the rest of the lower drop, the area change term and half the upper drop.
    let c12 = 0.5 * rho * (1.0 / (p2 * p2) - 1.0 / (p1 * p1));
    let drop2 = rv2 * u;
    let m2 = PressureTerm {
        value: m1.value - 0.5 * drop1 - c12 * uu - 0.5 * drop2,
        d_ps: 1.0,
        d_u: m1.d_u - 0.5 * rv1 - 2.0 * c12 * au - 0.5 * rv2,
        d_a1: m1.d_a1 + (1.5 * rv1 * u / p1 - rho / (p1 * p1 * p1) * uu) * dp1,
        d_a2: (rho / (p2 * p2 * p2) * uu + 1.5 * rv2 * u / p2) * dp2,
    };
    (m1, m2)
}

/// Local unknown indices of a mass-model glottis.
pub(crate) const IN: usize = 0;
pub(crate) const OUT: usize = 1;
pub(crate) const U: usize = 2;
pub(crate) const X1: usize = 3;
pub(crate) const V1: usize = 4;
pub(crate) const X2: usize = 5;
pub(crate) const V2: usize = 6;
/// Largest local system (two masses).
pub const N_LOCAL: usize = 7;

/// The constant terms of the local model, (row, column, dF, dQ): KCL (U
/// leaves `in` and enters `out`) and the kinematics dx/dt − v = 0 of each
/// mass. The first 2 + 2·n_masses apply.
const LINEAR_TERMS: [(usize, usize, f64, f64); 6] =
    [(IN, U, 1.0, 0.0), (OUT, U, -1.0, 0.0), (X1, X1, 0.0, 1.0), (X1, V1, -1.0, 0.0), (X2, X2, 0.0, 1.0), (X2, V2, -1.0, 0.0)];

/// The rows with nonlinear terms: the flow and the momentum of each mass.
const NONLINEAR_ROWS: [usize; 3] = [U, V1, V2];

/// Residual terms of the element in local (dense) form.
#[derive(Clone, Debug, PartialEq)]
pub struct LocalLoad {
    pub f: [f64; N_LOCAL],
    pub q: [f64; N_LOCAL],
    pub df: [[f64; N_LOCAL]; N_LOCAL],
    pub dq: [[f64; N_LOCAL]; N_LOCAL],
}

/// The fold displacements x_j of the last two accepted steps and the
/// midpoint of the step being solved that they predict,
/// x_j,n+½ = x_j,n + ½ (x_j,n − x_j,n−1) (two_mass.rs, "Explicit decision").
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) struct MidpointPredictor {
    accepted: [f64; 2],
    before: [f64; 2],
}

impl MidpointPredictor {
    pub(crate) fn accept(&mut self, x: [f64; 2]) {
        self.before = self.accepted;
        self.accepted = x;
    }
    pub(crate) fn midpoint(&self) -> [f64; 2] {
        [0, 1].map(|j| self.accepted[j] + 0.5 * (self.accepted[j] - self.before[j]))
    }
}

/// The runtime glottis shared by the two-mass and one-mass nodes.
pub struct MassGlottis {
    pub params: FoldParams,
    pub geometry: OrificeGeometry,
    /// Contact flags of the last accepted step (x_j ≤ x_jmin): the
    /// `contact1`/`contact2` probes.
    pub contact: [bool; 2],
    /// Contact flags of the step being solved, at its predicted midpoint:
    /// they set the damping switch and the closure table (see
    /// [`super::two_mass`], "Explicit decision").
    pub step_contact: [bool; 2],
    /// Raw areas (A_g1, A_g2) the glottal elements use in the step being
    /// solved, at its predicted midpoint, cm².
    pub area_step_cm2: [f64; 2],
    /// Whether the glottal elements use `area_step_cm2` (true) or the areas of
    /// the current iterate (false).
    pub lag_areas: bool,
    /// Predicts the step's midpoint from the last two accepted steps.
    predictor: MidpointPredictor,
    /// The orifice's area-dependent parts at `area_step_cm2` (as the air
    /// sees them, max(A, 0)).
    step_orifice: OrificeAreas,
    /// The rest of what the predicted areas and flags fix (`mass_step.rs`).
    pub(crate) step_terms: StepTerms,
    unknowns: [Unknown; N_LOCAL],
    /// Local (row, col) and handle of each nonlinear entry.
    entries: Vec<(usize, usize, Entry)>,
    /// The same entries by their place in a `mass_step::RowLoad`'s flattened rows.
    row_entries: Vec<(usize, Entry)>,
    /// The entries of the constant terms, with their dF and dQ.
    linear_entries: Vec<(Entry, f64, f64)>,
    kind: &'static str,
    /// The spec's fields, from which a contour's new value re-derives
    /// `params` and `geometry` (None: built without one; nothing varies).
    source: Option<Box<dyn FoldSource>>,
    /// Whether A_1 is the tube's at `out` (so it follows a moving tract's
    /// first area) rather than the node's `tract_inlet_area_cm2`.
    inlet_from_tube: bool,
    /// The posterior gap and aspiration source (`gap.rs`); none by default.
    pub leak: GlottalLeak,
}

/// The spec side of a mass model: its fields, and the Q-scaled fold
/// parameters and orifice geometry they give. A contour sets one field and
/// the element derives everything again, as at build.
pub trait FoldSource: Send {
    /// Sets a field that may follow a contour; false for any other field.
    fn set(&mut self, field: &str, value: f64) -> bool;
    /// The parameters after the Q scaling, and the orifice geometry (the
    /// tract area and the air constants are kept from `geometry`).
    fn fold(&self, geometry: &OrificeGeometry) -> (FoldParams, OrificeGeometry);
}

impl MassGlottis {
    pub fn new(kind: &'static str, params: FoldParams, geometry: OrificeGeometry) -> Self {
        let mut g = MassGlottis {
            params,
            geometry,
            contact: [false; 2],
            step_contact: [false; 2],
            area_step_cm2: [0.0; 2],
            lag_areas: true,
            predictor: MidpointPredictor::default(),
            step_orifice: OrificeAreas::default(),
            step_terms: StepTerms::default(),
            unknowns: [Unknown::GROUND; N_LOCAL],
            entries: Vec::new(),
            row_entries: Vec::new(),
            linear_entries: Vec::new(),
            kind,
            source: None,
            inlet_from_tube: false,
            leak: GlottalLeak::default(),
        };
        g.reset_contact();
        g
    }

    /// The element of a spec whose varying fields may follow contours:
    /// `c` holds the declared-range problems; the tract inlet area (given,
    /// or the tube's at `out`) is checked here, then the spec derives the rest.
    pub fn build(kind: &'static str, source: Box<dyn FoldSource>, ctx: &BuildCtx, mut c: Checks, tract_inlet_area_cm2: Option<f64>) -> Result<Self, Vec<FieldProblem>> {
        let at = tract_inlet_area(&mut c, ctx, tract_inlet_area_cm2);
        c.into_result()?;
        let air = OrificeGeometry { length_cm: 0.0, d1_cm: 0.0, d2_cm: 0.0, tract_area_cm2: at.expect("checked"), rho_g_cm3: ctx.constants.rho_g_cm3, mu_poise: ctx.constants.mu_poise };
        let (params, geometry) = source.fold(&air);
        let mut g = MassGlottis::new(kind, params, geometry);
        g.source = Some(source);
        g.inlet_from_tube = tract_inlet_area_cm2.is_none();
        Ok(g)
    }

    fn reset_contact(&mut self) {
        // At rest x = 0: a rest area ≤ 0 means the folds start pressed together.
        let j2 = if self.params.n_masses == 2 { 1 } else { 0 };
        self.contact = [self.params.rest_area_cm2[0] <= 0.0, self.params.rest_area_cm2[j2] <= 0.0];
        self.predictor = MidpointPredictor::default();
        self.predict_step();
    }

    /// The step's areas and contact flags at its midpoint, from the linear
    /// prediction x_j,n+½ = x_j,n + ½ (x_j,n − x_j,n−1): constant over the
    /// step, a coefficient taken at the midpoint is second-order accurate.
    fn predict_step(&mut self) {
        let x_mid = self.predictor.midpoint();
        let (a1, a2) = self.areas(x_mid[0], x_mid[1]);
        self.area_step_cm2 = [a1, a2];
        let j2 = if self.params.n_masses == 2 { 1 } else { 0 };
        self.step_contact = [x_mid[0] <= self.params.x_min_cm(0), x_mid[1] <= self.params.x_min_cm(j2)];
        let [a1, a2] = self.area_step_cm2.map(|a| if a > 0.0 { a } else { 0.0 });
        self.step_orifice = orifice_areas(&self.geometry, a1, a2);
        self.step_terms = StepTerms::with_orifice(self, self.step_orifice, self.step_contact);
    }

    /// Number of local unknowns (5 for one mass, 7 for two).
    pub fn n_local(&self) -> usize {
        3 + 2 * self.params.n_masses
    }

    fn linear_terms(&self) -> &'static [(usize, usize, f64, f64)] {
        &LINEAR_TERMS[..2 + 2 * self.params.n_masses]
    }

    fn nonlinear_rows(&self) -> &'static [usize] {
        &NONLINEAR_ROWS[..1 + self.params.n_masses]
    }

    /// Raw areas (A_g1, A_g2) and dA/dx for displacements `x`.
    fn areas(&self, x1: f64, x2: f64) -> (f64, f64) {
        let p = &self.params;
        let a1 = p.rest_area_cm2[0] + 2.0 * p.length_cm * x1;
        let a2 = if p.n_masses == 2 { p.rest_area_cm2[1] + 2.0 * p.length_cm * x2 } else { a1 };
        (a1, a2)
    }

    /// Restoring force s_j(x) and its slope.
    pub(crate) fn spring(&self, j: usize, x: f64) -> (f64, f64) {
        let p = &self.params;
        let k = p.k_dyn_cm[j];
        let mut s = k * (x + p.eta_k_per_cm2[j] * x * x * x);
        let mut ds = k * (1.0 + 3.0 * p.eta_k_per_cm2[j] * x * x);
        let y = x - p.x_min_cm(j);
        if y <= 0.0 {
            let h = p.h_dyn_cm[j];
            s += h * (y + p.eta_h_per_cm2[j] * y * y * y);
            ds += h * (1.0 + 3.0 * p.eta_h_per_cm2[j] * y * y);
        }
        (s, ds)
    }

    /// F, Q and their Jacobians at the local state `s` (indexed by IN, OUT, U, …).
    pub fn local_load(&self, s: &[f64; N_LOCAL]) -> LocalLoad {
        let p = &self.params;
        let two = p.n_masses == 2;
        let mut l = LocalLoad { f: [0.0; N_LOCAL], q: [0.0; N_LOCAL], df: [[0.0; N_LOCAL]; N_LOCAL], dq: [[0.0; N_LOCAL]; N_LOCAL] };
        let (ps, p1, u) = (s[IN], s[OUT], s[U]);
        let x1 = s[X1];
        let x2 = if two { s[X2] } else { x1 };
        let (a1_raw, a2_raw) = if self.lag_areas { (self.area_step_cm2[0], self.area_step_cm2[1]) } else { self.areas(x1, x2) };
        // Predicted areas do not depend on this step's displacements.
        let slope = if self.lag_areas { 0.0 } else { 2.0 * p.length_cm };
        // The air sees max(A, 0): beyond contact the flow law stays at its closed
        // value A⁺(0) = ε/2 instead of following A⁺(A) → ε²/(4|A|), whose 1/A⁺³
        // viscous term would reach 1e30 and ruin the conditioning of the step.
        let (a1, da1) = if a1_raw > 0.0 { (a1_raw, slope) } else { (0.0, 0.0) };
        let (a2, da2) = if a2_raw > 0.0 { (a2_raw, slope) } else { (0.0, 0.0) };
        // Columns of A1 and A2 (both x1 for one mass).
        let (c_a1, c_a2) = (X1, if two { X2 } else { X1 });

        // KCL and kinematics; `stamp_linear` stamps the same terms.
        for &(r, c, df, dq) in self.linear_terms() {
            l.f[r] += df * s[c];
            l.df[r][c] += df;
            l.q[r] += dq * s[c];
            l.dq[r][c] += dq;
        }

        // Flow row: Δp(U, A) + d/dt(L(A)·U) − (P_s − P_1) = 0.
        // With predicted areas the area-dependent parts were computed at accept.
        let fresh;
        let ar = if self.step_orifice.a1 == a1 && self.step_orifice.a2 == a2 {
            &self.step_orifice
        } else {
            fresh = orifice_areas(&self.geometry, a1, a2);
            &fresh
        };
        let t = orifice_terms_for(&self.geometry, ar, u);
        l.f[U] = t.dp - ps + p1;
        if !self.leak.is_none() {
            // The aspiration source at the exit, in series with the flow (gap.rs).
            l.f[U] += self.leak.exit_pressure_dyn_cm2();
        }
        l.df[U][U] += t.ddp_du;
        l.df[U][IN] -= 1.0;
        l.df[U][OUT] += 1.0;
        l.df[U][c_a1] += t.ddp_da1 * da1;
        l.df[U][c_a2] += t.ddp_da2 * da2;
        l.q[U] = t.inertance * u;
        l.dq[U][U] += t.inertance;
        l.dq[U][c_a1] += t.dl_da1 * u * da1;
        l.dq[U][c_a2] += t.dl_da2 * u * da2;

        // Inertive parts of the mean pressures: P_m1 ∋ −½ d(L_g1 U)/dt and
        // P_m2 ∋ −d((L_g1 + ½ L_g2) U)/dt, as storage terms (IF72 eq. 13).
        // Coefficients (c1, c2) of L_g1 and L_g2 per mass.
        let inertive = [(0.5, 0.0), (1.0, 0.5)];

        // Driving pressures with the step's closure table.
        let (pm1, pm2) = mass_pressures_for(&self.geometry, ar, ps, u);
        let sub = PressureTerm { value: ps, d_ps: 1.0, ..Default::default() };
        let zero = PressureTerm::default();
        let contact = self.step_contact;
        let open = !contact[0] && (!two || !contact[1]);
        let (f1, f2) = if !two {
            // One mass: the single mass plays the lower mass (its closed row is P_s).
            (if contact[0] { sub } else { pm1 }, zero)
        } else {
            match (contact[0], contact[1]) {
                (false, false) => (pm1, pm2),
                (true, _) => (sub, zero),
                (false, true) => (sub, sub),
            }
        };

        for (j, &(c1, c2)) in inertive.iter().enumerate().take(p.n_masses) {
            let (xr, vr) = if j == 0 { (X1, V1) } else { (X2, V2) };
            let x = s[xr];
            let v = s[vr];
            // Momentum: m dv/dt + r v + s(x) + kc (x − x_other) − l_g d P = 0.
            let m = p.mass_g[j];
            let zeta = if contact[j] { p.zeta_closed[j] } else { p.zeta_open[j] };
            let r = 2.0 * zeta * (m * p.k_dyn_cm[j]).sqrt();
            let (sp, dsp) = self.spring(j, x);
            let force_area = p.length_cm * p.thickness_cm[j];
            let pr = if j == 0 { f1 } else { f2 };
            l.q[vr] = m * v;
            l.dq[vr][vr] = m;
            l.f[vr] = r * v + sp - force_area * pr.value;
            l.df[vr][vr] += r;
            l.df[vr][xr] += dsp;
            if two {
                let (xo, other) = if j == 0 { (X2, s[X2]) } else { (X1, s[X1]) };
                l.f[vr] += p.kc_dyn_cm * (x - other);
                l.df[vr][xr] += p.kc_dyn_cm;
                l.df[vr][xo] -= p.kc_dyn_cm;
            }
            l.df[vr][IN] -= force_area * pr.d_ps;
            l.df[vr][U] -= force_area * pr.d_u;
            l.df[vr][c_a1] -= force_area * pr.d_a1 * da1;
            l.df[vr][c_a2] -= force_area * pr.d_a2 * da2;
            if open {
                // −l_g d_j P_mj ∋ +l_g d_j d/dt[(c1 L_g1 + c2 L_g2) U].
                let li = c1 * t.l_g1 + c2 * t.l_g2;
                l.q[vr] += force_area * li * u;
                l.dq[vr][U] += force_area * li;
                l.dq[vr][c_a1] += force_area * c1 * t.dl_da1 * u * da1;
                l.dq[vr][c_a2] += force_area * c2 * t.dl_da2 * u * da2;
            }
        }
        l
    }

    /// The structurally non-zero (row, col) pairs of the local Jacobian.
    pub(crate) fn pattern(&self) -> Vec<(usize, usize)> {
        let mut v = vec![(IN, U), (OUT, U), (U, U), (U, IN), (U, OUT), (U, X1), (X1, X1), (X1, V1)];
        v.extend([(V1, V1), (V1, X1), (V1, IN), (V1, U)]);
        if self.params.n_masses == 2 {
            v.extend([(U, X2), (X2, X2), (X2, V2), (V1, X2)]);
            v.extend([(V2, V2), (V2, X2), (V2, X1), (V2, IN), (V2, U)]);
        }
        v
    }

    fn state(&self, view: &View) -> [f64; N_LOCAL] {
        let mut s = [0.0; N_LOCAL];
        for (v, &u) in s.iter_mut().zip(&self.unknowns).take(self.n_local()) {
            *v = view.x(u);
        }
        s
    }
}

impl Element for MassGlottis {
    fn set_adjacent_area(&mut self, port: usize, area_cm2: f64) -> ParamEffect {
        // The pressure recovery follows the tract's first area (port `out`).
        if port == 1 && self.inlet_from_tube {
            self.geometry.tract_area_cm2 = area_cm2;
            self.predict_step();
        }
        ParamEffect::Local
    }
    fn set_param(&mut self, u: &ParamUpdate) -> Result<ParamEffect, String> {
        let Some(source) = self.source.as_mut() else { return Err(format!("`{}` cannot follow a contour", u.field())) };
        if !source.set(u.field(), u.scalar()) {
            return Err(format!("`{}` cannot follow a contour", u.field()));
        }
        // Masses, thicknesses and stiffnesses follow at once; the accepted
        // displacements are state, and the step's areas follow from them.
        (self.params, self.geometry) = source.fold(&self.geometry);
        self.predict_step();
        Ok(ParamEffect::Local)
    }

    fn setup(&mut self, s: &mut Setup) {
        self.unknowns[IN] = s.port(0);
        self.unknowns[OUT] = s.port(1);
        self.unknowns[U] = s.unknown("u_glottis", Quantity::Flow);
        self.unknowns[X1] = s.unknown("x1", Quantity::Displacement);
        self.unknowns[V1] = s.unknown("v1", Quantity::Velocity);
        if self.params.n_masses == 2 {
            self.unknowns[X2] = s.unknown("x2", Quantity::Displacement);
            self.unknowns[V2] = s.unknown("v2", Quantity::Velocity);
        }
        self.entries.clear();
        self.row_entries.clear();
        self.linear_entries.clear();
        for (r, c) in self.pattern() {
            let (a, b) = (self.unknowns[r], self.unknowns[c]);
            if let Some(&(_, _, df, dq)) = self.linear_terms().iter().find(|t| (t.0, t.1) == (r, c)) {
                self.linear_entries.push((s.linear_entry(a, b), df, dq));
            } else {
                let e = s.entry(a, b);
                self.entries.push((r, c, e));
                self.row_entries.push((ROW_SLOT[r] * N_LOCAL + c, e));
            }
        }
        self.leak.setup(s, self.unknowns[IN], self.unknowns[OUT]);
    }
    fn stamp_linear(&self, s: &mut LinearStamp) {
        for &(e, df, dq) in &self.linear_entries {
            s.g(e, df);
            s.c(e, dq);
        }
        self.leak.stamp_linear(s);
    }
    fn is_nonlinear(&self) -> bool {
        true
    }
    fn load(&self, ctx: &mut phonate_core::element::Load) {
        let mut s = [0.0; N_LOCAL];
        for (v, &u) in s.iter_mut().zip(&self.unknowns).take(self.n_local()) {
            *v = ctx.x(u);
        }
        if self.lag_areas {
            // The step's predicted areas: the nonlinear rows alone, from the
            // terms computed once per step (`mass_step.rs`), the same values.
            let l = self.lagged_rows(&s);
            for &i in self.nonlinear_rows() {
                ctx.f(self.unknowns[i], l.f[ROW_SLOT[i]]);
                ctx.q(self.unknowns[i], l.q[ROW_SLOT[i]]);
            }
            let (df, dq) = (l.df.as_flattened(), l.dq.as_flattened());
            for &(k, e) in &self.row_entries {
                ctx.df_dq(e, df[k], dq[k]);
            }
            self.leak.load(ctx);
            return;
        }
        let l = self.local_load(&s);
        // The other rows hold only the constant terms, stamped once.
        for &i in self.nonlinear_rows() {
            ctx.f(self.unknowns[i], l.f[i]);
            ctx.q(self.unknowns[i], l.q[i]);
        }
        for &(r, c, e) in &self.entries {
            ctx.df(e, l.df[r][c]);
            ctx.dq(e, l.dq[r][c]);
        }
        self.leak.load(ctx);
    }
    fn accept(&mut self, view: &View) {
        let s = self.state(view);
        let x2 = if self.params.n_masses == 2 { s[X2] } else { s[X1] };
        self.contact = [s[X1] <= self.params.x_min_cm(0), x2 <= self.params.x_min_cm(if self.params.n_masses == 2 { 1 } else { 0 })];
        self.predictor.accept([s[X1], x2]);
        self.predict_step();
        if !self.leak.is_none() {
            let (a1, a2) = self.areas(s[X1], x2);
            self.leak.accept(view, s[U], a1.min(a2));
        }
    }
    fn reset(&mut self) {
        self.reset_contact();
        self.leak.reset();
    }
    fn outputs(&self) -> Vec<OutputInfo> {
        vec![
            OutputInfo::instant("ag1", "cm2"),
            OutputInfo::instant("ag2", "cm2"),
            OutputInfo::instant("min_area", "cm2"),
            OutputInfo::instant("flow", "cm3_s"),
            OutputInfo::instant("x1", "cm"),
            OutputInfo::instant("x2", "cm"),
            OutputInfo::instant("contact1", "flag"),
            OutputInfo::instant("contact2", "flag"),
            OutputInfo::instant("contact_area", "cm2"),
            OutputInfo::instant("egg", "rel"),
            OutputInfo::instant("gap_flow", "cm3_s"),
            OutputInfo::instant("transglottal_pressure", "dyn_cm2"),
        ]
    }
    fn output(&self, idx: usize, view: &View) -> f64 {
        // Each probe reads only the unknowns it needs (several are sampled every step).
        let x = |i: usize| view.x(self.unknowns[i]);
        let x2 = || if self.params.n_masses == 2 { x(X2) } else { x(X1) };
        // Areas as the air sees them: max(A, 0) (the displacement keeps its sign in x1, x2).
        let areas = || self.areas(x(X1), x2());
        match idx {
            0 => areas().0.max(0.0),
            1 => areas().1.max(0.0),
            2 => {
                let (a1, a2) = areas();
                a1.min(a2).max(0.0)
            }
            // The tract receives the membranous and the gap flow.
            3 if self.leak.is_none() => x(U),
            3 => x(U) + self.leak.gap_flow(view),
            4 => x(X1),
            5 => x2(),
            6 => f64::from(u8::from(self.contact[0])),
            7 => f64::from(u8::from(self.contact[1])),
            10 => self.leak.gap_flow(view),
            11 => x(IN) - x(OUT),
            _ => {
                let (a1, a2) = areas();
                // The masses as two panels along the length (Childers A10.5.4), with
                // the ribbon's incompressibility correction and EGG constants.
                let p = &self.params;
                let d2 = if p.n_masses == 2 { p.thickness_cm[1] } else { 0.0 };
                let c = panel_contact_area_cm2(a1, a2, p.length_cm, p.thickness_cm[0], d2, &ContactCorrection::Incompressible { boundary_cm: DEFAULT_BOUNDARY_CM });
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
        let mut m = vec![
            ("model", self.kind.to_string()),
            ("scaled_mass_g", format!("{:?}", &p.mass_g[..p.n_masses])),
            ("scaled_thickness_cm", format!("{:?}", &p.thickness_cm[..p.n_masses])),
            ("scaled_k_dyn_cm", format!("{:?}", &p.k_dyn_cm[..p.n_masses])),
            ("scaled_kc_dyn_cm", format!("{}", p.kc_dyn_cm)),
            ("tract_inlet_area_cm2", format!("{}", self.geometry.tract_area_cm2)),
            ("explicit", "contact flags, damping switch, closure table and glottal-element areas at the step's midpoint, predicted from the last two accepted steps".into()),
        ];
        m.extend(self.leak.metadata());
        m
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::glottis::orifice::orifice_terms;

    pub(crate) fn check_jacobian(g: &MassGlottis, s: &[f64; N_LOCAL]) {
        let n = g.n_local();
        let base = g.local_load(s);
        for c in 0..n {
            let h = 1e-6
                * s[c].abs().max(match c {
                    X1 | X2 => 1e-3,
                    V1 | V2 => 1.0,
                    _ => 1.0,
                });
            let mut sp = *s;
            sp[c] += h;
            let mut sm = *s;
            sm[c] -= h;
            let (lp, lm) = (g.local_load(&sp), g.local_load(&sm));
            for r in 0..n {
                let fd_f = (lp.f[r] - lm.f[r]) / (2.0 * h);
                let fd_q = (lp.q[r] - lm.q[r]) / (2.0 * h);
                // Central differences of smooth terms: relative error ~1e-7 at this step;
                // 1e-5 leaves margin for the cubic springs and 1/A³ viscous terms. The
                // absolute part is the rounding error of the difference quotient
                // (closed glottis: the viscous drop reaches 1e30 dyn/cm²).
                let round = 1e-13 * (lp.f[r].abs().max(lm.f[r].abs()) + lp.q[r].abs().max(lm.q[r].abs())) / h;
                let tol = |a: f64, b: f64| (a - b).abs() <= 1e-5 * a.abs().max(b.abs()) + 1e-9 + round;
                assert!(tol(base.df[r][c], fd_f), "dF[{r}][{c}] analytic {} vs numeric {fd_f} (state {s:?})", base.df[r][c]);
                assert!(tol(base.dq[r][c], fd_q), "dQ[{r}][{c}] analytic {} vs numeric {fd_q}", base.dq[r][c]);
            }
        }
        // Every non-zero is declared in the pattern (entries outside it would be lost).
        let pat = g.pattern();
        for r in 0..n {
            for c in 0..n {
                if base.df[r][c] != 0.0 || base.dq[r][c] != 0.0 {
                    assert!(pat.contains(&(r, c)), "({r},{c}) missing from the pattern");
                }
            }
        }
    }

    pub(crate) fn ctx_with_tract<'a>(k: &'a phonate_core::PhysicalConstants, areas: &'a [Option<f64>]) -> BuildCtx<'a> {
        BuildCtx::new(k, std::path::Path::new("."), 44100.0, "glottis", areas)
    }

    #[test]
    fn when_mass_pressures_summed_expect_orifice_total_drop() {
        // P_22 = P_m2 − ½ R_v2 U and P_22 − P_1 = recovery: the resistive intraglottal
        // pressures must add up to the orifice law (IF72 eqs. 5–8 vs eq. 9).
        let g = OrificeGeometry { length_cm: 1.4, d1_cm: 0.25, d2_cm: 0.05, tract_area_cm2: 5.0, rho_g_cm3: 1.14e-3, mu_poise: 1.86e-4 };
        let (u, a1, a2, ps) = (300.0, 0.07, 0.04, 7845.3);
        let (_, m2) = mass_pressures(&g, ps, u, a1, a2);
        let t = orifice_terms(&g, u, a1, a2);
        let p22 = m2.value - 0.5 * t.r_v2 * u;
        let recovery = t.r_e * u;
        let p1 = p22 - recovery;
        let expected_p1 = ps - t.dp;
        assert!((p1 - expected_p1).abs() < 1e-9 * ps, "{p1} vs {expected_p1}");
    }
}
