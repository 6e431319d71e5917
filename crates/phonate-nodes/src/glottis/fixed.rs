//! A fixed glottal orifice: the Ishizaka–Flanagan flow law (`orifice.rs`) with
//! constant areas, e.g. a glottal chink or a rigid constriction. Its steady flow
//! under a constant pressure drop P solves k·U² + R_v·U = P in closed form
//! (Bernoulli plus Poiseuille), which makes it the analytic check of the
//! nonlinear solver.

use phonate_core::element::{ParamEffect, ParamUpdate, AcOutput, Complex, Element, Entry, LinearStamp, Load, OutputInfo, Quantity, Setup, Unknown, View};
use phonate_core::spec::{BuildCtx, BuildElement, Checks, FieldProblem};
use phonate_core::PortInfo;

use super::orifice::{orifice_terms, OrificeGeometry};

/// A rigid two-part orifice between `in` (upstream) and `out`:
/// p_in − p_out = dp(U; A1, A2) + (L_g1 + L_g2)·dU/dt (IF72 eqs. 5–10).
/// Defaults of length and thicknesses: IF72's l_g, d1, d2.
/// Every field may follow a contour (a chink that narrows, say): the geometry
/// is re-derived from the fields, with the tract area of the tube at `out`
/// (which follows that tube's first area when a contour moves it) unless
/// `tract_area_cm2` is given.
#[phonate_core::node(
    kind = "orifice",
    summary = "Rigid glottal orifice with the Ishizaka-Flanagan flow law (kinetic + viscous + inertance)",
    citation = "Ishizaka & Flanagan (1972) eqs. (5)-(10), Childers Fig. A10.24",
    ports = &[
        PortInfo { name: "in", doc: "upstream (subglottal) side; positive flow runs in → out", grounded: false },
        PortInfo { name: "out", doc: "downstream (tract) side", grounded: false },
    ],
    example = r#"{"orifice": (area1_cm2: 0.05, tract_area_cm2: 5.0)}"#
)]
#[derive(Clone, Debug, PartialEq)]
pub struct FixedOrificeSpec {
    /// entry area A1
    #[param(unit = "cm^2", range = positive, varies)]
    pub area1_cm2: f64,
    /// exit area A2
    #[param(unit = "cm^2", range = positive, default_text = "area1_cm2", varies)]
    pub area2_cm2: Option<f64>,
    /// glottal length l_g
    #[param(unit = "cm", range = positive, default = 1.4, varies)]
    pub length_cm: f64,
    /// entry thickness
    #[param(unit = "cm", range = positive, default = 0.25, varies)]
    pub d1_cm: f64,
    /// exit thickness
    #[param(unit = "cm", range = positive, default = 0.05, varies)]
    pub d2_cm: f64,
    /// area for the pressure recovery
    #[param(unit = "cm^2", range = "> 0", default_text = "tube at `out`", varies)]
    pub tract_area_cm2: Option<f64>,
}

impl BuildElement for FixedOrificeSpec {
    fn build_element(&self, ctx: &BuildCtx, mut c: Checks) -> Result<Box<dyn Element>, Vec<FieldProblem>> {
        let at = self.tract_area_cm2.or(ctx.adjacent_area_cm2.get(1).copied().flatten());
        match at {
            Some(a) => c.positive("tract_area_cm2", a),
            None => c.push("tract_area_cm2", "not given, and no tube is connected at `out` to take it from"),
        }
        c.into_result()?;
        let geometry = OrificeGeometry {
            length_cm: self.length_cm,
            d1_cm: self.d1_cm,
            d2_cm: self.d2_cm,
            tract_area_cm2: at.unwrap(),
            rho_g_cm3: ctx.constants.rho_g_cm3,
            mu_poise: ctx.constants.mu_poise,
        };
        Ok(Box::new(FixedOrifice { geometry, a1: self.area1_cm2, a2: self.area2_cm2.unwrap_or(self.area1_cm2), spec: self.clone(), built: self.clone(), adjacent_area_cm2: at.unwrap(), p_in: Unknown::GROUND, p_out: Unknown::GROUND, u: Unknown::GROUND, e: None }))
    }
}

struct FixedOrifice {
    geometry: OrificeGeometry,
    /// The fields with the contours' current values, and as built.
    spec: FixedOrificeSpec,
    built: FixedOrificeSpec,
    /// The area of the tube at `out` (at build, then as a contour moves it),
    /// or the given `tract_area_cm2` when there is no tube.
    adjacent_area_cm2: f64,
    a1: f64,
    a2: f64,
    p_in: Unknown,
    p_out: Unknown,
    u: Unknown,
    e: Option<[Entry; 5]>,
}

impl FixedOrifice {
    /// The geometry and areas from `spec`, as at build.
    fn derive(&mut self) {
        let s = &self.spec;
        self.geometry = OrificeGeometry { length_cm: s.length_cm, d1_cm: s.d1_cm, d2_cm: s.d2_cm, tract_area_cm2: s.tract_area_cm2.unwrap_or(self.adjacent_area_cm2), ..self.geometry };
        (self.a1, self.a2) = (s.area1_cm2, s.area2_cm2.unwrap_or(s.area1_cm2));
    }
}

impl Element for FixedOrifice {
    fn set_adjacent_area(&mut self, port: usize, area_cm2: f64) -> ParamEffect {
        // The pressure recovery follows the tract's first area (port `out`).
        if port == 1 {
            self.adjacent_area_cm2 = area_cm2;
            self.derive();
        }
        ParamEffect::Local
    }
    fn metadata(&self) -> Vec<(&'static str, String)> {
        vec![("tract_inlet_area_cm2", format!("{}", self.geometry.tract_area_cm2))]
    }
    fn set_param(&mut self, u: &ParamUpdate) -> Result<ParamEffect, String> {
        let (s, v) = (&mut self.spec, u.scalar());
        match u.field() {
            "area1_cm2" => s.area1_cm2 = v,
            "area2_cm2" => s.area2_cm2 = Some(v),
            "length_cm" => s.length_cm = v,
            "d1_cm" => s.d1_cm = v,
            "d2_cm" => s.d2_cm = v,
            "tract_area_cm2" => s.tract_area_cm2 = Some(v),
            f => return Err(format!("`{f}` cannot follow a contour")),
        }
        self.derive();
        Ok(ParamEffect::Local)
    }
    fn reset(&mut self) {
        self.spec = self.built.clone();
        self.derive();
    }
    fn setup(&mut self, s: &mut Setup) {
        self.p_in = s.port(0);
        self.p_out = s.port(1);
        self.u = s.unknown("u", Quantity::Flow);
        self.e = Some([s.linear_entry(self.p_in, self.u), s.linear_entry(self.p_out, self.u), s.entry(self.u, self.p_in), s.entry(self.u, self.p_out), s.entry(self.u, self.u)]);
    }
    fn stamp_linear(&self, s: &mut LinearStamp) {
        let e = self.e.expect("setup before stamp");
        // KCL: U leaves `in`, enters `out`.
        s.g(e[0], 1.0);
        s.g(e[1], -1.0);
    }
    fn is_nonlinear(&self) -> bool {
        true
    }
    fn load(&self, ctx: &mut Load) {
        let e = self.e.unwrap();
        let u = ctx.x(self.u);
        let t = orifice_terms(&self.geometry, u, self.a1, self.a2);
        // Branch row: dp(U) + L·dU/dt − p_in + p_out = 0.
        ctx.f(self.u, t.dp - ctx.x(self.p_in) + ctx.x(self.p_out));
        ctx.df(e[2], -1.0);
        ctx.df(e[3], 1.0);
        ctx.df(e[4], t.ddp_du);
        ctx.q(self.u, t.inertance * u);
        ctx.dq(e[4], t.inertance);
    }
    fn outputs(&self) -> Vec<OutputInfo> {
        vec![OutputInfo::instant("flow", "cm3_s")]
    }
    fn output(&self, _idx: usize, v: &View) -> f64 {
        v.x(self.u)
    }
    fn ac_output(&self, _idx: usize, ctx: &mut AcOutput) -> bool {
        ctx.term(self.u, Complex { re: 1.0, im: 0.0 });
        true
    }
}
