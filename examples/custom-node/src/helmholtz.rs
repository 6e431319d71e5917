//! A Helmholtz resonator as a side branch: a neck of inertance L = ρ·l_eff/A
//! and resistance R in series with a cavity of compliance C = V/(ρc²), from a
//! tract junction to the atmosphere. Its resonance is
//! f = (c/2π)·sqrt(A/(V·l_eff)) (Kinsler, Frey, Coppens & Sanders,
//! *Fundamentals of Acoustics*, 4th ed., §10.8), with the end-corrected neck
//! length l_eff = l + 1.7·a, a = sqrt(A/π) (0.85·a at each flanged end, ibid.).
//! At that frequency the branch impedance R + jωL + 1/(jωC) is R alone, so
//! a lossless neck shorts its junction: a zero (antiresonance) of the tract's
//! transfer function, as the nasal and sinus side branches make.
//!
//! The stamp (derived in docs/writing-a-node.md): unknowns U (neck flow, leaving
//! `in`) and p_c (cavity pressure);
//! KCL at `in`: +U; neck row: R·U + L·dU/dt − p_in + p_c = 0;
//! cavity row: C·dp_c/dt − U = 0.

use std::f64::consts::PI;

use phonate_core::element::{AcOutput, Complex, Element, Entry, LinearStamp, OutputInfo, Quantity, Setup, SpiceWriter, Unknown, View};
use phonate_core::spec::{BuildCtx, BuildElement, Checks, FieldProblem};
use phonate_core::{PhysicalConstants, PortInfo};

/// A Helmholtz resonator from `in` to the atmosphere.
///
/// Ports: `in`, the junction it hangs from; positive flow runs into the neck.
/// Outputs: `flow` (neck volume velocity, cm³/s), `cavity_pressure` (dyn/cm²).
#[phonate_core::node(
    kind = "helmholtz_resonator",
    summary = "Helmholtz side-branch resonator: neck R-L in series with a cavity compliance, junction to atmosphere",
    citation = "Kinsler, Frey, Coppens & Sanders, Fundamentals of Acoustics (4th ed.) §10.8: f = (c/2π)·sqrt(A/(V·l_eff))",
    ports = &[PortInfo { name: "in", doc: "the junction the resonator hangs from; positive flow runs into the neck", grounded: true }],
    example = r#"{"helmholtz_resonator": (neck_area_cm2: 0.5, neck_length_cm: 1.0, cavity_volume_cm3: 20.0, neck_resistance_dyn_s_cm5: 2.0)}"#
)]
#[derive(Clone, Debug, PartialEq)]
pub struct HelmholtzResonatorSpec {
    /// neck cross-section A
    #[param(unit = "cm^2", range = positive)]
    pub neck_area_cm2: f64,
    /// physical neck length l
    #[param(unit = "cm", range = positive)]
    pub neck_length_cm: f64,
    /// cavity volume V
    #[param(unit = "cm^3", range = positive)]
    pub cavity_volume_cm3: f64,
    /// added to l for l_eff (both ends flanged)
    #[param(unit = "cm", range = non_negative, default_text = "1.7·sqrt(A/π)")]
    pub end_correction_cm: Option<f64>,
    /// series loss of the neck
    #[param(unit = "dyn s/cm^5", range = non_negative, default = 0.0)]
    pub neck_resistance_dyn_s_cm5: f64,
}

impl HelmholtzResonatorSpec {
    /// The effective neck length l + end correction, cm.
    pub fn effective_length_cm(&self) -> f64 {
        self.neck_length_cm + self.end_correction_cm.unwrap_or(1.7 * (self.neck_area_cm2 / PI).sqrt())
    }
    /// Neck inertance L = ρ·l_eff/A (g/cm⁴) and cavity compliance C = V/(ρc²) (cm⁵/dyn).
    pub fn elements(&self, k: &PhysicalConstants) -> (f64, f64) {
        (k.rho_g_cm3 * self.effective_length_cm() / self.neck_area_cm2, self.cavity_volume_cm3 / k.rho_c2())
    }
}

// The ranges are checked already (`c`); the build only derives L and C.
impl BuildElement for HelmholtzResonatorSpec {
    fn build_element(&self, ctx: &BuildCtx, c: Checks) -> Result<Box<dyn Element>, Vec<FieldProblem>> {
        c.into_result()?;
        let (l, cav) = self.elements(ctx.constants);
        Ok(Box::new(HelmholtzResonator { r: self.neck_resistance_dyn_s_cm5, l, c: cav, p_in: Unknown::GROUND, u: Unknown::GROUND, p_c: Unknown::GROUND, e: None }))
    }
}

/// Handles kept at setup: (in,U), (U,in), (U,U), (U,p_c), (p_c,U), (p_c,p_c).
struct Handles {
    in_u: Entry,
    u_in: Entry,
    u_u: Entry,
    u_pc: Entry,
    pc_u: Entry,
    pc_pc: Entry,
}

struct HelmholtzResonator {
    r: f64,
    l: f64,
    c: f64,
    p_in: Unknown,
    u: Unknown,
    p_c: Unknown,
    e: Option<Handles>,
}

impl Element for HelmholtzResonator {
    fn setup(&mut self, s: &mut Setup) {
        self.p_in = s.port(0);
        self.u = s.unknown("u_neck", Quantity::Flow);
        self.p_c = s.unknown("p_cavity", Quantity::Pressure);
        let (p, u, pc) = (self.p_in, self.u, self.p_c);
        self.e = Some(Handles { in_u: s.entry(p, u), u_in: s.entry(u, p), u_u: s.entry(u, u), u_pc: s.entry(u, pc), pc_u: s.entry(pc, u), pc_pc: s.entry(pc, pc) });
    }
    fn stamp_linear(&self, s: &mut LinearStamp) {
        let h = self.e.as_ref().expect("setup ran");
        // KCL at `in`: U leaves the junction into the neck.
        s.g(h.in_u, 1.0);
        // Neck row: R·U + L·dU/dt − p_in + p_c = 0.
        s.g(h.u_in, -1.0);
        s.g(h.u_u, self.r);
        s.c(h.u_u, self.l);
        s.g(h.u_pc, 1.0);
        // Cavity row: C·dp_c/dt − U = 0.
        s.g(h.pc_u, -1.0);
        s.c(h.pc_pc, self.c);
    }
    fn outputs(&self) -> Vec<OutputInfo> {
        vec![OutputInfo::instant("flow", "cm3_s"), OutputInfo::instant("cavity_pressure", "dyn_cm2")]
    }
    fn output(&self, idx: usize, v: &View) -> f64 {
        if idx == 0 {
            v.x(self.u)
        } else {
            v.x(self.p_c)
        }
    }
    fn ac_output(&self, idx: usize, ctx: &mut AcOutput) -> bool {
        ctx.term(if idx == 0 { self.u } else { self.p_c }, Complex { re: 1.0, im: 0.0 });
        true
    }
    fn stored_energy(&self, v: &View) -> f64 {
        0.5 * self.l * v.x(self.u).powi(2) + 0.5 * self.c * v.x(self.p_c).powi(2)
    }
    fn netlist(&self, w: &mut SpiceWriter) -> bool {
        let p = w.node(self.p_in);
        let neck = w.internal("neck");
        let cavity = w.internal("cavity");
        if self.r > 0.0 {
            w.resistor(&p, &neck, self.r);
        } else {
            // A zero-valued SPICE resistor is singular; a 0 V source is an ideal wire.
            w.voltage_source(&p, &neck, "0");
        }
        w.inductor(&neck, &cavity, self.l);
        w.capacitor(&cavity, "0", self.c);
        true
    }
    fn metadata(&self) -> Vec<(&'static str, String)> {
        vec![("resonance_hz", format!("{:.3}", 1.0 / (2.0 * PI * (self.l * self.c).sqrt())))]
    }
}
