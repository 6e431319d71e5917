//! Lumped acoustic primitives between two ports: resistance, inertance and
//! compliance (the electrical analogy of Flanagan 1972, §3.2: pressure ↔
//! voltage, volume velocity ↔ current).

use phonate_core::element::{AcOutput, Complex, Element, Entry, LinearStamp, OutputInfo, Pair, Quantity, Setup, SpiceWriter, Unknown, View};
use phonate_core::spec::{BuildCtx, BuildElement, Checks, FieldProblem};
use phonate_core::PortInfo;

const TWO_PORTS: &[PortInfo] = &[
    PortInfo { name: "a", doc: "first terminal; positive flow runs a → b", grounded: false },
    PortInfo { name: "b", doc: "second terminal", grounded: false },
];

/// Acoustic resistance R between `a` and `b`: U = (p_a − p_b)/R.
#[phonate_core::node(
    kind = "resistance",
    summary = "Acoustic resistance between two ports",
    citation = "Flanagan (1972) Speech Analysis, Synthesis and Perception, §3.2 (acoustic-electric analogy)",
    ports = TWO_PORTS,
    example = r#"{"resistance": (resistance_dyn_s_cm5: 10.0)}"#
)]
#[derive(Clone, Debug, PartialEq)]
pub struct ResistanceSpec {
    /// resistance R
    #[param(unit = "dyn s/cm^5", range = positive)]
    pub resistance_dyn_s_cm5: f64,
}

impl BuildElement for ResistanceSpec {
    fn build_element(&self, _ctx: &BuildCtx, c: Checks) -> Result<Box<dyn Element>, Vec<FieldProblem>> {
        c.into_result()?;
        Ok(Box::new(Resistance { r: self.resistance_dyn_s_cm5, a: Unknown::GROUND, b: Unknown::GROUND, pair: None }))
    }
}

struct Resistance {
    r: f64,
    a: Unknown,
    b: Unknown,
    pair: Option<Pair>,
}

impl Element for Resistance {
    fn setup(&mut self, s: &mut Setup) {
        self.a = s.port(0);
        self.b = s.port(1);
        self.pair = Some(s.pair(self.a, self.b));
    }
    fn stamp_linear(&self, s: &mut LinearStamp) {
        s.pair_g(self.pair.as_ref().unwrap(), 1.0 / self.r);
    }
    fn outputs(&self) -> Vec<OutputInfo> {
        vec![OutputInfo::instant("flow", "cm3_s")]
    }
    fn output(&self, _idx: usize, v: &View) -> f64 {
        (v.x(self.a) - v.x(self.b)) / self.r
    }
    fn ac_output(&self, _idx: usize, ctx: &mut AcOutput) -> bool {
        ctx.term(self.a, Complex { re: 1.0 / self.r, im: 0.0 });
        ctx.term(self.b, Complex { re: -1.0 / self.r, im: 0.0 });
        true
    }
    fn netlist(&self, w: &mut SpiceWriter) -> bool {
        let (a, b) = (w.node(self.a), w.node(self.b));
        w.resistor(&a, &b, self.r);
        true
    }
}

/// Acoustic inertance L between `a` and `b`: p_a − p_b = L dU/dt (U is an unknown).
#[phonate_core::node(
    kind = "inertance",
    summary = "Acoustic inertance (air mass) between two ports",
    citation = "Flanagan (1972) §3.2; L = ρl/A for a short duct",
    ports = TWO_PORTS,
    example = r#"{"inertance": (inertance_g_cm4: 0.001)}"#
)]
#[derive(Clone, Debug, PartialEq)]
pub struct InertanceSpec {
    /// inertance L
    #[param(unit = "g/cm^4", range = positive)]
    pub inertance_g_cm4: f64,
}

impl BuildElement for InertanceSpec {
    fn build_element(&self, _ctx: &BuildCtx, c: Checks) -> Result<Box<dyn Element>, Vec<FieldProblem>> {
        c.into_result()?;
        Ok(Box::new(Inertance { l: self.inertance_g_cm4, a: Unknown::GROUND, b: Unknown::GROUND, u: Unknown::GROUND, e: [None; 5] }))
    }
}

struct Inertance {
    l: f64,
    a: Unknown,
    b: Unknown,
    u: Unknown,
    e: [Option<Entry>; 5],
}

impl Element for Inertance {
    fn setup(&mut self, s: &mut Setup) {
        self.a = s.port(0);
        self.b = s.port(1);
        self.u = s.unknown("u", Quantity::Flow);
        self.e = [Some(s.entry(self.a, self.u)), Some(s.entry(self.b, self.u)), Some(s.entry(self.u, self.a)), Some(s.entry(self.u, self.b)), Some(s.entry(self.u, self.u))];
    }
    fn stamp_linear(&self, s: &mut LinearStamp) {
        let e = self.e.map(Option::unwrap);
        s.g(e[0], 1.0);
        s.g(e[1], -1.0);
        // Branch row: L dU/dt − p_a + p_b = 0.
        s.g(e[2], -1.0);
        s.g(e[3], 1.0);
        s.c(e[4], self.l);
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
    fn stored_energy(&self, v: &View) -> f64 {
        0.5 * self.l * v.x(self.u).powi(2)
    }
    fn netlist(&self, w: &mut SpiceWriter) -> bool {
        let (a, b) = (w.node(self.a), w.node(self.b));
        w.inductor(&a, &b, self.l);
        true
    }
}

/// Acoustic compliance C between `a` and `b`: U = C d(p_a − p_b)/dt.
#[phonate_core::node(
    kind = "compliance",
    summary = "Acoustic compliance (air volume) between two ports",
    citation = "Flanagan (1972) §3.2; C = V/(ρc²) for a small volume",
    ports = TWO_PORTS,
    example = r#"{"compliance": (compliance_cm5_dyn: 1e-6)}"#
)]
#[derive(Clone, Debug, PartialEq)]
pub struct ComplianceSpec {
    /// compliance C
    #[param(unit = "cm^5/dyn", range = positive)]
    pub compliance_cm5_dyn: f64,
}

impl BuildElement for ComplianceSpec {
    fn build_element(&self, _ctx: &BuildCtx, c: Checks) -> Result<Box<dyn Element>, Vec<FieldProblem>> {
        c.into_result()?;
        Ok(Box::new(Compliance { c: self.compliance_cm5_dyn, a: Unknown::GROUND, b: Unknown::GROUND, pair: None }))
    }
}

struct Compliance {
    c: f64,
    a: Unknown,
    b: Unknown,
    pair: Option<Pair>,
}

impl Element for Compliance {
    fn setup(&mut self, s: &mut Setup) {
        self.a = s.port(0);
        self.b = s.port(1);
        self.pair = Some(s.pair(self.a, self.b));
    }
    fn stamp_linear(&self, s: &mut LinearStamp) {
        s.pair_c(self.pair.as_ref().unwrap(), self.c);
    }
    fn stored_energy(&self, v: &View) -> f64 {
        0.5 * self.c * (v.x(self.a) - v.x(self.b)).powi(2)
    }
    fn netlist(&self, w: &mut SpiceWriter) -> bool {
        let (a, b) = (w.node(self.a), w.node(self.b));
        w.capacitor(&a, &b, self.c);
        true
    }
}
