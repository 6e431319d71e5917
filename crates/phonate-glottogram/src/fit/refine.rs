//! Stage B, the local refinement: the fine-grid residuals on every sample of
//! the fitted cycles (f0 and φm now free too), minimized by Levenberg–Marquardt.

use std::f64::consts::PI;

use super::prepare::Prepared;
use super::template::{egg_error, k2_of, lin, reflect, shape_of, Shape, Template};
use super::FitConfig;

/// Phase points of the Stage B model template (linearly interpolated).
const FINE_TEMPLATE_POINTS: usize = 256;

/// The Stage B residuals, with the fine-grid template and its scratch.
pub(super) struct FineObjective<'a> {
    prep: &'a Prepared,
    cfg: &'a FitConfig,
    tpl: Template,
    area_t: Vec<f64>,
    contact_t: Vec<f64>,
    dim_shape: usize,
}

/// The parameters at a Stage B point x, whose coordinates are in the unit box
/// (reflected at its walls) except the last, φm in cycles (unbounded, periodic).
pub(super) struct FineValues {
    pub(super) shape: Shape,
    pub(super) k2: Option<f64>,
    pub(super) f0_hz: f64,
    pub(super) phi_m_rad: f64,
}

impl<'a> FineObjective<'a> {
    pub(super) fn new(prep: &'a Prepared, cfg: &'a FitConfig, dim_shape: usize) -> Self {
        let n = FINE_TEMPLATE_POINTS;
        FineObjective { prep, cfg, tpl: Template::new(cfg.fine_grid, n), area_t: vec![0.0; n], contact_t: vec![0.0; n], dim_shape }
    }
    pub(super) fn values(&self, x: &[f64]) -> FineValues {
        let b = &self.cfg.bounds;
        let xs: Vec<f64> = x[..self.dim_shape].iter().map(|&v| reflect(v)).collect();
        let f_lo = self.prep.f0_est * (1.0 - b.f0_rel);
        let f_hi = self.prep.f0_est * (1.0 + b.f0_rel);
        FineValues {
            shape: shape_of(b, &xs),
            k2: if self.dim_shape == 6 { Some(k2_of(b, xs[5])) } else { None },
            f0_hz: lin((f_lo, f_hi), reflect(x[self.dim_shape])),
            phi_m_rad: (2.0 * PI * x[self.dim_shape + 1]).rem_euclid(2.0 * PI),
        }
    }
    /// The weighted residuals r (J = ‖r‖²): area residuals / ‖a_meas‖, then
    /// √w · EGG residuals (least-squares k1) / ‖g_meas − mean‖.
    fn residuals(&mut self, x: &[f64], r: &mut Vec<f64>) {
        let v = self.values(x);
        let with_egg = v.k2.is_some();
        self.tpl.eval(&v.shape, self.cfg, &mut self.area_t, if with_egg { Some(&mut self.contact_t) } else { None });
        let n = FINE_TEMPLATE_POINTS as f64;
        let at = |tab: &[f64], t: f64| -> f64 {
            // Phase of the φm = 0 template at time t: f t − φm/2π (in cycles).
            let p = (v.f0_hz * t - v.phi_m_rad / (2.0 * PI)).rem_euclid(1.0) * n;
            let i0 = (p.floor() as usize).min(FINE_TEMPLATE_POINTS - 1);
            let a = p - i0 as f64;
            tab[i0] * (1.0 - a) + tab[(i0 + 1) % FINE_TEMPLATE_POINTS] * a
        };
        r.clear();
        let a_norm = self.prep.area.iter().map(|a| a * a).sum::<f64>().sqrt();
        for (i, &t) in self.prep.t_s.iter().enumerate() {
            r.push((self.prep.area[i] - at(&self.area_t, t)) / a_norm);
        }
        if let (Some(k2), Some(egg)) = (v.k2, &self.prep.egg) {
            for c in self.contact_t.iter_mut() {
                *c = 1.0 / (*c + k2);
            }
            let g: Vec<f64> = self.prep.t_s.iter().map(|&t| at(&self.contact_t, t)).collect();
            let (k1, _) = egg_error(egg, &g);
            let scale = self.cfg.egg_weight.sqrt() / self.prep.egg_ac_sq_work.sqrt();
            r.extend(egg.iter().zip(&g).map(|(m, gi)| scale * (m - k1 * gi)));
        }
    }
}

/// Solves the d × d system `a` x = `b` by Gaussian elimination with partial pivoting; None when singular.
fn solve_dense(mut a: Vec<f64>, mut b: Vec<f64>, d: usize) -> Option<Vec<f64>> {
    for c in 0..d {
        let piv = (c..d).max_by(|&i, &j| a[i * d + c].abs().total_cmp(&a[j * d + c].abs()))?;
        if !(a[piv * d + c].abs() > 1e-300) {
            return None;
        }
        if piv != c {
            for k in 0..d {
                a.swap(piv * d + k, c * d + k);
            }
            b.swap(piv, c);
        }
        for i in c + 1..d {
            let f = a[i * d + c] / a[c * d + c];
            for k in c..d {
                a[i * d + k] -= f * a[c * d + k];
            }
            b[i] -= f * b[c];
        }
    }
    let mut x = vec![0.0; d];
    for c in (0..d).rev() {
        let s: f64 = (c + 1..d).map(|k| a[c * d + k] * x[k]).sum();
        x[c] = (b[c] - s) / a[c * d + c];
    }
    Some(x)
}

/// Levenberg–Marquardt (Marquardt 1963, diagonal scaling) on the residuals of
/// `obj` from `x0`, with forward-difference Jacobians (step `H` = 1e-3 in
/// unit-box coordinates); at most `max_evals` residual evaluations. Returns
/// (x, J, evaluations).
pub(super) fn levenberg_marquardt(obj: &mut FineObjective, x0: &[f64], max_evals: usize) -> (Vec<f64>, f64, usize) {
    // 1e-3 of the box, not a step near rounding: the contact area changes in
    // steps as grid cells enter and leave contact, so a tiny step sees a flat
    // EGG residual or a jump. With 1e-6, two probe fits with an EGG ended 4%
    // and 10% higher in J, two on the area alone within 3%.
    const H: f64 = 1e-3;
    let d = x0.len();
    let mut x = x0.to_vec();
    let (mut r, mut rt) = (Vec::new(), Vec::new());
    obj.residuals(&x, &mut r);
    let mut cost: f64 = r.iter().map(|v| v * v).sum();
    let mut evals = 1;
    let mut lambda = 1e-3;
    let m = r.len();
    let mut jac = vec![0.0; m * d];
    'outer: while evals + d < max_evals {
        for k in 0..d {
            let mut xp = x.clone();
            xp[k] += H;
            obj.residuals(&xp, &mut rt);
            for i in 0..m {
                jac[i * d + k] = (rt[i] - r[i]) / H;
            }
        }
        evals += d;
        let mut jtj = vec![0.0; d * d];
        let mut jtr = vec![0.0; d];
        for i in 0..m {
            let row = &jac[i * d..(i + 1) * d];
            for a in 0..d {
                jtr[a] += row[a] * r[i];
                for b in a..d {
                    jtj[a * d + b] += row[a] * row[b];
                }
            }
        }
        for a in 0..d {
            for b in 0..a {
                jtj[a * d + b] = jtj[b * d + a];
            }
        }
        loop {
            let mut a = jtj.clone();
            for k in 0..d {
                a[k * d + k] += lambda * jtj[k * d + k].max(1e-12);
            }
            let Some(step) = solve_dense(a, jtr.iter().map(|v| -v).collect(), d) else {
                lambda *= 10.0;
                if lambda > 1e12 {
                    break 'outer;
                }
                continue;
            };
            let xt: Vec<f64> = x.iter().zip(&step).map(|(a, b)| a + b).collect();
            obj.residuals(&xt, &mut rt);
            evals += 1;
            let ct: f64 = rt.iter().map(|v| v * v).sum();
            if ct < cost {
                let gain = (cost - ct) / cost;
                x = xt;
                std::mem::swap(&mut r, &mut rt);
                cost = ct;
                lambda = (lambda / 3.0).max(1e-12);
                if gain < 1e-12 {
                    break 'outer;
                }
                break;
            }
            lambda *= 4.0;
            if lambda > 1e12 || evals >= max_evals {
                break 'outer;
            }
        }
    }
    (x, cost, evals)
}
