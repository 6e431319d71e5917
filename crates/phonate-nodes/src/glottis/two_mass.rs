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
//! **Lagging decision.** Two things are evaluated at the previous accepted
//! step, as IF72 themselves do (glottal elements from previous-sample areas,
//! eq. 18, p.1247):
//! 1. the contact flags (x_j ≤ x_jmin), and with them the damping-ratio switch
//!    and the closure table of the driving pressures;
//! 2. the areas inside the glottal elements (R_c, R_v, R_12, R_e, L_g and the
//!    coefficients of P_m1, P_m2).
//!
//! U, x_j, v_j and the tract pressures remain unknowns of one Newton solve, so
//! the flow responds within the step to the pressures and the masses to the flow;
//! only the area-dependence of the coefficients is one sample (22.7 µs at
//! 44.1 kHz) late. Reason for 2: with current areas, the step in which an edge
//! closes extrapolates R_v ∝ 1/A³ across A = 0; the Newton iterate of U
//! overshoots, R_v·U in P_m becomes ~1e17 dyn/cm² and Newton cycles (observed on
//! `two_mass_a.ron` at 33.7 ms). On `two_mass_schwa.ron`, where both variants
//! run, F0 differs by 0.2% (166.4 vs 166.0 Hz) and the duty ratio by 0.003.
//! The current-area variant stays available as [`MassGlottis::lag_areas`] = false
//! (its Jacobian is tested too). The contact *spring* is not lagged: its force is
//! continuous at x_jmin (only its slope jumps, by h_j ≪ m_j/Δt²), so it is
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
//! # Parameters (defaults: IF72 p.1250, "Fig. 6b" set; REFERENCE §2.8)
//!
//! | field | unit | range | default |
//! |---|---|---|---|
//! | `mass1_g`, `mass2_g` | g | > 0 | 0.125, 0.025 |
//! | `thickness1_cm`, `thickness2_cm` | cm | > 0 | 0.25, 0.05 |
//! | `length_cm` | cm | > 0 | 1.4 |
//! | `k1_dyn_cm`, `k2_dyn_cm` | dyn/cm | > 0 | 80000, 8000 |
//! | `kc_dyn_cm` | dyn/cm | ≥ 0 | 25000 |
//! | `eta_k1_per_cm2`, `eta_k2_per_cm2` | 1/cm² | ≥ 0 | 100, 100 |
//! | `contact_stiffness_ratio` | – | ≥ 0 | 3 (h_j = 3 k_j) |
//! | `eta_h1_per_cm2`, `eta_h2_per_cm2` | 1/cm² | ≥ 0 | 500, 500 |
//! | `zeta1_open`, `zeta2_open` | – | ≥ 0 | 0.1, 0.6 |
//! | `zeta1_closed`, `zeta2_closed` | – | ≥ 0 | 1.1, 1.6 |
//! | `rest_area_cm2` | cm² | −1 to 1 | 0.05 (both masses) |
//! | `rest_area1_cm2`, `rest_area2_cm2` | cm² | −1 to 1 | None (= `rest_area_cm2`) |
//! | `tension_q` | – | 0.1 to 10 | 1 |
//! | `kc_tension_exponent` | – | 0 to 3 | 1 |
//! | `tract_inlet_area_cm2` | cm² | > 0 | None (adjacent tube) |
//!
//! ```ron
//! {"two_mass": (tension_q: 1.0, rest_area_cm2: 0.05)}
//! ```

use phonate_core::element::{Element, Entry, LinearStamp, OutputInfo, Quantity, Setup, Unknown, View};
use phonate_core::spec::{BuildCtx, Checks, FieldProblem};
use phonate_core::{NodeInfo, NodeKind, NodeSpec, ParamInfo, PortInfo};
use serde::{Deserialize, Serialize};

use phonate_glottogram::mass_panels::panel_contact_area_cm2;
use phonate_glottogram::glottogram::DEFAULT_BOUNDARY_CM;
use phonate_glottogram::{ContactCorrection, EggParams};

use super::orifice::{orifice_areas, orifice_terms_for, OrificeAreas, OrificeGeometry};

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
const IN: usize = 0;
const OUT: usize = 1;
const U: usize = 2;
const X1: usize = 3;
const V1: usize = 4;
const X2: usize = 5;
const V2: usize = 6;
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

/// The runtime glottis shared by the two-mass and one-mass nodes.
pub struct MassGlottis {
    pub params: FoldParams,
    pub geometry: OrificeGeometry,
    /// Contact flags of the previous accepted step (lagged, see the module docs).
    pub contact: [bool; 2],
    /// Raw areas (A_g1, A_g2) of the previous accepted step, cm².
    pub area_prev_cm2: [f64; 2],
    /// Whether the glottal elements use the previous step's areas (IF72 eq. 18).
    pub lag_areas: bool,
    /// The orifice's area-dependent parts at the lagged areas (as the air
    /// sees them, max(A, 0)), refreshed with `area_prev_cm2`.
    lagged: OrificeAreas,
    unknowns: [Unknown; N_LOCAL],
    /// Local (row, col) and handle of each nonlinear entry.
    entries: Vec<(usize, usize, Entry)>,
    /// The entries of the constant terms, with their dF and dQ.
    linear_entries: Vec<(Entry, f64, f64)>,
    kind: &'static str,
}

impl MassGlottis {
    pub fn new(kind: &'static str, params: FoldParams, geometry: OrificeGeometry) -> Self {
        let mut g =
            MassGlottis { params, geometry, contact: [false; 2], area_prev_cm2: [0.0; 2], lag_areas: true, lagged: OrificeAreas::default(), unknowns: [Unknown::GROUND; N_LOCAL], entries: Vec::new(), linear_entries: Vec::new(), kind };
        g.reset_contact();
        g
    }

    fn reset_contact(&mut self) {
        // At rest x = 0: a rest area ≤ 0 means the folds start pressed together.
        for j in 0..2 {
            self.contact[j] = self.params.rest_area_cm2[j] <= 0.0;
        }
        self.area_prev_cm2 = if self.params.n_masses == 2 { self.params.rest_area_cm2 } else { [self.params.rest_area_cm2[0]; 2] };
        self.refresh_lagged();
    }

    fn refresh_lagged(&mut self) {
        let [a1, a2] = self.area_prev_cm2.map(|a| if a > 0.0 { a } else { 0.0 });
        self.lagged = orifice_areas(&self.geometry, a1, a2);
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
    fn spring(&self, j: usize, x: f64) -> (f64, f64) {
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
        let (a1_raw, a2_raw) = if self.lag_areas { (self.area_prev_cm2[0], self.area_prev_cm2[1]) } else { self.areas(x1, x2) };
        // Lagged areas do not depend on this step's displacements.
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
        // With lagged areas the area-dependent parts were computed at accept.
        let fresh;
        let ar = if self.lagged.a1 == a1 && self.lagged.a2 == a2 {
            &self.lagged
        } else {
            fresh = orifice_areas(&self.geometry, a1, a2);
            &fresh
        };
        let t = orifice_terms_for(&self.geometry, ar, u);
        l.f[U] = t.dp - ps + p1;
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

        // Driving pressures with the (lagged) closure table.
        let (pm1, pm2) = mass_pressures_for(&self.geometry, ar, ps, u);
        let sub = PressureTerm { value: ps, d_ps: 1.0, ..Default::default() };
        let zero = PressureTerm::default();
        let open = !self.contact[0] && (!two || !self.contact[1]);
        let (f1, f2) = if !two {
            // One mass: the single mass plays the lower mass (its closed row is P_s).
            (if self.contact[0] { sub } else { pm1 }, zero)
        } else {
            match (self.contact[0], self.contact[1]) {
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
            let zeta = if self.contact[j] { p.zeta_closed[j] } else { p.zeta_open[j] };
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
    fn pattern(&self) -> Vec<(usize, usize)> {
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
        self.linear_entries.clear();
        for (r, c) in self.pattern() {
            let (a, b) = (self.unknowns[r], self.unknowns[c]);
            if let Some(&(_, _, df, dq)) = self.linear_terms().iter().find(|t| (t.0, t.1) == (r, c)) {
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
        let mut s = [0.0; N_LOCAL];
        for (v, &u) in s.iter_mut().zip(&self.unknowns).take(self.n_local()) {
            *v = ctx.x(u);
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
    }
    fn accept(&mut self, view: &View) {
        let s = self.state(view);
        let x2 = if self.params.n_masses == 2 { s[X2] } else { s[X1] };
        self.contact = [s[X1] <= self.params.x_min_cm(0), x2 <= self.params.x_min_cm(if self.params.n_masses == 2 { 1 } else { 0 })];
        let (a1, a2) = self.areas(s[X1], x2);
        self.area_prev_cm2 = [a1, a2];
        self.refresh_lagged();
    }
    fn reset(&mut self) {
        self.reset_contact();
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
        ]
    }
    fn output(&self, idx: usize, view: &View) -> f64 {
        let s = self.state(view);
        let x2 = if self.params.n_masses == 2 { s[X2] } else { s[X1] };
        // Areas as the air sees them: max(A, 0) (the displacement keeps its sign in x1, x2).
        let (a1, a2) = self.areas(s[X1], x2);
        match idx {
            0 => a1.max(0.0),
            1 => a2.max(0.0),
            2 => a1.min(a2).max(0.0),
            3 => s[U],
            4 => s[X1],
            5 => x2,
            6 => f64::from(u8::from(self.contact[0])),
            7 => f64::from(u8::from(self.contact[1])),
            _ => {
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
        vec![
            ("model", self.kind.to_string()),
            ("scaled_mass_g", format!("{:?}", &p.mass_g[..p.n_masses])),
            ("scaled_thickness_cm", format!("{:?}", &p.thickness_cm[..p.n_masses])),
            ("scaled_k_dyn_cm", format!("{:?}", &p.k_dyn_cm[..p.n_masses])),
            ("scaled_kc_dyn_cm", format!("{}", p.kc_dyn_cm)),
            ("tract_inlet_area_cm2", format!("{}", self.geometry.tract_area_cm2)),
            ("lagged", "contact flags, damping switch and closure pressure table use the previous accepted step (IF72 eq. 18)".into()),
        ]
    }
}

fn d_mass1() -> f64 {
    0.125
}
fn d_mass2() -> f64 {
    0.025
}
fn d_thick1() -> f64 {
    0.25
}
fn d_thick2() -> f64 {
    0.05
}
fn d_length() -> f64 {
    1.4
}
fn d_k1() -> f64 {
    80_000.0
}
fn d_k2() -> f64 {
    8_000.0
}
fn d_kc() -> f64 {
    25_000.0
}
pub(crate) fn d_eta_k() -> f64 {
    100.0
}
pub(crate) fn d_eta_h() -> f64 {
    500.0
}
pub(crate) fn d_h_ratio() -> f64 {
    3.0
}
fn d_zeta1_open() -> f64 {
    0.1
}
fn d_zeta2_open() -> f64 {
    0.6
}
fn d_zeta1_closed() -> f64 {
    1.1
}
fn d_zeta2_closed() -> f64 {
    1.6
}
pub(crate) fn d_rest_area() -> f64 {
    0.05
}
pub(crate) fn d_q() -> f64 {
    1.0
}

/// The two-mass glottis of Ishizaka & Flanagan (1972); see the module docs.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct TwoMassSpec {
    #[serde(default = "d_mass1")]
    pub mass1_g: f64,
    #[serde(default = "d_mass2")]
    pub mass2_g: f64,
    #[serde(default = "d_thick1")]
    pub thickness1_cm: f64,
    #[serde(default = "d_thick2")]
    pub thickness2_cm: f64,
    #[serde(default = "d_length")]
    pub length_cm: f64,
    #[serde(default = "d_k1")]
    pub k1_dyn_cm: f64,
    #[serde(default = "d_k2")]
    pub k2_dyn_cm: f64,
    #[serde(default = "d_kc")]
    pub kc_dyn_cm: f64,
    #[serde(default = "d_eta_k")]
    pub eta_k1_per_cm2: f64,
    #[serde(default = "d_eta_k")]
    pub eta_k2_per_cm2: f64,
    #[serde(default = "d_h_ratio")]
    pub contact_stiffness_ratio: f64,
    #[serde(default = "d_eta_h")]
    pub eta_h1_per_cm2: f64,
    #[serde(default = "d_eta_h")]
    pub eta_h2_per_cm2: f64,
    #[serde(default = "d_zeta1_open")]
    pub zeta1_open: f64,
    #[serde(default = "d_zeta2_open")]
    pub zeta2_open: f64,
    #[serde(default = "d_zeta1_closed")]
    pub zeta1_closed: f64,
    #[serde(default = "d_zeta2_closed")]
    pub zeta2_closed: f64,
    #[serde(default = "d_rest_area")]
    pub rest_area_cm2: f64,
    #[serde(default)]
    pub rest_area1_cm2: Option<f64>,
    #[serde(default)]
    pub rest_area2_cm2: Option<f64>,
    #[serde(default = "d_q")]
    pub tension_q: f64,
    #[serde(default = "d_q")]
    pub kc_tension_exponent: f64,
    #[serde(default)]
    pub tract_inlet_area_cm2: Option<f64>,
}

impl Default for TwoMassSpec {
    fn default() -> Self {
        TwoMassSpec {
            mass1_g: d_mass1(),
            mass2_g: d_mass2(),
            thickness1_cm: d_thick1(),
            thickness2_cm: d_thick2(),
            length_cm: d_length(),
            k1_dyn_cm: d_k1(),
            k2_dyn_cm: d_k2(),
            kc_dyn_cm: d_kc(),
            eta_k1_per_cm2: d_eta_k(),
            eta_k2_per_cm2: d_eta_k(),
            contact_stiffness_ratio: d_h_ratio(),
            eta_h1_per_cm2: d_eta_h(),
            eta_h2_per_cm2: d_eta_h(),
            zeta1_open: d_zeta1_open(),
            zeta2_open: d_zeta2_open(),
            zeta1_closed: d_zeta1_closed(),
            zeta2_closed: d_zeta2_closed(),
            rest_area_cm2: d_rest_area(),
            rest_area1_cm2: None,
            rest_area2_cm2: None,
            tension_q: d_q(),
            kc_tension_exponent: d_q(),
            tract_inlet_area_cm2: None,
        }
    }
}

pub(crate) const GLOTTIS_PORTS: &[PortInfo] = &[
    PortInfo { name: "in", doc: "subglottal side (pressure P_s); positive flow runs in → out", grounded: false },
    PortInfo { name: "out", doc: "tract inlet (pressure P_1, area A_1 from the tube connected here)", grounded: false },
];

pub fn two_mass_info() -> NodeInfo {
    NodeInfo {
        kind: "two_mass",
        summary: "Self-oscillating two-mass vocal folds (Ishizaka-Flanagan 1972) with the glottal flow circuit of Fig. A10.24",
        citation: "Ishizaka & Flanagan (1972) Bell Syst. Tech. J. 51:1233-1268, eqs. (1)-(15); Childers A10.5",
        ports: GLOTTIS_PORTS,
        ports_conduct: true,
        params: &[
            ParamInfo { name: "mass1_g", unit: "g", range: "> 0", default: "0.125", doc: "lower mass m1 (before Q scaling)" },
            ParamInfo { name: "mass2_g", unit: "g", range: "> 0", default: "0.025", doc: "upper mass m2" },
            ParamInfo { name: "thickness1_cm", unit: "cm", range: "> 0", default: "0.25", doc: "lower-mass thickness d1" },
            ParamInfo { name: "thickness2_cm", unit: "cm", range: "> 0", default: "0.05", doc: "upper-mass thickness d2" },
            ParamInfo { name: "length_cm", unit: "cm", range: "> 0", default: "1.4", doc: "effective glottal length l_g" },
            ParamInfo { name: "k1_dyn_cm", unit: "dyn/cm", range: "> 0", default: "80000", doc: "lower linear stiffness k1" },
            ParamInfo { name: "k2_dyn_cm", unit: "dyn/cm", range: "> 0", default: "8000", doc: "upper linear stiffness k2 (k1/10)" },
            ParamInfo { name: "kc_dyn_cm", unit: "dyn/cm", range: ">= 0", default: "25000", doc: "coupling stiffness kc" },
            ParamInfo { name: "eta_k1_per_cm2", unit: "1/cm^2", range: ">= 0", default: "100", doc: "cubic hardening of spring 1" },
            ParamInfo { name: "eta_k2_per_cm2", unit: "1/cm^2", range: ">= 0", default: "100", doc: "cubic hardening of spring 2" },
            ParamInfo { name: "contact_stiffness_ratio", unit: "-", range: ">= 0", default: "3", doc: "h_j / k_j of the contact springs" },
            ParamInfo { name: "eta_h1_per_cm2", unit: "1/cm^2", range: ">= 0", default: "500", doc: "cubic hardening of contact spring 1" },
            ParamInfo { name: "eta_h2_per_cm2", unit: "1/cm^2", range: ">= 0", default: "500", doc: "cubic hardening of contact spring 2" },
            ParamInfo { name: "zeta1_open", unit: "-", range: ">= 0", default: "0.1", doc: "damping ratio of m1, open" },
            ParamInfo { name: "zeta2_open", unit: "-", range: ">= 0", default: "0.6", doc: "damping ratio of m2, open" },
            ParamInfo { name: "zeta1_closed", unit: "-", range: ">= 0", default: "1.1", doc: "damping ratio of m1 in contact" },
            ParamInfo { name: "zeta2_closed", unit: "-", range: ">= 0", default: "1.6", doc: "damping ratio of m2 in contact" },
            ParamInfo { name: "rest_area_cm2", unit: "cm^2", range: "-1 to 1", default: "0.05", doc: "rest (phonation-neutral) area of both masses" },
            ParamInfo { name: "rest_area1_cm2", unit: "cm^2", range: "-1 to 1", default: "None", doc: "rest area A_g01 (overrides rest_area_cm2)" },
            ParamInfo { name: "rest_area2_cm2", unit: "cm^2", range: "-1 to 1", default: "None", doc: "rest area A_g02 (overrides rest_area_cm2)" },
            ParamInfo { name: "tension_q", unit: "-", range: "0.1 to 10", default: "1", doc: "tension Q: m, d divided by Q; k, h multiplied by Q" },
            ParamInfo { name: "kc_tension_exponent", unit: "-", range: "0 to 3", default: "1", doc: "kc scales as Q^e (1: IF72 p.1259; 2: p.1260)" },
            ParamInfo { name: "tract_inlet_area_cm2", unit: "cm^2", range: "> 0", default: "None", doc: "A_1 for the pressure recovery (default: tube at `out`)" },
        ],
        example: r#"{"two_mass": (tension_q: 1.0, rest_area_cm2: 0.05)}"#,
        set_replaces: &[],
    }
}
phonate_core::inventory::submit! { NodeKind { info: two_mass_info } }

/// Checks shared by the mass models; returns the tract inlet area.
pub(crate) fn check_common(c: &mut Checks, ctx: &BuildCtx, tension_q: f64, tract_inlet_area_cm2: Option<f64>) -> Option<f64> {
    c.range("tension_q", tension_q, 0.1, 10.0);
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

#[typetag::serde(name = "two_mass")]
impl NodeSpec for TwoMassSpec {
    fn info(&self) -> NodeInfo {
        two_mass_info()
    }
    fn build(&self, ctx: &BuildCtx) -> Result<Box<dyn Element>, Vec<FieldProblem>> {
        Ok(Box::new(self.build_glottis(ctx)?))
    }
}

impl TwoMassSpec {
    /// Validates every field and builds the concrete element (Q scaling applied).
    pub fn build_glottis(&self, ctx: &BuildCtx) -> Result<MassGlottis, Vec<FieldProblem>> {
        let mut c = Checks::default();
        c.positive("mass1_g", self.mass1_g);
        c.positive("mass2_g", self.mass2_g);
        c.positive("thickness1_cm", self.thickness1_cm);
        c.positive("thickness2_cm", self.thickness2_cm);
        c.positive("length_cm", self.length_cm);
        c.positive("k1_dyn_cm", self.k1_dyn_cm);
        c.positive("k2_dyn_cm", self.k2_dyn_cm);
        c.non_negative("kc_dyn_cm", self.kc_dyn_cm);
        for (n, v) in [
            ("eta_k1_per_cm2", self.eta_k1_per_cm2),
            ("eta_k2_per_cm2", self.eta_k2_per_cm2),
            ("contact_stiffness_ratio", self.contact_stiffness_ratio),
            ("eta_h1_per_cm2", self.eta_h1_per_cm2),
            ("eta_h2_per_cm2", self.eta_h2_per_cm2),
            ("zeta1_open", self.zeta1_open),
            ("zeta2_open", self.zeta2_open),
            ("zeta1_closed", self.zeta1_closed),
            ("zeta2_closed", self.zeta2_closed),
        ] {
            c.non_negative(n, v);
        }
        c.range("rest_area_cm2", self.rest_area_cm2, -1.0, 1.0);
        if let Some(a) = self.rest_area1_cm2 {
            c.range("rest_area1_cm2", a, -1.0, 1.0);
        }
        if let Some(a) = self.rest_area2_cm2 {
            c.range("rest_area2_cm2", a, -1.0, 1.0);
        }
        c.range("kc_tension_exponent", self.kc_tension_exponent, 0.0, 3.0);
        let at = check_common(&mut c, ctx, self.tension_q, self.tract_inlet_area_cm2);
        c.into_result()?;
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
        let geometry = OrificeGeometry {
            length_cm: self.length_cm,
            d1_cm: params.thickness_cm[0],
            d2_cm: params.thickness_cm[1],
            tract_area_cm2: at.expect("checked"),
            rho_g_cm3: ctx.constants.rho_g_cm3,
            mu_poise: ctx.constants.mu_poise,
        };
        Ok(MassGlottis::new("two_mass", params, geometry))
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

    pub(crate) fn element(spec: &TwoMassSpec) -> MassGlottis {
        let k = phonate_core::PhysicalConstants::default();
        spec.build_glottis(&ctx_with_tract(&k, &[None, Some(5.0)])).expect("valid")
    }

    #[test]
    fn when_differentiating_two_mass_residual_expect_central_differences() {
        let mut g = element(&TwoMassSpec::default());
        // Open, reversed flow, lower edge closed (contact spring active), both flag states.
        let states = [[7845.0, 300.0, 250.0, 0.02, 15.0, -0.005, -8.0], [7000.0, 900.0, -30.0, 0.01, -20.0, 0.03, 5.0], [7845.0, -200.0, 5.0, -0.025, -3.0, 0.004, 12.0]];
        for lag in [false, true] {
            g.lag_areas = lag;
            g.area_prev_cm2 = [0.07, 0.03];
            for contact in [[false, false], [true, false], [false, true], [true, true]] {
                g.contact = contact;
                for s in &states {
                    check_jacobian(&g, s);
                }
            }
        }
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
