//! Kinematic (ribbon) displacement of the medial fold surface: the Childers–Wu
//! ribbon model (Childers App. A10.6, Fig. A10.30) and Titze's (1984, 1989)
//! four-parameter model (Fig. A10.20).
//!
//! Coordinates (Childers A10.4.3, Fig. A10.30a): `y` along the length of the
//! glottis, 0 at the posterior (arytenoid) end to `L` at the anterior
//! commissure; `z` through the depth of the fold, 0 at the inferior edge to `T`
//! at the superior edge; ξ(y, z, t) is the lateral distance of one fold's medial
//! surface from the glottal midline, cm. Left–right symmetry is assumed
//! (A10.6.4), so the glottal width is 2ξ; ξ ≤ 0 means the folds touch
//! (they are allowed to overlap, A10.7.2).

use std::f64::consts::PI;

use serde::{Deserialize, Serialize};

/// A problem with one parameter (field name as in the RON spec).
#[derive(Clone, Debug, PartialEq)]
pub struct ParamProblem {
    pub field: &'static str,
    pub message: String,
}

fn check_positive(p: &mut Vec<ParamProblem>, field: &'static str, v: f64) {
    if !v.is_finite() || v <= 0.0 {
        p.push(ParamProblem { field, message: format!("must be finite and > 0, got {v}") });
    }
}

fn check_finite(p: &mut Vec<ParamProblem>, field: &'static str, v: f64) {
    if !v.is_finite() {
        p.push(ParamProblem { field, message: format!("must be finite, got {v}") });
    }
}

/// A prescribed fold motion ξ(y, z, t).
pub trait FoldDisplacement {
    /// Lateral displacement of the medial surface from the midline, cm.
    fn displacement_cm(&self, y_cm: f64, z_cm: f64, t_s: f64) -> f64;
    /// Length L of the glottis, cm.
    fn length_cm(&self) -> f64;
    /// Thickness T of the fold (vertical depth of the medial surface), cm.
    fn thickness_cm(&self) -> f64;
    /// Vibration frequency f, Hz (one cycle lasts 1/f).
    fn f0_hz(&self) -> f64;
    /// The motion at (y, z) as ξ = s + a·sin(2πf·t − θ), returned as (s, a, θ)
    /// in cm, cm, rad, when the model has that single-harmonic form (both the
    /// Childers–Wu and Titze models do); lets a grid be evaluated with two
    /// multiply-adds per point ([`crate::glottogram::GridEvaluator`]).
    fn harmonic_cm(&self, _y_cm: f64, _z_cm: f64) -> Option<(f64, f64, f64)> {
        None
    }
}

/// The Childers–Wu ribbon model, Childers Fig. A10.30(b):
///
/// ```text
/// ξ(y,z,t) = ξm (1 − y/L)(Qa + Qs − Qs z/T)
///          + ξm sin(π y/L) sin(2π f t − φv z/T − φh y/L − φm)
/// ```
///
/// The first term is the pre-phonatory shape (A10.6.4.1) with
/// Qa = ξ02/ξm (A10.6.4.3) and Qs = (ξ01 − ξ02)/ξm (A10.6.4.4): a trapezoidal
/// vertical profile that narrows linearly to zero at the anterior commissure.
/// The second is the dynamic displacement.
///
/// **The sin(πy/L) factor.** The brief's printed equations A10.6.4.2 and
/// A10.6.4.5 omit it, but the sentence introducing A10.6.4.2 ("the displacement at
/// the anterior and posterior boundaries is zero (i.e., fixed), and … the
/// displacement between these boundary points is sinusoidal") and Figure
/// A10.30(b) keep it, as does Titze's model it is built on (Fig. A10.20, h1). We
/// follow the figure: without the factor the ends of the ribbon would move by ξm,
/// contradicting the fixed ends of A10.4.3.
///
/// | field | unit | typical range | default in `ribbon_glottis` |
/// |---|---|---|---|
/// | `f0_hz` | Hz | 50–500 | required |
/// | `xi_m_cm` | cm | 0.02–0.2 (ξm, maximum excursion) | required |
/// | `qa` | – | −0.5–2 (abduction quotient ξ02/ξm) | required |
/// | `qs` | – | −1–3 (shape quotient (ξ01 − ξ02)/ξm) | required |
/// | `phi_v_rad` | rad | 0–π (vertical phase delay) | required |
/// | `phi_h_rad` | rad | 0–π (horizontal, posterior-to-anterior phase delay) | required |
/// | `phi_m_rad` | rad | (adjustment phasing) | π/4 (A10.6.3) |
/// | `length_cm` | cm | 0.8–2 (L) | required |
/// | `thickness_cm` | cm | 0.1–0.5 (T) | required |
///
/// ```ron
/// (f0_hz: 120.0, xi_m_cm: 0.1, qa: 0.0, qs: 0.5, phi_v_rad: 1.5707963, phi_h_rad: 0.5235988,
///  phi_m_rad: 0.7853982, length_cm: 1.4, thickness_cm: 0.3)
/// ```
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RibbonParams {
    pub f0_hz: f64,
    pub xi_m_cm: f64,
    pub qa: f64,
    pub qs: f64,
    pub phi_v_rad: f64,
    pub phi_h_rad: f64,
    pub phi_m_rad: f64,
    pub length_cm: f64,
    pub thickness_cm: f64,
}

/// The adjustment phasing of A10.6.3: "The value of ϕm is set to π/4 in our model."
pub const DEFAULT_PHI_M_RAD: f64 = PI / 4.0;

impl RibbonParams {
    /// Every invalid field (non-finite values; non-positive f, ξm, L, T).
    /// Quotients and phases may be of either sign: Qa < 0 presses the folds
    /// together, Qs < 0 is a divergent glottis.
    pub fn problems(&self) -> Vec<ParamProblem> {
        let mut p = Vec::new();
        check_positive(&mut p, "f0_hz", self.f0_hz);
        check_positive(&mut p, "xi_m_cm", self.xi_m_cm);
        check_finite(&mut p, "qa", self.qa);
        check_finite(&mut p, "qs", self.qs);
        check_finite(&mut p, "phi_v_rad", self.phi_v_rad);
        check_finite(&mut p, "phi_h_rad", self.phi_h_rad);
        check_finite(&mut p, "phi_m_rad", self.phi_m_rad);
        check_positive(&mut p, "length_cm", self.length_cm);
        check_positive(&mut p, "thickness_cm", self.thickness_cm);
        p
    }
    /// Pre-phonatory half-widths at the vocal process (y = 0): inferior ξ01 and
    /// superior ξ02, cm (A10.6.4.3–4 solved for ξ01, ξ02).
    pub fn prephonatory_edges_cm(&self) -> (f64, f64) {
        (self.xi_m_cm * (self.qa + self.qs), self.xi_m_cm * self.qa)
    }
}

impl FoldDisplacement for RibbonParams {
    fn displacement_cm(&self, y_cm: f64, z_cm: f64, t_s: f64) -> f64 {
        let u = y_cm / self.length_cm;
        let v = z_cm / self.thickness_cm;
        let static_part = (1.0 - u) * (self.qa + self.qs - self.qs * v);
        let phase = 2.0 * PI * self.f0_hz * t_s - self.phi_v_rad * v - self.phi_h_rad * u - self.phi_m_rad;
        self.xi_m_cm * (static_part + (PI * u).sin() * phase.sin())
    }
    fn harmonic_cm(&self, y_cm: f64, z_cm: f64) -> Option<(f64, f64, f64)> {
        let u = y_cm / self.length_cm;
        let v = z_cm / self.thickness_cm;
        let s = self.xi_m_cm * (1.0 - u) * (self.qa + self.qs - self.qs * v);
        Some((s, self.xi_m_cm * (PI * u).sin(), self.phi_v_rad * v + self.phi_h_rad * u + self.phi_m_rad))
    }
    fn length_cm(&self) -> f64 {
        self.length_cm
    }
    fn thickness_cm(&self) -> f64 {
        self.thickness_cm
    }
    fn f0_hz(&self) -> f64 {
        self.f0_hz
    }
}

/// Titze's (1984, 1989) four-parameter kinematic model, Childers Fig. A10.20:
///
/// ```text
/// d(y,z,t) = 2 A [h0(y,z) + h1(y,z,t)]                      (glottal width, 2ξ)
/// h0 = [Qa + (Qs − 4 Qb z/T)(1 − z/T)] (1 − y/L)
/// h1 = sin(π y/L) sin(ω t − ω z/c),   ω z/c = 2π Qp z/T
/// ```
///
/// A = ξm is the unit amplitude; Qb the bulging quotient; the phase quotient
/// Qp = φ/(2π) (Titze 1984 eq. 10; REFERENCE §4.1) replaces the mucosal wave
/// speed c by the vertical phase difference φ = ωT/c across the thickness. With
/// Qb = 0 this is the Childers–Wu model with φv = 2πQp, φh = φm = 0.
///
/// | field | unit | typical range |
/// |---|---|---|
/// | `f0_hz` | Hz | 50–500 |
/// | `xi_m_cm` | cm | 0.02–0.2 |
/// | `qa`, `qs` | – | as [`RibbonParams`] |
/// | `qb` | – | 0–1 (bulging quotient) |
/// | `qp` | – | 0–0.5 (phase quotient) |
/// | `length_cm`, `thickness_cm` | cm | as [`RibbonParams`] |
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TitzeParams {
    pub f0_hz: f64,
    pub xi_m_cm: f64,
    pub qa: f64,
    pub qs: f64,
    pub qb: f64,
    pub qp: f64,
    pub length_cm: f64,
    pub thickness_cm: f64,
}

impl TitzeParams {
    pub fn problems(&self) -> Vec<ParamProblem> {
        let mut p = Vec::new();
        check_positive(&mut p, "f0_hz", self.f0_hz);
        check_positive(&mut p, "xi_m_cm", self.xi_m_cm);
        check_finite(&mut p, "qa", self.qa);
        check_finite(&mut p, "qs", self.qs);
        check_finite(&mut p, "qb", self.qb);
        check_finite(&mut p, "qp", self.qp);
        check_positive(&mut p, "length_cm", self.length_cm);
        check_positive(&mut p, "thickness_cm", self.thickness_cm);
        p
    }
}

impl FoldDisplacement for TitzeParams {
    fn displacement_cm(&self, y_cm: f64, z_cm: f64, t_s: f64) -> f64 {
        let u = y_cm / self.length_cm;
        let v = z_cm / self.thickness_cm;
        let h0 = (self.qa + (self.qs - 4.0 * self.qb * v) * (1.0 - v)) * (1.0 - u);
        let h1 = (PI * u).sin() * (2.0 * PI * (self.f0_hz * t_s - self.qp * v)).sin();
        // d = 2A(h0 + h1) is the glottal width; one fold moves by half of it.
        self.xi_m_cm * (h0 + h1)
    }
    fn harmonic_cm(&self, y_cm: f64, z_cm: f64) -> Option<(f64, f64, f64)> {
        let u = y_cm / self.length_cm;
        let v = z_cm / self.thickness_cm;
        let h0 = (self.qa + (self.qs - 4.0 * self.qb * v) * (1.0 - v)) * (1.0 - u);
        Some((self.xi_m_cm * h0, self.xi_m_cm * (PI * u).sin(), 2.0 * PI * self.qp * v))
    }
    fn length_cm(&self) -> f64 {
        self.length_cm
    }
    fn thickness_cm(&self) -> f64 {
        self.thickness_cm
    }
    fn f0_hz(&self) -> f64 {
        self.f0_hz
    }
}

/// Either kinematic model, for nodes and commands that let the user choose.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum FoldKinematics {
    ChildersWu(RibbonParams),
    Titze1984(TitzeParams),
}

impl FoldDisplacement for FoldKinematics {
    fn displacement_cm(&self, y_cm: f64, z_cm: f64, t_s: f64) -> f64 {
        match self {
            FoldKinematics::ChildersWu(p) => p.displacement_cm(y_cm, z_cm, t_s),
            FoldKinematics::Titze1984(p) => p.displacement_cm(y_cm, z_cm, t_s),
        }
    }
    fn harmonic_cm(&self, y_cm: f64, z_cm: f64) -> Option<(f64, f64, f64)> {
        match self {
            FoldKinematics::ChildersWu(p) => p.harmonic_cm(y_cm, z_cm),
            FoldKinematics::Titze1984(p) => p.harmonic_cm(y_cm, z_cm),
        }
    }
    fn length_cm(&self) -> f64 {
        match self {
            FoldKinematics::ChildersWu(p) => p.length_cm,
            FoldKinematics::Titze1984(p) => p.length_cm,
        }
    }
    fn thickness_cm(&self) -> f64 {
        match self {
            FoldKinematics::ChildersWu(p) => p.thickness_cm,
            FoldKinematics::Titze1984(p) => p.thickness_cm,
        }
    }
    fn f0_hz(&self) -> f64 {
        match self {
            FoldKinematics::ChildersWu(p) => p.f0_hz,
            FoldKinematics::Titze1984(p) => p.f0_hz,
        }
    }
}

/// The M × N grid of A10.7.1.3: M ducts along the length, N levels through the depth.
///
/// Duct j (0-based) is centred at y_j = (j + ½)L/M, so the discrete sums are the
/// midpoint rule of A10.7.1.2; level k sits at z_k = k·T/(N − 1), so both the
/// inferior (z = 0) and superior (z = T) edges, where the minimum of a trapezoidal
/// profile usually lies, are sampled.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Grid {
    /// M ≥ 1.
    pub n_length: usize,
    /// N ≥ 2.
    pub n_depth: usize,
}

impl Default for Grid {
    /// 40 × 20: the area waveform moves by < 0.1% RMS when both are doubled
    /// (test `when_grid_doubled_expect_area_change_below_half_percent`).
    fn default() -> Self {
        Grid { n_length: 40, n_depth: 20 }
    }
}

impl Grid {
    pub fn problems(&self) -> Vec<ParamProblem> {
        let mut p = Vec::new();
        if self.n_length < 1 {
            p.push(ParamProblem { field: "n_length", message: format!("must be >= 1, got {}", self.n_length) });
        }
        if self.n_depth < 2 {
            p.push(ParamProblem { field: "n_depth", message: format!("must be >= 2 (both edges), got {}", self.n_depth) });
        }
        p
    }
    pub fn y_cm(&self, length_cm: f64, j: usize) -> f64 {
        (j as f64 + 0.5) * length_cm / self.n_length as f64
    }
    pub fn z_cm(&self, thickness_cm: f64, k: usize) -> f64 {
        k as f64 * thickness_cm / (self.n_depth - 1) as f64
    }
    /// Trapezoid weight of level k as a fraction of T (½Δz at the edges, Δz inside).
    pub fn z_weight(&self, k: usize) -> f64 {
        let dz = 1.0 / (self.n_depth - 1) as f64;
        if k == 0 || k + 1 == self.n_depth {
            0.5 * dz
        } else {
            dz
        }
    }
}

/// ξ on the grid at time `t_s`, row-major: `out[j * N + k]` = ξ(y_j, z_k, t), cm.
pub fn displacement_grid_cm(kin: &impl FoldDisplacement, grid: &Grid, t_s: f64) -> Vec<f64> {
    let (l, th) = (kin.length_cm(), kin.thickness_cm());
    let mut out = Vec::with_capacity(grid.n_length * grid.n_depth);
    for j in 0..grid.n_length {
        for k in 0..grid.n_depth {
            out.push(kin.displacement_cm(grid.y_cm(l, j), grid.z_cm(th, k), t_s));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ribbon() -> RibbonParams {
        RibbonParams { f0_hz: 120.0, xi_m_cm: 0.1, qa: 0.2, qs: 0.5, phi_v_rad: 1.0, phi_h_rad: 0.5, phi_m_rad: DEFAULT_PHI_M_RAD, length_cm: 1.4, thickness_cm: 0.3 }
    }

    #[test]
    fn when_at_fixed_ends_expect_prephonatory_shape_only() {
        // sin(πy/L) = 0 at y = 0 and y = L: the ribbon's ends do not move
        // (A10.4.3), so ξ(0, z, t) = ξm(Qa + Qs − Qs z/T) and ξ(L, z, t) = 0.
        let p = ribbon();
        let (x01, x02) = p.prephonatory_edges_cm();
        for &t in &[0.0, 0.001, 0.0042] {
            assert!((p.displacement_cm(0.0, 0.0, t) - x01).abs() < 1e-15);
            assert!((p.displacement_cm(0.0, p.thickness_cm, t) - x02).abs() < 1e-15);
            // sin(π) ≈ 1.2e-16: |ξ(L)| ≤ ξm·1.3e-16.
            assert!(p.displacement_cm(p.length_cm, 0.1, t).abs() < 1e-16);
        }
    }

    #[test]
    fn when_titze_without_bulge_expect_childers_wu_with_vertical_phase_only() {
        // Fig. A10.20 with Qb = 0 and ωz/c = 2πQp z/T is Fig. A10.30 with
        // φv = 2πQp, φh = φm = 0: identical to rounding (1e-15 cm).
        let t = TitzeParams { f0_hz: 130.0, xi_m_cm: 0.12, qa: 0.3, qs: 0.8, qb: 0.0, qp: 0.2, length_cm: 1.2, thickness_cm: 0.3 };
        let c = RibbonParams { f0_hz: 130.0, xi_m_cm: 0.12, qa: 0.3, qs: 0.8, phi_v_rad: 2.0 * PI * 0.2, phi_h_rad: 0.0, phi_m_rad: 0.0, length_cm: 1.2, thickness_cm: 0.3 };
        for i in 0..50 {
            let (y, z, tt) = (0.024 * i as f64, 0.006 * i as f64, 1.3e-4 * i as f64);
            assert!((t.displacement_cm(y, z, tt) - c.displacement_cm(y, z, tt)).abs() < 1e-15);
        }
    }

    #[test]
    fn when_params_bad_expect_every_field_reported() {
        let mut p = ribbon();
        p.f0_hz = 0.0;
        p.xi_m_cm = -1.0;
        p.qa = f64::NAN;
        p.thickness_cm = f64::INFINITY;
        let fields: Vec<_> = p.problems().iter().map(|q| q.field).collect();
        assert_eq!(fields, ["f0_hz", "xi_m_cm", "qa", "thickness_cm"]);
        assert_eq!(Grid { n_length: 0, n_depth: 1 }.problems().len(), 2);
    }
}
