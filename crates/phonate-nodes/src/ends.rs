//! Ideal tube terminations: an open end (p = 0, the zero-impedance limit of
//! radiation, giving the quarter-wave resonances (2n − 1)c/4L) and a closed end
//! (U = 0, a rigid wall).

use phonate_core::element::{AcOutput, Complex, Element, Entry, LinearStamp, OutputInfo, Quantity, Setup, SpiceWriter, Unknown, View};
use phonate_core::spec::{BuildCtx, BuildElement, Checks, FieldProblem};
use phonate_core::PortInfo;

/// Ideal open end: the pressure at `in` is held at the atmosphere's.
///
/// Output `flow`: the volume velocity leaving the tube.
#[phonate_core::node(
    kind = "open_end",
    summary = "Ideal open end: p = 0 (zero radiation impedance)",
    citation = "Kinsler & Frey, Fundamentals of Acoustics §9 (ideal open pipe); Fant (1960) §1.2",
    ports = &[PortInfo { name: "in", doc: "tube end held at atmospheric pressure", grounded: true }],
    example = r#"{"open_end": ()}"#
)]
#[derive(Clone, Debug, PartialEq)]
pub struct OpenEndSpec {}

impl BuildElement for OpenEndSpec {
    fn build_element(&self, _ctx: &BuildCtx, _checks: Checks) -> Result<Box<dyn Element>, Vec<FieldProblem>> {
        Ok(Box::new(OpenEnd { p: Unknown::GROUND, u: Unknown::GROUND, e: [None; 2] }))
    }
}

struct OpenEnd {
    p: Unknown,
    u: Unknown,
    e: [Option<Entry>; 2],
}

impl Element for OpenEnd {
    fn setup(&mut self, s: &mut Setup) {
        self.p = s.port(0);
        self.u = s.unknown("u", Quantity::Flow);
        self.e = [Some(s.entry(self.p, self.u)), Some(s.entry(self.u, self.p))];
    }
    fn stamp_linear(&self, s: &mut LinearStamp) {
        s.g(self.e[0].unwrap(), 1.0);
        s.g(self.e[1].unwrap(), 1.0);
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
    fn netlist(&self, w: &mut SpiceWriter) -> bool {
        let p = w.node(self.p);
        let v = w.voltage_source(&p, "0", "0");
        w.measure("flow", format!("i({v})"));
        true
    }
}

/// Ideal closed end: no flow leaves `in`.
#[phonate_core::node(
    kind = "closed_end",
    summary = "Ideal closed end: U = 0 (rigid termination)",
    citation = "Kinsler & Frey, Fundamentals of Acoustics §9 (closed pipe)",
    ports = &[PortInfo { name: "in", doc: "rigidly closed tube end", grounded: false }],
    ports_conduct = false,
    example = r#"{"closed_end": ()}"#
)]
#[derive(Clone, Debug, PartialEq)]
pub struct ClosedEndSpec {}

impl BuildElement for ClosedEndSpec {
    fn build_element(&self, _ctx: &BuildCtx, _checks: Checks) -> Result<Box<dyn Element>, Vec<FieldProblem>> {
        Ok(Box::new(ClosedEnd { p: Unknown::GROUND }))
    }
}

struct ClosedEnd {
    p: Unknown,
}

impl Element for ClosedEnd {
    fn setup(&mut self, s: &mut Setup) {
        self.p = s.port(0);
    }
    fn outputs(&self) -> Vec<OutputInfo> {
        vec![OutputInfo::instant("pressure", "dyn_cm2")]
    }
    fn output(&self, _idx: usize, v: &View) -> f64 {
        v.x(self.p)
    }
    fn ac_output(&self, _idx: usize, ctx: &mut AcOutput) -> bool {
        ctx.term(self.p, Complex { re: 1.0, im: 0.0 });
        true
    }
    fn netlist(&self, _w: &mut SpiceWriter) -> bool {
        true
    }
}
