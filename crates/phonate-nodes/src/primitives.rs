//! Lumped acoustic primitives between two ports: resistance, inertance and
//! compliance (the electrical analogy of Flanagan 1972, §3.2: pressure ↔
//! voltage, volume velocity ↔ current).

use phonate_core::element::{AcOutput, Complex, Element, Entry, LinearStamp, OutputInfo, Pair, Quantity, Setup, SpiceWriter, Unknown, View};
use phonate_core::spec::{BuildCtx, Checks, FieldProblem};
use phonate_core::{NodeInfo, NodeKind, NodeSpec, ParamInfo, PortInfo};
use serde::{Deserialize, Serialize};

const TWO_PORTS: &[PortInfo] = &[
    PortInfo { name: "a", doc: "first terminal; positive flow runs a → b", grounded: false },
    PortInfo { name: "b", doc: "second terminal", grounded: false },
];

/// Acoustic resistance R between `a` and `b`: U = (p_a − p_b)/R.
///
/// | field | unit | range | default |
/// |---|---|---|---|
/// | `resistance_dyn_s_cm5` | dyn·s/cm⁵ | > 0 | required |
///
/// ```ron
/// {"resistance": (resistance_dyn_s_cm5: 10.0)}
/// ```
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ResistanceSpec {
    pub resistance_dyn_s_cm5: f64,
}

pub fn resistance_info() -> NodeInfo {
    NodeInfo {
        kind: "resistance",
        summary: "Acoustic resistance between two ports",
        citation: "Flanagan (1972) Speech Analysis, Synthesis and Perception, §3.2 (acoustic-electric analogy)",
        ports: TWO_PORTS,
        ports_conduct: true,
        params: &[ParamInfo { name: "resistance_dyn_s_cm5", unit: "dyn s/cm^5", range: "> 0", default: "required", doc: "resistance R" }],
        example: r#"{"resistance": (resistance_dyn_s_cm5: 10.0)}"#,
        set_replaces: &[],
    }
}
phonate_core::inventory::submit! { NodeKind { info: resistance_info } }

#[typetag::serde(name = "resistance")]
impl NodeSpec for ResistanceSpec {
    fn info(&self) -> NodeInfo {
        resistance_info()
    }
    fn build(&self, _ctx: &BuildCtx) -> Result<Box<dyn Element>, Vec<FieldProblem>> {
        let mut c = Checks::default();
        c.positive("resistance_dyn_s_cm5", self.resistance_dyn_s_cm5);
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
///
/// | field | unit | range | default |
/// |---|---|---|---|
/// | `inertance_g_cm4` | g/cm⁴ | > 0 | required |
///
/// ```ron
/// {"inertance": (inertance_g_cm4: 0.001)}
/// ```
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct InertanceSpec {
    pub inertance_g_cm4: f64,
}

pub fn inertance_info() -> NodeInfo {
    NodeInfo {
        kind: "inertance",
        summary: "Acoustic inertance (air mass) between two ports",
        citation: "Flanagan (1972) §3.2; L = ρl/A for a short duct",
        ports: TWO_PORTS,
        ports_conduct: true,
        params: &[ParamInfo { name: "inertance_g_cm4", unit: "g/cm^4", range: "> 0", default: "required", doc: "inertance L" }],
        example: r#"{"inertance": (inertance_g_cm4: 0.001)}"#,
        set_replaces: &[],
    }
}
phonate_core::inventory::submit! { NodeKind { info: inertance_info } }

#[typetag::serde(name = "inertance")]
impl NodeSpec for InertanceSpec {
    fn info(&self) -> NodeInfo {
        inertance_info()
    }
    fn build(&self, _ctx: &BuildCtx) -> Result<Box<dyn Element>, Vec<FieldProblem>> {
        let mut c = Checks::default();
        c.positive("inertance_g_cm4", self.inertance_g_cm4);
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
///
/// | field | unit | range | default |
/// |---|---|---|---|
/// | `compliance_cm5_dyn` | cm⁵/dyn | > 0 | required |
///
/// ```ron
/// {"compliance": (compliance_cm5_dyn: 1e-6)}
/// ```
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ComplianceSpec {
    pub compliance_cm5_dyn: f64,
}

pub fn compliance_info() -> NodeInfo {
    NodeInfo {
        kind: "compliance",
        summary: "Acoustic compliance (air volume) between two ports",
        citation: "Flanagan (1972) §3.2; C = V/(ρc²) for a small volume",
        ports: TWO_PORTS,
        ports_conduct: true,
        params: &[ParamInfo { name: "compliance_cm5_dyn", unit: "cm^5/dyn", range: "> 0", default: "required", doc: "compliance C" }],
        example: r#"{"compliance": (compliance_cm5_dyn: 1e-6)}"#,
        set_replaces: &[],
    }
}
phonate_core::inventory::submit! { NodeKind { info: compliance_info } }

#[typetag::serde(name = "compliance")]
impl NodeSpec for ComplianceSpec {
    fn info(&self) -> NodeInfo {
        compliance_info()
    }
    fn build(&self, _ctx: &BuildCtx) -> Result<Box<dyn Element>, Vec<FieldProblem>> {
        let mut c = Checks::default();
        c.positive("compliance_cm5_dyn", self.compliance_cm5_dyn);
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
