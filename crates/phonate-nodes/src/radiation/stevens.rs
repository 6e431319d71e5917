//! The four-element radiation network that Childers (A10.5.3, Fig. A10.28a)
//! attributes to Stevens, Kasowski & Fant (1953): "a resistive load with three
//! other frequency-dependent components". Implemented as Beranek's (1954)
//! lumped analogue of the baffled piston, since the 1953 element values were not
//! found (REFERENCE §7.4, §10.3).
//!
//! Provenance, stated honestly: the topology and the four element values below
//! are Beranek's (*Acoustics*, 1954, §5 "radiation impedance", pp. 121/199–201 as
//! cited; Beranek & Mellow 2012): M1 = 8ρ/(3π²a), R1 = 0.1404ρc/a²,
//! R2 = ρc/(πa²), C1 = 5.94a³/(ρc²), with Z = sM1 ∥ [R2 + (R1 ∥ 1/(sC1))]. The
//! values and topology were checked against two independent public
//! implementations that cite Beranek (Thompson's `zrad_piston` and another
//! loudspeaker model using C1 = 1.89πa³/(ρc²) = 5.94a³/(ρc²)); the book page was
//! not seen. That this is the network of Stevens, Kasowski & Fant (1953, JASA
//! 25:734–742) is **unverified**: it matches Childers' description (one
//! frequency-independent resistor R2 that dominates at high frequency, and three
//! elements whose effect depends on frequency) but SKF's own values may differ.
//!
//! Both asymptotes are exact by construction (a = √(A/π)):
//! - low frequency, Z ≈ jωM1 + ω²M1²/(R1 + R2), and R1 + R2 = 128ρc/(9π³a²) =
//!   Flanagan's R_r, so R ≈ (ρc/A)(ka)²/2 and X ≈ (ρc/A)·8ka/(3π), the piston's;
//! - high frequency, M1 opens and C1 shorts R1: Z → R2 = ρc/A, the piston's.
//!
//! C1 only shapes the transition around ka ≈ 1. A least-squares fit over
//! ka ≤ 1.8 gives C1 ≈ 3.27a³/(ρc²) (REFERENCE §7.4 [X]); the field
//! `c1_coefficient` selects it. The default stays Beranek's 5.94, the published
//! value; `tests/tests/radiation.rs` prints the RMS deviation of both from the
//! exact piston over 0–5 kHz.

use std::f64::consts::PI;

use phonate_core::element::{AcOutput, Complex, Element, Entry, LinearStamp, OutputInfo, Quantity, Setup, SpiceWriter, Unknown, View};
use phonate_core::spec::{BuildCtx, BuildElement, Checks, FieldProblem};
use phonate_core::PhysicalConstants;

use super::flanagan::RADIATION_PORTS;
use super::{parallel, Cx};

/// Beranek's compliance coefficient: C1 = 5.94·a³/(ρc²).
pub const BERANEK_C1_COEFFICIENT: f64 = 5.94;
/// The least-squares coefficient over ka ≤ 1.8 (REFERENCE §7.4, computed, not published).
pub const FITTED_C1_COEFFICIENT: f64 = 3.27;

/// The Stevens–Kasowski–Fant (1953) / Beranek (1954) four-element radiation
/// load from `in` to the atmosphere.
///
/// Network (a = √(A/π)): the mass M1 = 8ρ/(3π²a) (the end correction 8a/(3π))
/// from `in` to ground, in parallel with R2 = ρc/(πa²) in series with
/// R1 = 0.1404ρc/a² ∥ C1 = c1_coefficient·a³/(ρc²). Unknowns: the lip pressure
/// p, the mass flow U_M (M1·dU_M/dt = p) and the pressure p1 across R1 ∥ C1:
///
/// ```text
/// KCL at in:  U_M + (p − p1)/R2 = U
/// KCL at p1:  (p1 − p)/R2 + p1/R1 + C1·dp1/dt = 0
/// ```
///
/// Outputs: `flow` (U = U_M + (p − p1)/R2, cm³/s, into the load),
/// `radiated_pressure` (ρ/(4πr)·dU/dt at `mic_distance_cm`, the simple-source far
/// field, Stevens 1998; audio) and `pressure` (p).
#[phonate_core::node(
    kind = "stevens_radiation",
    summary = "Four-element radiation network M1 ∥ [R2 + (R1 ∥ C1)] (Stevens-Kasowski-Fant 1953 as Beranek's piston analogue)",
    citation = "Stevens, Kasowski & Fant (1953), attribution unverified; values Beranek (1954) §5",
    ports = RADIATION_PORTS,
    example = r#"{"stevens_radiation": (area_cm2: 5.0, mic_distance_cm: 25.0)}"#
)]
#[derive(Clone, Debug, PartialEq)]
pub struct StevensRadiationSpec {
    /// mouth area A
    #[param(unit = "cm^2", range = "> 0", default_text = "area of the connected tube end")]
    pub area_cm2: Option<f64>,
    /// microphone distance r for the radiated pressure
    #[param(unit = "cm", range = positive, default = 25.0, typical = between(1.0, 1000.0))] // the far-field pressure formula (REFERENCE.md §7) needs r beyond the mouth radius (1.3 cm at 5 cm²)
    pub mic_distance_cm: f64,
    /// C1 = c1_coefficient·a³/(ρc²); 5.94 Beranek (1954), 3.27 fitted over ka <= 1.8
    #[param(unit = "-", range = positive, default = BERANEK_C1_COEFFICIENT, default_text = "5.94")]
    pub c1_coefficient: f64,
}

/// The four element values of the network for mouth area `area_cm2`.
#[derive(Copy, Clone, Debug, PartialEq)]
pub struct StevensValues {
    /// Radiation mass M1, g/cm⁴.
    pub m1_g_cm4: f64,
    /// Series resistance R2 = ρc/A, dyn·s/cm⁵.
    pub r2_dyn_s_cm5: f64,
    /// Shunted resistance R1, dyn·s/cm⁵.
    pub r1_dyn_s_cm5: f64,
    /// Compliance C1, cm⁵/dyn.
    pub c1_cm5_dyn: f64,
}

/// Element values (Beranek 1954) with C1 = `c1_coefficient`·a³/(ρc²).
pub fn stevens_values(k: &PhysicalConstants, area_cm2: f64, c1_coefficient: f64) -> StevensValues {
    let a = (area_cm2 / PI).sqrt();
    StevensValues {
        m1_g_cm4: 8.0 * k.rho_g_cm3 / (3.0 * PI * PI * a),
        r2_dyn_s_cm5: k.rho_c() / (PI * a * a),
        r1_dyn_s_cm5: 0.1404 * k.rho_c() / (a * a),
        c1_cm5_dyn: c1_coefficient * a * a * a / k.rho_c2(),
    }
}

/// The analytic impedance of the network at the Laplace variable `s`:
/// Z = sM1 ∥ [R2 + R1/(1 + sR1C1)], dyn·s/cm⁵.
pub fn stevens_impedance(v: &StevensValues, s: Complex) -> Complex {
    let s = Cx::from(s);
    let zm = s * Cx(v.m1_g_cm4, 0.0);
    let za = Cx(v.r1_dyn_s_cm5, 0.0) / (Cx(1.0, 0.0) + s * Cx(v.r1_dyn_s_cm5 * v.c1_cm5_dyn, 0.0));
    parallel(zm, Cx(v.r2_dyn_s_cm5, 0.0) + za).to()
}

impl BuildElement for StevensRadiationSpec {
    fn build_element(&self, ctx: &BuildCtx, mut c: Checks) -> Result<Box<dyn Element>, Vec<FieldProblem>> {
        let ends = super::mouth_and_pressure_scale(self.area_cm2, self.mic_distance_cm, ctx, &mut c);
        c.into_result()?;
        let (a, scale) = ends.expect("checked above");
        let values = stevens_values(ctx.constants, a, self.c1_coefficient);
        Ok(Box::new(StevensRadiation { values, area_cm2: a, pressure_scale: scale, p: Unknown::GROUND, u_m: Unknown::GROUND, p1: Unknown::GROUND, e: [None; 7] }))
    }
}

/// The runtime load.
pub struct StevensRadiation {
    pub values: StevensValues,
    pub area_cm2: f64,
    pressure_scale: f64,
    p: Unknown,
    u_m: Unknown,
    p1: Unknown,
    e: [Option<Entry>; 7],
}

impl Element for StevensRadiation {
    fn setup(&mut self, s: &mut Setup) {
        self.p = s.port(0);
        self.u_m = s.unknown("u_mass", Quantity::Flow);
        self.p1 = s.unknown("p_r1", Quantity::Pressure);
        let (p, u, p1) = (self.p, self.u_m, self.p1);
        self.e = [
            Some(s.entry(p, p)),
            Some(s.entry(p, p1)),
            Some(s.entry(p, u)),
            Some(s.entry(u, p)),
            Some(s.entry(u, u)),
            Some(s.entry(p1, p)),
            Some(s.entry(p1, p1)),
        ];
    }
    fn stamp_linear(&self, s: &mut LinearStamp) {
        let e = |i: usize| self.e[i].unwrap();
        let v = &self.values;
        let g2 = 1.0 / v.r2_dyn_s_cm5;
        // Row p (KCL into the load): (p − p1)/R2 + U_M.
        s.g(e(0), g2);
        s.g(e(1), -g2);
        s.g(e(2), 1.0);
        // Row U_M: M1·dU_M/dt − p = 0.
        s.g(e(3), -1.0);
        s.c(e(4), v.m1_g_cm4);
        // Row p1: (p1 − p)/R2 + p1/R1 + C1·dp1/dt = 0.
        s.g(e(5), -g2);
        s.g(e(6), g2 + 1.0 / v.r1_dyn_s_cm5);
        s.c(e(6), v.c1_cm5_dyn);
    }
    fn outputs(&self) -> Vec<OutputInfo> {
        super::radiation_outputs(self.pressure_scale)
    }
    fn output(&self, idx: usize, v: &View) -> f64 {
        match idx {
            0 => (v.x(self.p) - v.x(self.p1)) / self.values.r2_dyn_s_cm5 + v.x(self.u_m),
            _ => v.x(self.p),
        }
    }
    fn ac_output(&self, idx: usize, ctx: &mut AcOutput) -> bool {
        let k = match idx {
            0 => Cx(1.0, 0.0),
            1 => Cx(0.0, ctx.omega() * self.pressure_scale),
            _ => {
                ctx.term(self.p, Complex { re: 1.0, im: 0.0 });
                return true;
            }
        };
        let g2 = Cx(1.0 / self.values.r2_dyn_s_cm5, 0.0);
        ctx.term(self.p, (k * g2).to());
        ctx.term(self.p1, (k * g2 * Cx(-1.0, 0.0)).to());
        ctx.term(self.u_m, k.to());
        true
    }
    fn stored_energy(&self, v: &View) -> f64 {
        0.5 * self.values.m1_g_cm4 * v.x(self.u_m).powi(2) + 0.5 * self.values.c1_cm5_dyn * v.x(self.p1).powi(2)
    }
    fn netlist(&self, w: &mut SpiceWriter) -> bool {
        let p = w.node(self.p);
        let x = w.internal("sense");
        let n1 = w.internal("r1");
        let v = w.voltage_source(&p, &x, "0");
        w.inductor(&x, "0", self.values.m1_g_cm4);
        w.resistor(&x, &n1, self.values.r2_dyn_s_cm5);
        w.resistor(&n1, "0", self.values.r1_dyn_s_cm5);
        w.capacitor(&n1, "0", self.values.c1_cm5_dyn);
        w.measure("flow", format!("i({v})"));
        w.measure("pressure", format!("v({p})"));
        true
    }
    fn metadata(&self) -> Vec<(&'static str, String)> {
        let v = &self.values;
        vec![
            ("area_cm2", format!("{}", self.area_cm2)),
            ("m1_g_cm4", format!("{}", v.m1_g_cm4)),
            ("r1_dyn_s_cm5", format!("{}", v.r1_dyn_s_cm5)),
            ("r2_dyn_s_cm5", format!("{}", v.r2_dyn_s_cm5)),
            ("c1_cm5_dyn", format!("{}", v.c1_cm5_dyn)),
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::radiation::flanagan::flanagan_values;

    #[test]
    fn when_stevens_resistors_summed_expect_flanagans_resistance() {
        // R1 + R2 = 128ρc/(9π³a²) = 128ρc/(9π²A): both loads share the piston's
        // (ka)²/2 low-frequency resistance. 2e-4 relative: 0.1404 is Beranek's
        // 4-digit rounding of 128/(9π³) − 1/π = 0.140369.
        let k = PhysicalConstants::default();
        for a in [1.0, 5.0, 8.0] {
            let v = stevens_values(&k, a, BERANEK_C1_COEFFICIENT);
            let (r, l) = flanagan_values(&k, a);
            assert!(((v.r1_dyn_s_cm5 + v.r2_dyn_s_cm5) / r - 1.0).abs() < 2e-4);
            // M1 = 8ρ/(3π²a) is the same end-correction mass as Flanagan's L_r (exactly).
            assert!((v.m1_g_cm4 / l - 1.0).abs() < 1e-12);
        }
    }
}
