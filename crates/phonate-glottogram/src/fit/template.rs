//! The model side of the fit: the fast one-cycle template of the ribbon's
//! areas, the unit-box coordinates of the parameters, and the EGG gain.

use std::f64::consts::PI;

use super::{AreaMeasure, Bounds, FitConfig};
use crate::kinematics::Grid;

/// The shape parameters (everything but f0, φm and the EGG gain).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Shape {
    pub(super) xi_m_cm: f64,
    pub(super) qa: f64,
    pub(super) qs: f64,
    pub(super) phi_v_rad: f64,
    pub(super) phi_h_rad: f64,
}

/// The ribbon's areas over one cycle at `n_phase` equally spaced phases
/// 2πft = 2π b/n_phase with φm = 0 (the waveform as a function of phase does not
/// depend on f0). Same discretization as [`crate::glottogram`], but with
/// sin(θ − ψ) = sinθ cosψ − cosθ sinψ so each cell costs a few flops.
pub(super) struct Template {
    grid: Grid,
    u: Vec<f64>,
    v: Vec<f64>,
    zw: Vec<f64>,
    sin_pi_u: Vec<f64>,
    sin_theta: Vec<f64>,
    cos_theta: Vec<f64>,
    // scratch, per cell
    stat: Vec<f64>,
    c: Vec<f64>,
    d: Vec<f64>,
    level: Vec<f64>,
}

impl Template {
    pub(super) fn new(grid: Grid, n_phase: usize) -> Template {
        let (m, n) = (grid.n_length, grid.n_depth);
        let theta = |b: usize| 2.0 * PI * b as f64 / n_phase as f64;
        let u: Vec<f64> = (0..m).map(|j| grid.y_cm(1.0, j)).collect();
        Template {
            grid,
            sin_pi_u: u.iter().map(|&x| (PI * x).sin()).collect(),
            u,
            v: (0..n).map(|k| grid.z_cm(1.0, k)).collect(),
            zw: (0..n).map(|k| grid.z_weight(k)).collect(),
            sin_theta: (0..n_phase).map(|b| theta(b).sin()).collect(),
            cos_theta: (0..n_phase).map(|b| theta(b).cos()).collect(),
            stat: vec![0.0; m * n],
            c: vec![0.0; m * n],
            d: vec![0.0; m * n],
            level: vec![0.0; n],
        }
    }

    /// Fills `area` (and `contact` when given) with one cycle, cm².
    pub(super) fn eval(&mut self, s: &Shape, cfg: &FitConfig, area: &mut [f64], mut contact: Option<&mut [f64]>) {
        let (m, n) = (self.grid.n_length, self.grid.n_depth);
        for j in 0..m {
            let (u, a) = (self.u[j], s.xi_m_cm * self.sin_pi_u[j]);
            for k in 0..n {
                let v = self.v[k];
                let psi = s.phi_v_rad * v + s.phi_h_rad * u;
                let (sp, cp) = psi.sin_cos();
                self.stat[j * n + k] = s.xi_m_cm * (1.0 - u) * (s.qa + s.qs - s.qs * v);
                self.c[j * n + k] = a * cp;
                self.d[j * n + k] = a * sp;
            }
        }
        let dy = cfg.length_cm / m as f64;
        for b in 0..self.sin_theta.len() {
            let (st, ct) = (self.sin_theta[b], self.cos_theta[b]);
            let (mut projected, mut contact_sum) = (0.0, 0.0);
            self.level.iter_mut().for_each(|x| *x = 0.0);
            for j in 0..m {
                let mut xi_min = f64::INFINITY;
                for k in 0..n {
                    let i = j * n + k;
                    let xi = self.stat[i] + self.c[i] * st - self.d[i] * ct;
                    xi_min = xi_min.min(xi);
                    self.level[k] += xi.max(0.0);
                    if xi <= 0.0 {
                        contact_sum += cfg.contact.weight(xi) * self.zw[k];
                    }
                }
                projected += xi_min.max(0.0);
            }
            area[b] = match cfg.area_measure {
                AreaMeasure::Projected => 2.0 * projected * dy,
                AreaMeasure::Minimum => 2.0 * self.level.iter().cloned().fold(f64::INFINITY, f64::min) * dy,
            };
            if let Some(c) = contact.as_deref_mut() {
                c[b] = contact_sum * dy * cfg.thickness_cm;
            }
        }
    }
}

/// Unit-box coordinates ↔ parameters. Layout: [ξm, Qa, Qs, φv, φh, (k2)], then in Stage B [f0, φm].
pub(super) fn lin(r: (f64, f64), x: f64) -> f64 {
    r.0 + (r.1 - r.0) * x
}
pub(super) fn shape_of(b: &Bounds, x: &[f64]) -> Shape {
    Shape { xi_m_cm: lin(b.xi_m_cm, x[0]), qa: lin(b.qa, x[1]), qs: lin(b.qs, x[2]), phi_v_rad: lin(b.phi_v_rad, x[3]), phi_h_rad: lin(b.phi_h_rad, x[4]) }
}
pub(super) fn k2_of(b: &Bounds, x: f64) -> f64 {
    (lin((b.egg_k2_cm2.0.ln(), b.egg_k2_cm2.1.ln()), x)).exp()
}

/// The least-squares EGG gain k1 of model shape `g` against the data, from their
/// dot product `mg` and ‖g‖² `gg`; 0 when they do not correlate positively (the
/// model EGG = k1/(c + k2) has k1 > 0, A10.7.3.1).
pub(super) fn egg_gain(mg: f64, gg: f64) -> f64 {
    if gg > 0.0 && mg > 0.0 {
        mg / gg
    } else {
        0.0
    }
}

/// Folds a coordinate back into the unit box by reflection at its walls (period 2).
pub(super) fn reflect(x: f64) -> f64 {
    let y = x.rem_euclid(2.0);
    if y > 1.0 {
        2.0 - y
    } else {
        y
    }
}

/// (k1, e_E) of measured EGG `m` against the model shape `g` = 1/(c + k2).
pub(super) fn egg_error(m: &[f64], g: &[f64]) -> (f64, f64) {
    let mg: f64 = m.iter().zip(g).map(|(a, b)| a * b).sum();
    let gg: f64 = g.iter().map(|b| b * b).sum();
    let k1 = egg_gain(mg, gg);
    let mean = m.iter().sum::<f64>() / m.len() as f64;
    let ac: f64 = m.iter().map(|a| (a - mean) * (a - mean)).sum();
    let res: f64 = m.iter().zip(g).map(|(a, b)| (a - k1 * b) * (a - k1 * b)).sum();
    (k1, (res / ac).sqrt())
}
