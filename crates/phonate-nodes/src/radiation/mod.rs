//! Radiation loads at the lips.
//!
//! Time-domain loads: [`flanagan`] (parallel R-L) and [`stevens`] (the
//! four-element network). AC-only reference: [`piston`] (the exact baffled
//! piston, J1 and Struve H1 from [`bessel`]). Reference curve for plots:
//! [`sphere`] (a piston in a 9 cm sphere, tabulated). [`microphone`] adds the
//! lip and nostril flows into one far-field pressure. All loads share the field
//! names `area_cm2` and `mic_distance_cm` and the outputs `flow`,
//! `radiated_pressure` and `pressure`, so a graph swaps them by the kind tag.

pub mod bessel;
pub mod flanagan;
pub mod microphone;
pub mod piston;
pub mod sphere;
pub mod stevens;

use phonate_core::element::{Complex, OutputInfo, OutputKind};
use phonate_core::spec::{BuildCtx, Checks, FieldProblem};

/// The mouth area: the node's own `area_cm2`, else the area of the tube it terminates.
pub fn mouth_area(own: Option<f64>, ctx: &BuildCtx) -> Result<f64, FieldProblem> {
    match own.or(ctx.adjacent_area_cm2.first().copied().flatten()) {
        Some(a) if a.is_finite() && a > 0.0 => Ok(a),
        Some(a) => Err(FieldProblem::field("area_cm2", format!("must be > 0, got {a}"))),
        None => Err(FieldProblem::field("area_cm2", "not given, and no tube is connected to take the mouth area from")),
    }
}

/// The mouth area and the radiated-pressure scale ρ/(4πr) of a load (the
/// simple-source far field, Stevens 1998), checking the area into `c` (the
/// declared range of `mic_distance_cm` checks the distance); None when either
/// is invalid.
pub fn mouth_and_pressure_scale(area_cm2: Option<f64>, mic_distance_cm: f64, ctx: &BuildCtx, c: &mut Checks) -> Option<(f64, f64)> {
    let a = match mouth_area(area_cm2, ctx) {
        Ok(a) => Some(a),
        Err(p) => {
            c.problems.push(p);
            None
        }
    };
    let scale = ctx.constants.rho_g_cm3 / (4.0 * std::f64::consts::PI * mic_distance_cm);
    a.filter(|_| mic_distance_cm.is_finite() && mic_distance_cm > 0.0).map(|a| (a, scale))
}

/// The outputs every radiation load offers, in this order: `flow` (the lip
/// volume velocity), `radiated_pressure` (`pressure_scale` × its derivative,
/// audio) and `pressure` (at the lips).
pub fn radiation_outputs(pressure_scale: f64) -> Vec<OutputInfo> {
    vec![
        OutputInfo::instant("flow", "cm3_s"),
        OutputInfo { name: "radiated_pressure", unit: "dyn_cm2", kind: OutputKind::Derivative { of: 0, scale: pressure_scale }, audio: true },
        OutputInfo::instant("pressure", "dyn_cm2"),
    ]
}

/// Minimal complex arithmetic for the analytic impedances (no dependency needed).
#[derive(Copy, Clone, Debug, PartialEq)]
pub(crate) struct Cx(pub f64, pub f64);

impl Cx {
    pub fn from(c: Complex) -> Cx {
        Cx(c.re, c.im)
    }
    pub fn to(self) -> Complex {
        Complex { re: self.0, im: self.1 }
    }
    pub fn inv(self) -> Cx {
        let d = self.0 * self.0 + self.1 * self.1;
        Cx(self.0 / d, -self.1 / d)
    }
}
impl std::ops::Add for Cx {
    type Output = Cx;
    fn add(self, o: Cx) -> Cx {
        Cx(self.0 + o.0, self.1 + o.1)
    }
}
impl std::ops::Mul for Cx {
    type Output = Cx;
    fn mul(self, o: Cx) -> Cx {
        Cx(self.0 * o.0 - self.1 * o.1, self.0 * o.1 + self.1 * o.0)
    }
}
impl std::ops::Div for Cx {
    type Output = Cx;
    fn div(self, o: Cx) -> Cx {
        let d = o.0 * o.0 + o.1 * o.1;
        Cx((self.0 * o.0 + self.1 * o.1) / d, (self.1 * o.0 - self.0 * o.1) / d)
    }
}

/// Two impedances in parallel.
pub(crate) fn parallel(a: Cx, b: Cx) -> Cx {
    a * b / (a + b)
}

/// s = jω: the Laplace variable on the imaginary axis.
pub fn s_of_omega(omega: f64) -> Complex {
    Complex { re: 0.0, im: omega }
}

/// The Laplace variable the trapezoidal rule puts in place of jω: the bilinear
/// transform s = (2/dt)(1 − z⁻¹)/(1 + z⁻¹) at z = e^{jω dt} is s = j(2/dt)·tan(ω dt/2).
pub fn s_trapezoidal(omega: f64, dt_s: f64) -> Complex {
    Complex { re: 0.0, im: 2.0 / dt_s * (0.5 * omega * dt_s).tan() }
}
