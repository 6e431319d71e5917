//! The exact radiation impedance of a rigid circular piston in an infinite
//! baffle (Rayleigh 1896 §302; Kinsler & Frey; Beranek 1954 eq. 5.20; Flanagan
//! 1972 §3.4; REFERENCE §7.2), its low-frequency approximation, and an AC-only
//! load node that applies it, so formants can be computed with the exact load.
//!
//! Z(ω) = (ρc/A)·[1 − 2J1(2ka)/(2ka) + j·2H1(2ka)/(2ka)],  a = √(A/π), k = ω/c,
//! with J1 the Bessel and H1 the Struve function of order 1 ([`super::bessel`]).
//! Low frequency (ka ≪ 1): Z ≈ (ρc/A)·[(ka)²/2 + j·8ka/(3π)].

use std::f64::consts::PI;

use phonate_core::element::{AcOutput, AcStamp, Complex, Element, Entry, OutputInfo, Setup, Unknown, View};
use phonate_core::spec::{BuildCtx, BuildElement, Checks, FieldProblem};
use phonate_core::PhysicalConstants;

use super::bessel::{piston_reactance_function, piston_resistance_function};
use super::flanagan::RADIATION_PORTS;
use super::Cx;

/// Piston radius a = √(A/π), cm.
pub fn piston_radius_cm(area_cm2: f64) -> f64 {
    (area_cm2 / PI).sqrt()
}

/// ka of a piston of area `area_cm2` at `f_hz`.
pub fn ka(k: &PhysicalConstants, area_cm2: f64, f_hz: f64) -> f64 {
    2.0 * PI * f_hz / k.c_cm_s * piston_radius_cm(area_cm2)
}

/// The exact baffled-piston impedance Z = p/U, dyn·s/cm⁵, at `f_hz` ≥ 0.
pub fn baffled_piston_impedance(k: &PhysicalConstants, area_cm2: f64, f_hz: f64) -> Complex {
    let z0 = k.rho_c() / area_cm2;
    let x = 2.0 * ka(k, area_cm2, f_hz);
    Complex { re: z0 * piston_resistance_function(x), im: z0 * piston_reactance_function(x) }
}

/// The low-frequency approximation (ρc/A)·[(ka)²/2 + j·8ka/(3π)], dyn·s/cm⁵.
pub fn low_frequency_piston_impedance(k: &PhysicalConstants, area_cm2: f64, f_hz: f64) -> Complex {
    let z0 = k.rho_c() / area_cm2;
    let ka = ka(k, area_cm2, f_hz);
    Complex { re: z0 * 0.5 * ka * ka, im: z0 * 8.0 * ka / (3.0 * PI) }
}

/// The exact baffled-piston radiation load from `in` to the atmosphere, for AC
/// analysis only (its impedance has no finite lumped network, so the transient
/// solver refuses it with a clear error; use `flanagan_radiation` or
/// `stevens_radiation` in the time domain).
///
/// AC stamp: the admittance Y(ω) = 1/Z(ω) of the equation above between `in`
/// and ground. At ω = 0 the load is a short to the atmosphere (Z → 0); it is
/// stamped as a conductance of 1e15·A/(ρc) there.
///
/// Outputs, with the same names as the other radiation loads: `flow` (U = Y·p,
/// cm³/s, into the load), `radiated_pressure` (jωρU/(4πr) at `mic_distance_cm`,
/// the simple-source far field) and `pressure` (p at the lips).
#[phonate_core::node(
    kind = "piston_radiation",
    summary = "Exact baffled piston Z = (ρc/A)[1 − 2J1(2ka)/(2ka) + j2H1(2ka)/(2ka)] (AC analysis only)",
    citation = "Rayleigh (1896) §302; Beranek (1954) eq. 5.20; Flanagan (1972) §3.4",
    ports = RADIATION_PORTS,
    example = r#"{"piston_radiation": (area_cm2: 5.0, mic_distance_cm: 25.0)}"#
)]
#[derive(Clone, Debug, PartialEq)]
pub struct PistonRadiationSpec {
    /// mouth area A
    #[param(unit = "cm^2", range = "> 0", default_text = "area of the connected tube end")]
    pub area_cm2: Option<f64>,
    /// microphone distance r for the radiated pressure
    #[param(unit = "cm", range = positive, default = 25.0, typical = between(1.0, 1000.0))] // the far-field pressure formula (REFERENCE.md §7) needs r beyond the mouth radius (1.3 cm at 5 cm²)
    pub mic_distance_cm: f64,
}

impl BuildElement for PistonRadiationSpec {
    fn build_element(&self, ctx: &BuildCtx, mut c: Checks) -> Result<Box<dyn Element>, Vec<FieldProblem>> {
        let ends = super::mouth_and_pressure_scale(self.area_cm2, self.mic_distance_cm, ctx, &mut c);
        c.into_result()?;
        let (a, scale) = ends.expect("checked above");
        Ok(Box::new(PistonRadiation { constants: ctx.constants.clone(), area_cm2: a, pressure_scale: scale, p: Unknown::GROUND, e: None }))
    }
}

/// The runtime AC-only load.
pub struct PistonRadiation {
    constants: PhysicalConstants,
    pub area_cm2: f64,
    pressure_scale: f64,
    p: Unknown,
    e: Option<Entry>,
}

impl PistonRadiation {
    /// Y(ω) = 1/Z(ω), cm⁵/(dyn·s).
    fn admittance(&self, omega: f64) -> Cx {
        if omega <= 0.0 {
            return Cx(1e15 * self.area_cm2 / self.constants.rho_c(), 0.0);
        }
        Cx::from(baffled_piston_impedance(&self.constants, self.area_cm2, omega / (2.0 * PI))).inv()
    }
}

impl Element for PistonRadiation {
    fn setup(&mut self, s: &mut Setup) {
        self.p = s.port(0);
        self.e = Some(s.entry(self.p, self.p));
    }
    fn transient_capable(&self) -> bool {
        false
    }
    fn stamp_ac(&self, s: &mut AcStamp) {
        if let Some(e) = self.e {
            s.add(e, self.admittance(s.omega()).to());
        }
    }
    fn outputs(&self) -> Vec<OutputInfo> {
        super::radiation_outputs(self.pressure_scale)
    }
    fn output(&self, _idx: usize, _v: &View) -> f64 {
        // Never sampled: the transient solver refuses this element.
        f64::NAN
    }
    fn ac_output(&self, idx: usize, ctx: &mut AcOutput) -> bool {
        let omega = ctx.omega();
        let y = self.admittance(omega);
        let k = match idx {
            0 => y,
            1 => Cx(0.0, omega * self.pressure_scale) * y,
            _ => Cx(1.0, 0.0),
        };
        ctx.term(self.p, k.to());
        true
    }
    fn metadata(&self) -> Vec<(&'static str, String)> {
        vec![("area_cm2", format!("{}", self.area_cm2))]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `data/radiation_piston_normalised.csv`: exact Z·A/(ρc) against ka, computed
    /// independently with scipy's j1 and struve (REFERENCE §7), 6 decimals.
    #[test]
    fn when_exact_piston_expect_the_scipy_reference_table() {
        let text = include_str!("../../../../data/radiation_piston_normalised.csv");
        let mut n = 0;
        for line in text.lines().filter(|l| !l.starts_with('#') && !l.starts_with("ka")) {
            let v: Vec<f64> = line.split(',').map(|s| s.trim().parse().unwrap()).collect();
            let x = 2.0 * v[0];
            // 1e-6: the table is rounded to 6 decimals.
            assert!((piston_resistance_function(x) - v[1]).abs() < 1e-6, "R at ka {}: {} vs {}", v[0], piston_resistance_function(x), v[1]);
            assert!((piston_reactance_function(x) - v[2]).abs() < 1e-6, "X at ka {}: {} vs {}", v[0], piston_reactance_function(x), v[2]);
            n += 1;
        }
        assert!(n >= 60);
    }
}
