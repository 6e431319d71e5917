//! The ribbon (kinematic) glottis: the Childers–Wu ribbon model (Childers
//! App. A10.6, Fig. A10.30) or Titze's (1984) four-parameter model (Fig. A10.20)
//! prescribes the fold motion; its minimum glottal area (A10.7.1.4) drives the
//! flow through the same glottal orifice impedance as the two-mass model
//! (Ishizaka & Flanagan 1972; [`super::orifice`]), coupled to the tract.
//!
//! The kinematics and glottograms live in `phonate-glottogram`; this node only
//! turns the area into a flow branch of the circuit.

use std::cell::Cell;
use std::f64::consts::PI;

use phonate_core::element::{ParamEffect, ParamUpdate, Element, Entry, Load, LinearStamp, OutputInfo, Quantity, Setup, Unknown, View};
use phonate_core::spec::{BuildCtx, BuildElement, Checks, FieldProblem};
use phonate_core::PortInfo;
use phonate_glottogram::glottogram::GridEvaluator;
use phonate_glottogram::{areas_at, AreasAt, ContactCorrection, EggParams, FoldDisplacement, FoldKinematics, Grid, RibbonParams, TitzeParams};
use serde::{Deserialize, Serialize};

use super::gap::GlottalLeak;
use super::orifice::{orifice_terms, positive_area, OrificeGeometry};
use crate::noise::NoiseLaw;
use crate::sources::PhaseClock;

/// Area below which the flow row is scaled by (A/A_ref)³, cm² (a tenth of a
/// typical open glottis).
const ROW_SCALE_AREA_CM2: f64 = 0.01;

/// Which displacement function moves the folds.
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub enum RibbonVariant {
    /// Childers–Wu, Fig. A10.30: uses `phi_v_rad`, `phi_h_rad`, `phi_m_rad`.
    #[default]
    ChildersWu,
    /// Titze (1984, 1989), Fig. A10.20: bulging quotient `qb` and phase quotient
    /// `qp` (vertical phase 2π·qp); no horizontal or adjustment phase.
    Titze1984 { qb: f64, qp: f64 },
}

/// Kinematic glottis between `in` (trachea side) and `out` (tract inlet).
///
/// Displacement (Childers–Wu, Fig. A10.30; the sin(πy/L) factor of the figure is
/// kept, see `phonate_glottogram::RibbonParams`):
///
/// ```text
/// ξ(y,z,t) = ξm(1 − y/L)(Qa + Qs − Qs z/T) + ξm sin(πy/L) sin(2πft − φv z/T − φh y/L − φm)
/// ```
///
/// Flow. With the minimum area A(t) = A_min(t) of A10.7.1.4 (the area "relevant
/// for glottal airflow") taken as both the entry and the exit area of the IF72
/// orifice, with d1 = d2 = T/2 (so the viscous and inertive lengths add to the
/// fold thickness) and l_g = L, the volume velocity U (cm³/s, positive from `in`
/// to `out`) obeys
///
/// ```text
/// p_in − p_out = Δp(U, A(t), A(t)) + L_g(A(t))·dU/dt
/// ```
///
/// with Δp the kinetic and viscous drop and L_g = ρ(d1 + d2)/A of
/// `orifice_terms`. With A1 = A2 the kinetic part is van den Berg's
/// (ρ/2)U|U|·[1.37 − 2N(1 − N)]/A², N = A/A_tract. The inertance multiplies dU/dt
/// (IF72 p.1241), not d(L_g U)/dt: a flux storage term Q = L_g(t)U would add a
/// spurious U·dL_g/dt, which is huge at closure. So the node has a second
/// unknown w = dU/dt with the linear row w − dU/dt = 0 (F = w, Q = −U); the flow
/// row is then algebraic, Δp(U, A) + L_g(A)·w − p_in + p_out = 0, and A(t) is a
/// known function of time, so only ∂/∂U and ∂/∂w enter the Jacobian.
///
/// Every physical field may follow a contour; the kinematics, contact, EGG
/// constants and orifice are re-derived from the spec with the new value.
/// A changing f advances the phase 2π∫f dt ([`crate::sources::PhaseClock`]),
/// so the fold motion keeps its shape through a glide. Fixed for the run: the
/// grid (`n_length`, `n_depth`: a resolution, not physics), `variant` and
/// `incompressible_contact` (choices of form), and the Titze1984 `qb`, `qp`
/// (they live inside `variant`, which a contour cannot address).
///
/// Outputs: `flow` (cm³/s), `projected_area`, `min_area`, `contact_area` (cm²,
/// A10.7.1.3, A10.7.1.4, A10.7.2.1 with the A10.7.2.2 correction when
/// `incompressible_contact`), `egg` (k1/(c + k2), dimensionless, A10.7.3.1).
#[phonate_core::node(
    kind = "ribbon_glottis",
    summary = "Kinematic (ribbon) glottis: prescribed fold motion, minimum area drives the IF72 orifice flow; area, contact and EGG outputs",
    citation = "Childers App. A10.6-A10.7 (Fig. A10.30, eqs. A10.7.1.3-A10.7.3.1); Titze (1984); Ishizaka & Flanagan (1972) orifice",
    ports = &[
        PortInfo { name: "in", doc: "subglottal (trachea) side; flow U leaves here", grounded: false },
        PortInfo { name: "out", doc: "supraglottal side (tract inlet); flow U enters here", grounded: false },
    ],
    example = r#"{"ribbon_glottis": (f0_hz: 120.0, xi_m_cm: 0.1, qa: 0.0, qs: 0.5, phi_v_rad: 1.5708, phi_h_rad: 0.5236, phi_m_rad: 0.7854, length_cm: 1.4, thickness_cm: 0.3, tract_area_cm2: 2.0, gap_area_cm2: 0.01)}"#,
    // `--set glottis.variant=Titze1984(qb: …, qp: …)` on a Childers–Wu graph
    // removes the φ fields Titze's model refuses (its vertical phase is 2π·qp).
    set_replaces = &[("variant", &["phi_v_rad", "phi_h_rad", "phi_m_rad"])]
)]
#[derive(Clone, Debug, PartialEq)]
pub struct RibbonGlottisSpec {
    // Every range is checked by `glottograph` (the glottogram crate's own
    // checks, which `phonate fit` runs without a circuit), so all are text here.
    /// vibration frequency f
    #[param(unit = "Hz", range = "> 0", varies)]
    pub f0_hz: f64,
    /// maximum excursion amplitude ξm
    #[param(unit = "cm", range = "> 0", varies)]
    pub xi_m_cm: f64,
    /// abduction quotient ξ02/ξm
    #[param(unit = "-", range = "finite (typ. -0.5 to 2)", varies)]
    pub qa: f64,
    /// shape quotient (ξ01 - ξ02)/ξm
    #[param(unit = "-", range = "finite (typ. -1 to 3)", varies)]
    pub qs: f64,
    /// vertical phase delay φv
    #[param(unit = "rad", range = "finite", default_text = "required for ChildersWu", varies)]
    pub phi_v_rad: Option<f64>,
    /// horizontal (posterior-to-anterior) phase delay φh
    #[param(unit = "rad", range = "finite", default_text = "required for ChildersWu", varies)]
    pub phi_h_rad: Option<f64>,
    /// adjustment phasing φm (A10.6.3)
    #[param(unit = "rad", range = "finite", default_text = "π/4 for ChildersWu", varies)]
    pub phi_m_rad: Option<f64>,
    /// glottal length L (also the orifice l_g)
    #[param(unit = "cm", range = "> 0", varies)]
    pub length_cm: f64,
    /// fold thickness T (orifice d1 = d2 = T/2)
    #[param(unit = "cm", range = "> 0", varies)]
    pub thickness_cm: f64,
    /// displacement function (Fig. A10.30 or A10.20)
    #[param(unit = "-", range = "ChildersWu | Titze1984(qb, qp)", default, default_text = "ChildersWu")]
    pub variant: RibbonVariant,
    /// M ducts along the length
    #[param(unit = "-", range = ">= 1", default = 40)]
    pub n_length: usize,
    /// N levels through the depth
    #[param(unit = "-", range = ">= 2", default = 20)]
    pub n_depth: usize,
    /// A10.7.2.2 contact thickness correction
    #[param(unit = "-", range = "bool", default = true)]
    pub incompressible_contact: bool,
    /// lateral tissue boundary x0 from the midline (A10.7.2.2)
    #[param(unit = "cm", range = "> 0", default = phonate_glottogram::glottogram::DEFAULT_BOUNDARY_CM, default_text = "0.1", varies)]
    pub tissue_boundary_cm: f64,
    /// EGG scale k1 (A10.7.3.1)
    #[param(unit = "cm^2", range = "> 0", default = 1.0, varies)]
    pub egg_k1_cm2: f64,
    /// EGG shunt k2 (A10.7.3.1)
    #[param(unit = "cm^2", range = "> 0", default = 1.0, varies)]
    pub egg_k2_cm2: f64,
    /// tract inlet area A_t (pressure recovery)
    #[param(unit = "cm^2", range = "> 0", default_text = "area of the tube at out", varies)]
    pub tract_area_cm2: Option<f64>,
    /// posterior glottal gap: a parallel leak area beside the folds (0: none)
    #[param(unit = "cm^2", range = non_negative, default = 0.0, typical = between(0.0, 0.3))] // chink areas 0-0.25 cm² (data/glottal_leak_areas.csv)
    pub gap_area_cm2: f64,
    /// length T of the gap duct along the flow
    #[param(unit = "cm", range = positive, default = 0.3)]
    pub gap_length_cm: f64,
    /// aspiration noise at the glottal exit: the turbulence_noise law, each field defaulting to that node's (2e-5, 1700, 4000 Hz, seed 1)
    #[param(unit = "-", range = "None | (gain_dyn_cm2, critical_reynolds, cutoff_hz, seed)")]
    pub aspiration: Option<NoiseLaw>,
}

impl RibbonGlottisSpec {
    /// The kinematics, grid, contact model and EGG constants, or every problem.
    pub fn glottograph(&self) -> Result<(FoldKinematics, Grid, ContactCorrection, EggParams), Vec<FieldProblem>> {
        let mut c = Checks::default();
        let kin = match &self.variant {
            RibbonVariant::ChildersWu => {
                for (name, v) in [("phi_v_rad", self.phi_v_rad), ("phi_h_rad", self.phi_h_rad)] {
                    if v.is_none() {
                        c.push(name, "required for variant ChildersWu");
                    }
                }
                let p = RibbonParams {
                    f0_hz: self.f0_hz,
                    xi_m_cm: self.xi_m_cm,
                    qa: self.qa,
                    qs: self.qs,
                    phi_v_rad: self.phi_v_rad.unwrap_or(0.0),
                    phi_h_rad: self.phi_h_rad.unwrap_or(0.0),
                    phi_m_rad: self.phi_m_rad.unwrap_or(PI / 4.0),
                    length_cm: self.length_cm,
                    thickness_cm: self.thickness_cm,
                };
                for q in p.problems() {
                    c.push(q.field, q.message);
                }
                FoldKinematics::ChildersWu(p)
            }
            RibbonVariant::Titze1984 { qb, qp } => {
                for (name, v) in [("phi_v_rad", self.phi_v_rad), ("phi_h_rad", self.phi_h_rad), ("phi_m_rad", self.phi_m_rad)] {
                    if v.is_some() {
                        c.push(name, "not used by variant Titze1984 (its vertical phase is 2π·qp); remove it");
                    }
                }
                let p = TitzeParams { f0_hz: self.f0_hz, xi_m_cm: self.xi_m_cm, qa: self.qa, qs: self.qs, qb: *qb, qp: *qp, length_cm: self.length_cm, thickness_cm: self.thickness_cm };
                for q in p.problems() {
                    let field = if q.field == "qb" || q.field == "qp" { "variant" } else { q.field };
                    c.push(field, format!("{}: {}", q.field, q.message));
                }
                FoldKinematics::Titze1984(p)
            }
        };
        let grid = Grid { n_length: self.n_length, n_depth: self.n_depth };
        for q in grid.problems() {
            c.push(q.field, q.message);
        }
        let contact = if self.incompressible_contact { ContactCorrection::Incompressible { boundary_cm: self.tissue_boundary_cm } } else { ContactCorrection::None };
        c.positive("tissue_boundary_cm", self.tissue_boundary_cm);
        let egg = EggParams { k1_cm2: self.egg_k1_cm2, k2_cm2: self.egg_k2_cm2 };
        for q in egg.problems() {
            c.push(q.field, q.message);
        }
        c.into_result()?;
        Ok((kin, grid, contact, egg))
    }
}

impl BuildElement for RibbonGlottisSpec {
    fn build_element(&self, ctx: &BuildCtx, checks: Checks) -> Result<Box<dyn Element>, Vec<FieldProblem>> {
        let mut leak_checks = Checks::default();
        let leak = GlottalLeak::build(ctx, &mut leak_checks, self.gap_area_cm2, self.gap_length_cm, self.aspiration.as_ref());
        let mut problems = checks.problems;
        problems.extend(leak_checks.problems);
        if let Err(p) = self.glottograph() {
            problems.extend(p);
        }
        let tract_area = match (self.tract_area_cm2, ctx.adjacent_area_cm2.get(1).copied().flatten()) {
            (Some(a), _) => {
                if !(a.is_finite() && a > 0.0) {
                    problems.push(FieldProblem::field("tract_area_cm2", format!("must be finite and > 0, got {a}")));
                }
                a
            }
            (None, Some(a)) => a,
            (None, None) => {
                problems.push(FieldProblem::field("tract_area_cm2", "no tube is connected to `out`; give the tract inlet area"));
                f64::NAN
            }
        };
        if !problems.is_empty() {
            return Err(problems);
        }
        let derived = Derived::from_spec(self, tract_area, ctx.constants.rho_g_cm3, ctx.constants.mu_poise)?;
        let clock = PhaseClock::new(self.f0_hz, 1.0 / ctx.sample_rate_hz);
        Ok(Box::new(RibbonGlottis {
            built: (self.clone(), clock.clone()),
            spec: self.clone(),
            adjacent_area_cm2: tract_area,
            clock,
            d: derived,
            p_in: Unknown::GROUND,
            p_out: Unknown::GROUND,
            u: Unknown::GROUND,
            w: Unknown::GROUND,
            e: None,
            cache: Cell::new((f64::NAN, AreasAt::default())),
            leak,
        }))
    }
}

/// What the element derives from its spec (again after each contour change).
struct Derived {
    kin: FoldKinematics,
    grid: Grid,
    contact: ContactCorrection,
    egg: EggParams,
    geometry: OrificeGeometry,
    /// The grid precomputed for the single-harmonic motion (two multiply-adds per point).
    evaluator: Option<GridEvaluator>,
}

impl Derived {
    fn from_spec(spec: &RibbonGlottisSpec, tract_area_cm2: f64, rho_g_cm3: f64, mu_poise: f64) -> Result<Derived, Vec<FieldProblem>> {
        let (kin, grid, contact, egg) = spec.glottograph()?;
        let air = OrificeGeometry { length_cm: 0.0, d1_cm: 0.0, d2_cm: 0.0, tract_area_cm2: 0.0, rho_g_cm3, mu_poise };
        let geometry = Self::orifice(&kin, spec, tract_area_cm2, air);
        let evaluator = GridEvaluator::new(&kin, &grid, &contact);
        Ok(Derived { kin, grid, contact, egg, geometry, evaluator })
    }

    /// The orifice of the fold motion `kin`: its length, half its thickness
    /// per part, the tract area, and the air constants of `air`.
    fn orifice(kin: &FoldKinematics, spec: &RibbonGlottisSpec, tract_area_cm2: f64, air: OrificeGeometry) -> OrificeGeometry {
        OrificeGeometry {
            length_cm: kin.length_cm(),
            d1_cm: 0.5 * kin.thickness_cm(),
            d2_cm: 0.5 * kin.thickness_cm(),
            tract_area_cm2: spec.tract_area_cm2.unwrap_or(tract_area_cm2),
            ..air
        }
    }

    /// The same values as `from_spec`, with the evaluator's grid refilled in
    /// place: a contour moves the ribbon at every step, and that step must
    /// not allocate.
    fn update(&mut self, spec: &RibbonGlottisSpec, tract_area_cm2: f64) -> Result<(), Vec<FieldProblem>> {
        let (kin, grid, contact, egg) = spec.glottograph()?;
        if !self.evaluator.as_mut().is_some_and(|e| e.refill(&kin, &grid, &contact)) {
            self.evaluator = GridEvaluator::new(&kin, &grid, &contact);
        }
        self.geometry = Self::orifice(&kin, spec, tract_area_cm2, self.geometry);
        (self.kin, self.grid, self.contact, self.egg) = (kin, grid, contact, egg);
        Ok(())
    }
}

#[derive(Clone, Copy)]
struct Entries {
    in_u: Entry,
    out_u: Entry,
    w_w: Entry,
    w_u: Entry,
    u_in: Entry,
    u_out: Entry,
    u_u: Entry,
    u_w: Entry,
}

/// The runtime glottis.
pub struct RibbonGlottis {
    /// The spec and clock as built, to return to on `reset`.
    built: (RibbonGlottisSpec, PhaseClock),
    /// The spec with the contours' current values.
    spec: RibbonGlottisSpec,
    /// The area of the tube at `out` (at build, then as a contour moves it),
    /// used while the spec gives no `tract_area_cm2`.
    adjacent_area_cm2: f64,
    clock: PhaseClock,
    d: Derived,
    p_in: Unknown,
    p_out: Unknown,
    u: Unknown,
    w: Unknown,
    e: Option<Entries>,
    /// Areas at the last time asked for: Newton loads and the probes of one
    /// step share one grid evaluation.
    cache: Cell<(f64, AreasAt)>,
    /// The posterior gap and aspiration source (`gap.rs`).
    leak: GlottalLeak,
}

impl RibbonGlottis {
    fn areas(&self, t_s: f64) -> AreasAt {
        let (t, a) = self.cache.get();
        if t == t_s {
            return a;
        }
        // The motion at constant f evaluated at the time that has the clock's
        // phase: t itself until f first changes.
        let t_local = self.clock.local_time_s(t_s);
        let d = &self.d;
        let a = match &d.evaluator {
            Some(e) => e.areas_at(t_local),
            None => areas_at(&d.kin, &d.grid, &d.contact, t_local),
        };
        self.cache.set((t_s, a));
        a
    }
}

impl RibbonGlottis {
    /// Writes one contour value into the spec; false for a field that cannot vary.
    fn set_field(&mut self, field: &str, v: f64) -> bool {
        let s = &mut self.spec;
        match field {
            "f0_hz" => s.f0_hz = v,
            "xi_m_cm" => s.xi_m_cm = v,
            "qa" => s.qa = v,
            "qs" => s.qs = v,
            "phi_v_rad" => s.phi_v_rad = Some(v),
            "phi_h_rad" => s.phi_h_rad = Some(v),
            "phi_m_rad" => s.phi_m_rad = Some(v),
            "length_cm" => s.length_cm = v,
            "thickness_cm" => s.thickness_cm = v,
            "tissue_boundary_cm" => s.tissue_boundary_cm = v,
            "egg_k1_cm2" => s.egg_k1_cm2 = v,
            "egg_k2_cm2" => s.egg_k2_cm2 = v,
            "tract_area_cm2" => s.tract_area_cm2 = Some(v),
            _ => return false,
        }
        true
    }
}

impl Element for RibbonGlottis {
    fn set_adjacent_area(&mut self, port: usize, area_cm2: f64) -> ParamEffect {
        // The pressure recovery follows the tract's first area (port `out`),
        // unless the spec gives `tract_area_cm2`.
        if port == 1 {
            self.adjacent_area_cm2 = area_cm2;
            self.d.geometry.tract_area_cm2 = self.spec.tract_area_cm2.unwrap_or(area_cm2);
            self.cache.set((f64::NAN, AreasAt::default()));
        }
        ParamEffect::Local
    }
    fn set_param(&mut self, u: &ParamUpdate) -> Result<ParamEffect, String> {
        if !self.set_field(u.field(), u.scalar()) {
            return Err(format!("`{}` cannot follow a contour", u.field()));
        }
        self.d.update(&self.spec, self.adjacent_area_cm2).map_err(|p| p.iter().map(|q| q.message.clone()).collect::<Vec<_>>().join("; "))?;
        self.clock.set_f_hz(self.spec.f0_hz);
        self.cache.set((f64::NAN, AreasAt::default()));
        Ok(ParamEffect::Local)
    }
    fn accept(&mut self, v: &View) {
        self.clock.accept(v.t_s());
        if !self.leak.is_none() {
            let a = self.areas(v.t_s()).minimum_area_cm2;
            self.leak.accept(v, v.x(self.u), a);
        }
    }
    fn reset(&mut self) {
        if self.spec != self.built.0 {
            self.spec = self.built.0.clone();
            let (rho, mu) = (self.d.geometry.rho_g_cm3, self.d.geometry.mu_poise);
            self.d = Derived::from_spec(&self.spec, self.adjacent_area_cm2, rho, mu).expect("the built spec derives");
        }
        self.clock = self.built.1.clone();
        self.cache.set((f64::NAN, AreasAt::default()));
        self.leak.reset();
    }
    fn setup(&mut self, s: &mut Setup) {
        self.p_in = s.port(0);
        self.p_out = s.port(1);
        self.u = s.unknown("u_glottis", Quantity::Flow);
        self.w = s.unknown("du_dt_glottis", Quantity::FlowRate);
        self.e = Some(Entries {
            in_u: s.linear_entry(self.p_in, self.u),
            out_u: s.linear_entry(self.p_out, self.u),
            w_w: s.linear_entry(self.w, self.w),
            w_u: s.linear_entry(self.w, self.u),
            u_in: s.entry(self.u, self.p_in),
            u_out: s.entry(self.u, self.p_out),
            u_u: s.entry(self.u, self.u),
            u_w: s.entry(self.u, self.w),
        });
        self.leak.setup(s, self.p_in, self.p_out);
    }
    fn stamp_linear(&self, s: &mut LinearStamp) {
        let e = self.e.expect("setup before stamp");
        // KCL: U leaves `in` and enters `out`.
        s.g(e.in_u, 1.0);
        s.g(e.out_u, -1.0);
        // w − dU/dt = 0.
        s.g(e.w_w, 1.0);
        s.c(e.w_u, -1.0);
        // The flow row is stamped whole in `load` (it is scaled by the area).
        self.leak.stamp_linear(s);
    }
    fn is_nonlinear(&self) -> bool {
        true
    }
    fn load(&self, ctx: &mut Load) {
        let e = self.e.expect("setup before load");
        let a = self.areas(ctx.t_s()).minimum_area_cm2;
        let (u, w) = (ctx.x(self.u), ctx.x(self.w));
        let o = orifice_terms(&self.d.geometry, u, a, a);
        // The row Δp(U, A) + L_g(A)·w − p_in + p_out = 0 is multiplied by
        // σ = A⁺³/(A⁺³ + A_ref³), a function of time only (the area is
        // prescribed): the same equation, but its Jacobian stays O(1) from open
        // to closed (the viscous term alone grows as 1/A³), which keeps the
        // solver's low-rank update well conditioned through closure.
        let ap = positive_area(a).0;
        let sigma = ap.powi(3) / (ap.powi(3) + ROW_SCALE_AREA_CM2.powi(3));
        let mut row = o.dp + o.inertance * w - ctx.x(self.p_in) + ctx.x(self.p_out);
        if !self.leak.is_none() {
            // The aspiration source at the exit, in series with the flow (gap.rs).
            row += self.leak.exit_pressure_dyn_cm2();
        }
        ctx.f(self.u, sigma * row);
        ctx.df(e.u_u, sigma * o.ddp_du);
        ctx.df(e.u_w, sigma * o.inertance);
        ctx.df(e.u_in, -sigma);
        ctx.df(e.u_out, sigma);
        self.leak.load(ctx);
    }
    fn outputs(&self) -> Vec<OutputInfo> {
        vec![
            OutputInfo::instant("flow", "cm3_s"),
            OutputInfo::instant("projected_area", "cm2"),
            OutputInfo::instant("min_area", "cm2"),
            OutputInfo::instant("contact_area", "cm2"),
            OutputInfo::instant("egg", "rel"),
            OutputInfo::instant("gap_flow", "cm3_s"),
            OutputInfo::instant("transglottal_pressure", "dyn_cm2"),
        ]
    }
    fn output(&self, idx: usize, v: &View) -> f64 {
        match idx {
            // The tract receives the membranous and the gap flow.
            0 if self.leak.is_none() => return v.x(self.u),
            0 => return v.x(self.u) + self.leak.gap_flow(v),
            5 => return self.leak.gap_flow(v),
            6 => return v.x(self.p_in) - v.x(self.p_out),
            _ => {}
        }
        let a = self.areas(v.t_s());
        match idx {
            1 => a.projected_area_cm2,
            2 => a.minimum_area_cm2,
            3 => a.contact_area_cm2,
            _ => self.d.egg.egg(a.contact_area_cm2),
        }
    }
    fn stored_energy(&self, v: &View) -> f64 {
        let a = self.areas(v.t_s()).minimum_area_cm2;
        0.5 * orifice_terms(&self.d.geometry, 0.0, a, a).inertance * v.x(self.u).powi(2)
    }
    fn metadata(&self) -> Vec<(&'static str, String)> {
        let model = match self.d.kin {
            FoldKinematics::ChildersWu(_) => "Childers-Wu ribbon (Fig. A10.30)",
            FoldKinematics::Titze1984(_) => "Titze 1984 four-parameter (Fig. A10.20)",
        };
        vec![
            ("model", model.to_string()),
            ("grid", format!("{} x {}", self.d.grid.n_length, self.d.grid.n_depth)),
            ("tract_area_cm2", format!("{}", self.d.geometry.tract_area_cm2)),
            ("f0_hz", format!("{}", self.d.kin.f0_hz())),
        ]
        .into_iter()
        .chain(self.leak.metadata())
        .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec() -> RibbonGlottisSpec {
        RibbonGlottisSpec {
            f0_hz: 120.0,
            xi_m_cm: 0.1,
            qa: 0.0,
            qs: 0.5,
            phi_v_rad: Some(1.0),
            phi_h_rad: Some(0.5),
            phi_m_rad: None,
            length_cm: 1.4,
            thickness_cm: 0.3,
            variant: RibbonVariant::ChildersWu,
            n_length: 40,
            n_depth: 20,
            incompressible_contact: true,
            tissue_boundary_cm: 0.1,
            egg_k1_cm2: 1.0,
            egg_k2_cm2: 1.0,
            tract_area_cm2: Some(2.0),
            gap_area_cm2: 0.0,
            gap_length_cm: 0.3,
            aspiration: None,
        }
    }

    #[test]
    fn when_fields_bad_expect_every_problem_reported() {
        let mut s = spec();
        s.f0_hz = -1.0;
        s.phi_h_rad = None;
        s.n_depth = 1;
        s.egg_k2_cm2 = 0.0;
        s.tissue_boundary_cm = f64::NAN;
        let fields: Vec<String> = s.glottograph().unwrap_err().into_iter().filter_map(|p| p.field).collect();
        for f in ["f0_hz", "phi_h_rad", "n_depth", "egg_k2_cm2", "tissue_boundary_cm"] {
            assert!(fields.iter().any(|x| x == f), "{f} missing from {fields:?}");
        }
        let mut t = spec();
        t.variant = RibbonVariant::Titze1984 { qb: 0.2, qp: f64::NAN };
        let fields: Vec<String> = t.glottograph().unwrap_err().into_iter().filter_map(|p| p.field).collect();
        assert_eq!(fields, ["phi_v_rad", "phi_h_rad", "variant"]);
    }

    #[test]
    fn when_default_adjustment_phase_expect_quarter_pi() {
        // A10.6.3: "The value of ϕm is set to π/4 in our model."
        match spec().glottograph().unwrap().0 {
            FoldKinematics::ChildersWu(p) => assert_eq!(p.phi_m_rad, PI / 4.0),
            _ => unreachable!(),
        }
    }
}
