//! Flanagan's radiation load: R_r = 128ρc/(9π²A) in parallel with
//! L_r = 8ρ/(3π·sqrt(πA)) (Flanagan 1972 §3.4; Ishizaka & Flanagan 1972 p.1243;
//! REFERENCE §7.1). Both elements are frequency independent, which makes it the
//! usual choice for time-domain synthesis (Childers A10.5.3). It fits the
//! baffled piston at low frequency: R ≈ (ρc/A)(ka)²/2 and the end correction
//! 8a/(3π).

use std::f64::consts::PI;

use phonate_core::element::{AcOutput, Complex, Element, Entry, LinearStamp, OutputInfo, Quantity, Setup, SpiceWriter, Unknown, View};
use phonate_core::spec::{BuildCtx, BuildElement, Checks, FieldProblem};
use phonate_core::{PhysicalConstants, PortInfo};

/// Flanagan's parallel R-L radiation load from `in` to the atmosphere.
///
/// Outputs: `flow` (the lip volume velocity U = p/R_r + U_L, cm³/s) and
/// `radiated_pressure` (p = ρ/(4πr)·dU/dt at `mic_distance_cm`, the simple-source
/// far field, Stevens 1998; IF72 p.1247), written as audio.
#[phonate_core::node(
    kind = "flanagan_radiation",
    summary = "Flanagan radiation load: R_r = 128ρc/(9π²A) parallel L_r = 8ρ/(3π√(πA))",
    citation = "Flanagan (1972) §3.4; Ishizaka & Flanagan (1972) p.1243",
    ports = RADIATION_PORTS,
    example = r#"{"flanagan_radiation": (area_cm2: 5.0, mic_distance_cm: 25.0)}"#
)]
#[derive(Clone, Debug, PartialEq)]
pub struct FlanaganRadiationSpec {
    /// mouth area A
    #[param(unit = "cm^2", range = "> 0", default_text = "area of the connected tube end")]
    pub area_cm2: Option<f64>,
    /// microphone distance r for the radiated pressure
    #[param(unit = "cm", range = positive, default = 25.0, typical = between(1.0, 1000.0))] // the far-field pressure formula (REFERENCE.md §7) needs r beyond the mouth radius (1.3 cm at 5 cm²)
    pub mic_distance_cm: f64,
}

pub const RADIATION_PORTS: &[PortInfo] = &[PortInfo { name: "in", doc: "lip end of the tract; flow into the load is the lip volume velocity", grounded: true }];

/// R_r and L_r of Flanagan's load for mouth area `a` (cm²).
pub fn flanagan_values(k: &PhysicalConstants, a: f64) -> (f64, f64) {
    let r = 128.0 * k.rho_c() / (9.0 * PI * PI * a);
    let l = 8.0 * k.rho_g_cm3 / (3.0 * PI * (PI * a).sqrt());
    (r, l)
}

impl BuildElement for FlanaganRadiationSpec {
    fn build_element(&self, ctx: &BuildCtx, mut c: Checks) -> Result<Box<dyn Element>, Vec<FieldProblem>> {
        let ends = super::mouth_and_pressure_scale(self.area_cm2, self.mic_distance_cm, ctx, &mut c);
        c.into_result()?;
        let (a, scale) = ends.expect("checked above");
        let (r, l) = flanagan_values(ctx.constants, a);
        Ok(Box::new(FlanaganRadiation { r, l, area_cm2: a, pressure_scale: scale, p: Unknown::GROUND, u_l: Unknown::GROUND, e: [None; 5] }))
    }
}

/// The runtime load; public so other radiation models can reuse its outputs.
pub struct FlanaganRadiation {
    pub r: f64,
    pub l: f64,
    pub area_cm2: f64,
    pressure_scale: f64,
    p: Unknown,
    u_l: Unknown,
    e: [Option<Entry>; 5],
}

impl Element for FlanaganRadiation {
    fn setup(&mut self, s: &mut Setup) {
        self.p = s.port(0);
        self.u_l = s.unknown("u_inductor", Quantity::Flow);
        self.e = [Some(s.entry(self.p, self.p)), Some(s.entry(self.p, self.u_l)), Some(s.entry(self.u_l, self.p)), Some(s.entry(self.u_l, self.u_l)), None];
    }
    fn stamp_linear(&self, s: &mut LinearStamp) {
        let e = |i: usize| self.e[i].unwrap();
        s.g(e(0), 1.0 / self.r);
        s.g(e(1), 1.0);
        // Inductor row: L_r dU_L/dt − p = 0.
        s.g(e(2), -1.0);
        s.c(e(3), self.l);
    }
    fn outputs(&self) -> Vec<OutputInfo> {
        super::radiation_outputs(self.pressure_scale)
    }
    fn output(&self, idx: usize, v: &View) -> f64 {
        match idx {
            0 => v.x(self.p) / self.r + v.x(self.u_l),
            _ => v.x(self.p),
        }
    }
    fn ac_output(&self, idx: usize, ctx: &mut AcOutput) -> bool {
        let k = match idx {
            0 => Complex { re: 1.0, im: 0.0 },
            1 => Complex { re: 0.0, im: ctx.omega() * self.pressure_scale },
            _ => {
                ctx.term(self.p, Complex { re: 1.0, im: 0.0 });
                return true;
            }
        };
        let g = 1.0 / self.r;
        ctx.term(self.p, Complex { re: k.re * g, im: k.im * g });
        ctx.term(self.u_l, k);
        true
    }
    fn stored_energy(&self, v: &View) -> f64 {
        0.5 * self.l * v.x(self.u_l).powi(2)
    }
    fn netlist(&self, w: &mut SpiceWriter) -> bool {
        let p = w.node(self.p);
        let x = w.internal("sense");
        let v = w.voltage_source(&p, &x, "0");
        w.resistor(&x, "0", self.r);
        w.inductor(&x, "0", self.l);
        w.measure("flow", format!("i({v})"));
        w.measure("pressure", format!("v({p})"));
        true
    }
    fn metadata(&self) -> Vec<(&'static str, String)> {
        vec![("area_cm2", format!("{}", self.area_cm2)), ("r_dyn_s_cm5", format!("{}", self.r)), ("l_g_cm4", format!("{}", self.l))]
    }
}

/// The analytic impedance of Flanagan's load at the Laplace variable `s`:
/// Z(s) = sL_r·R_r/(R_r + sL_r), dyn·s/cm⁵ (pass [`super::s_of_omega`] for the
/// continuous response, [`super::s_trapezoidal`] for the discretized one).
pub fn flanagan_impedance(r: f64, l: f64, s: Complex) -> Complex {
    let sl = super::Cx::from(s) * super::Cx(l, 0.0);
    super::parallel(sl, super::Cx(r, 0.0)).to()
}
