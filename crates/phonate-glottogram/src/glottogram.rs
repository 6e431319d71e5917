//! Glottographic waveforms of a kinematic glottis (Childers App. A10.7): the
//! projected glottal area (A10.7.1.3), the minimum glottal area (A10.7.1.4), the
//! vocal fold contact area (A10.7.2.1) with the optional incompressibility
//! correction of the contact thickness (A10.7.2.2), and the electroglottogram
//! EGG = k1/(c + k2) (A10.7.3.1).
//!
//! Discrete forms on the [`Grid`] (duct j at y_j, level k at z_k, ξ⁺ = max(ξ, 0)):
//!
//! ```text
//! projected  A_p(t) = (L/M) Σ_j 2 min_k ξ⁺_jk                (A10.7.1.3)
//! minimum    A_m(t) = min_k (L/M) Σ_j 2 ξ⁺_jk                (A10.7.1.4)
//! contact    A_c(t) = Σ_j Σ_k c_jk h_jk (L/M) w_k T          (A10.7.2.1)
//! EGG(t)     = k1/(A_c(t) + k2)                               (A10.7.3.1)
//! ```
//!
//! c_jk = 1 where ξ_jk ≤ 0 (the folds touch or overlap) and 0 elsewhere, w_k the
//! trapezoid weights of the depth levels ([`Grid::z_weight`]), h_jk = 1 without
//! the correction. Since ξ⁺ ≥ 0 both areas are ≥ 0, and A_p ≤ A_m (a sum of
//! minima never exceeds the minimum of the sums). The brief applies the
//! positive part per point ("All negative values of ξ are set to zero",
//! A10.6.4); A10.7.1.4 is written without it, but a negative width cannot pass
//! air, so we clip there too.
//!
//! **Incompressibility correction (A10.7.2.2).** The brief: "The incompressibility
//! property requires that the total volume of the vocal folds remains the same.
//! This implies that (x(t) − x0) d0 = (x_c(t) − x0) d(t), where x(t) is the
//! lateral displacement of a unit area, x0 is the position of the boundary, d0 is
//! the nominal unit contact area if there is no overlap, x_c(t) is the location
//! where contact occurs, and d(t) the adjusted contact area." We read it for one
//! grid cell in contact: x = ξ_jk ≤ 0 is where the kinematics would put the
//! surface, x_c = 0 the midline where the opposite fold stops it, and x0 = D the
//! lateral boundary of the vibrating tissue layer, a distance D from the midline
//! (Childers A10.4.3: "the effective depth of vibration into the vocal fold is on
//! the order of 1 mm", hence the default D = 0.1 cm). The tissue column keeps its
//! volume, so it spreads vertically:
//!
//! ```text
//! h_jk = d(t)/d0 = (x0 − x)/(x0 − x_c) = (D − ξ_jk)/D = 1 + |ξ_jk|/D      (ξ_jk ≤ 0)
//! ```
//!
//! The contact area then keeps growing with the overlap after the first
//! collision instead of saturating at the geometric L·T, which is what rounds the
//! EGG minimum ("the electroglottographic (EGG) waveform in the vicinity of the
//! EGG minimum is rounded rather than flat", A10.7.2.2).
//!
//! **EGG constants.** c is in cm², so k1 and k2 are in cm² and the EGG is the
//! dimensionless impedance relative to k1/k2. k2 stands for the shunt impedance
//! of the adjacent tissue and k1 is a scale (A10.7.3.1); the brief gives no
//! values, so the defaults k1 = k2 = 1 cm² make EGG = 1 with the glottis open and
//! give a 20–40% dip for a fully closed 1.4 × 0.3 cm fold (contact area up to 0.42
//! cm² before the correction). EGG falls as the contact area rises, as the brief's
//! impedance convention implies (dEGG/dc = −k1/(c + k2)² < 0).

use serde::{Deserialize, Serialize};

use crate::kinematics::{FoldDisplacement, Grid, ParamProblem};

/// How the contact thickness is computed during collision.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum ContactCorrection {
    /// Each cell in contact counts its nominal area (A10.7.2.1 as written).
    None,
    /// A10.7.2.2 with the lateral tissue boundary at `boundary_cm` from the midline.
    Incompressible { boundary_cm: f64 },
}

/// Default lateral tissue boundary D for [`ContactCorrection::Incompressible`], cm
/// (the ~1 mm effective depth of vibration, Childers A10.4.3).
pub const DEFAULT_BOUNDARY_CM: f64 = 0.1;

impl ContactCorrection {
    /// The contact-area weight h of a cell at displacement `xi_cm` (0 when open).
    pub fn weight(&self, xi_cm: f64) -> f64 {
        if xi_cm > 0.0 {
            return 0.0;
        }
        match *self {
            ContactCorrection::None => 1.0,
            ContactCorrection::Incompressible { boundary_cm } => (boundary_cm - xi_cm) / boundary_cm,
        }
    }
    pub fn problems(&self) -> Vec<ParamProblem> {
        match *self {
            ContactCorrection::Incompressible { boundary_cm } if !(boundary_cm.is_finite() && boundary_cm > 0.0) => {
                vec![ParamProblem { field: "boundary_cm", message: format!("must be finite and > 0, got {boundary_cm}") }]
            }
            _ => Vec::new(),
        }
    }
}

/// EGG(t) = k1/(c(t) + k2), A10.7.3.1.
///
/// | field | unit | range | default |
/// |---|---|---|---|
/// | `k1_cm2` | cm² | > 0 (scale) | 1 |
/// | `k2_cm2` | cm² | > 0 (shunt impedance of adjacent tissue) | 1 |
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EggParams {
    pub k1_cm2: f64,
    pub k2_cm2: f64,
}

impl Default for EggParams {
    fn default() -> Self {
        EggParams { k1_cm2: 1.0, k2_cm2: 1.0 }
    }
}

impl EggParams {
    pub fn egg(&self, contact_area_cm2: f64) -> f64 {
        self.k1_cm2 / (contact_area_cm2 + self.k2_cm2)
    }
    pub fn problems(&self) -> Vec<ParamProblem> {
        let mut p = Vec::new();
        for (field, v) in [("egg_k1_cm2", self.k1_cm2), ("egg_k2_cm2", self.k2_cm2)] {
            if !(v.is_finite() && v > 0.0) {
                p.push(ParamProblem { field, message: format!("must be finite and > 0, got {v}") });
            }
        }
        p
    }
}

/// The three area measures at one instant, cm².
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct AreasAt {
    pub projected_area_cm2: f64,
    pub minimum_area_cm2: f64,
    pub contact_area_cm2: f64,
}

/// Projected area (A10.7.1.3) and contact area (A10.7.2.1) at `t_s`; one pass
/// over the grid, no allocation.
pub fn projected_and_contact_cm2(kin: &impl FoldDisplacement, grid: &Grid, contact: &ContactCorrection, t_s: f64) -> (f64, f64) {
    let (l, th) = (kin.length_cm(), kin.thickness_cm());
    let dy = l / grid.n_length as f64;
    let (mut projected, mut contact_sum) = (0.0, 0.0);
    for j in 0..grid.n_length {
        let y = grid.y_cm(l, j);
        let mut xi_min = f64::INFINITY;
        for k in 0..grid.n_depth {
            let xi = kin.displacement_cm(y, grid.z_cm(th, k), t_s);
            xi_min = xi_min.min(xi);
            contact_sum += contact.weight(xi) * grid.z_weight(k);
        }
        projected += 2.0 * xi_min.max(0.0);
    }
    (projected * dy, contact_sum * dy * th)
}

/// Minimum glottal area (A10.7.1.4) at `t_s`, cm²; no allocation.
pub fn minimum_area_cm2(kin: &impl FoldDisplacement, grid: &Grid, t_s: f64) -> f64 {
    let (l, th) = (kin.length_cm(), kin.thickness_cm());
    let dy = l / grid.n_length as f64;
    let mut best = f64::INFINITY;
    for k in 0..grid.n_depth {
        let z = grid.z_cm(th, k);
        let mut level = 0.0;
        for j in 0..grid.n_length {
            level += 2.0 * kin.displacement_cm(grid.y_cm(l, j), z, t_s).max(0.0);
        }
        best = best.min(level * dy);
    }
    best
}

/// A grid precomputed for a single-harmonic motion ξ = s + a·sin(ωt − θ):
/// per point s, a·cos θ and a·sin θ, so ξ(t) = s + sin ωt·(a cos θ) − cos ωt·(a sin θ)
/// costs two multiply-adds, and all three areas come from one pass over the
/// rows, each a few vector loops over depth. It gives the same values as
/// [`areas_at`] (to rounding; a test checks 1e-12).
pub struct GridEvaluator {
    n_length: usize,
    n_depth: usize,
    omega: f64,
    dy_cm: f64,
    thickness_cm: f64,
    s: Vec<f64>,
    ac: Vec<f64>,
    as_: Vec<f64>,
    z_weight: Vec<f64>,
    /// The contact weight h(ξ) = w0 − w1·ξ of a closed cell (ξ ≤ 0), from
    /// [`ContactCorrection::weight`]: (1, 0) without correction, (1, 1/b)
    /// for the incompressible one.
    contact_w: (f64, f64),
    /// Per depth: the level sums of the minimum area, the contact sums, and
    /// the displacements of the row at hand. Summing contact per depth, not
    /// into one scalar, keeps the pass free of a serial chain of additions
    /// through all the points.
    sums: std::cell::RefCell<Vec<f64>>,
}

impl GridEvaluator {
    /// None when the motion has no single-harmonic form.
    pub fn new(kin: &impl FoldDisplacement, grid: &Grid, contact: &ContactCorrection) -> Option<GridEvaluator> {
        let n = grid.n_length * grid.n_depth;
        let mut e = GridEvaluator {
            n_length: grid.n_length,
            n_depth: grid.n_depth,
            omega: 0.0,
            dy_cm: 0.0,
            thickness_cm: 0.0,
            s: vec![0.0; n],
            ac: vec![0.0; n],
            as_: vec![0.0; n],
            z_weight: (0..grid.n_depth).map(|k| grid.z_weight(k)).collect(),
            contact_w: (1.0, 0.0),
            sums: std::cell::RefCell::new(vec![0.0; 3 * grid.n_depth]),
        };
        e.refill(kin, grid, contact).then_some(e)
    }

    /// The grid recomputed in place for new fold parameters on a grid of
    /// the same size (what [`GridEvaluator::new`] fills its buffers with),
    /// with no allocation (a contour on the ribbon's parameters calls it at every
    /// step); false when the sizes differ or the motion has no single-harmonic
    /// form, and the evaluator is then stale.
    pub fn refill(&mut self, kin: &impl FoldDisplacement, grid: &Grid, contact: &ContactCorrection) -> bool {
        if (grid.n_length, grid.n_depth) != (self.n_length, self.n_depth) {
            return false;
        }
        let (l, th) = (kin.length_cm(), kin.thickness_cm());
        for j in 0..grid.n_length {
            for k in 0..grid.n_depth {
                let Some((st, a, theta)) = kin.harmonic_cm(grid.y_cm(l, j), grid.z_cm(th, k)) else { return false };
                let i = j * grid.n_depth + k;
                (self.s[i], self.ac[i], self.as_[i]) = (st, a * theta.cos(), a * theta.sin());
            }
        }
        self.omega = 2.0 * std::f64::consts::PI * kin.f0_hz();
        self.dy_cm = l / grid.n_length as f64;
        self.thickness_cm = th;
        self.contact_w = match *contact {
            ContactCorrection::None => (1.0, 0.0),
            ContactCorrection::Incompressible { boundary_cm } => (1.0, 1.0 / boundary_cm),
        };
        true
    }

    /// The three areas at `t_s`; allocation-free.
    pub fn areas_at(&self, t_s: f64) -> AreasAt {
        let (sn, cs) = (self.omega * t_s).sin_cos();
        let nd = self.n_depth;
        let mut sums = self.sums.borrow_mut();
        sums.iter_mut().for_each(|v| *v = 0.0);
        let (levels, rest) = sums.split_at_mut(nd);
        let (contact, xs) = rest.split_at_mut(nd);
        let (w0, w1) = self.contact_w;
        let z_weight = &self.z_weight[..nd];
        let mut projected = 0.0;
        for j in 0..self.n_length {
            let row = j * nd;
            let (s, ac, as_) = (&self.s[row..row + nd], &self.ac[row..row + nd], &self.as_[row..row + nd]);
            // Elementwise passes over the row (each one vector loop), then
            // the minimum over depth in four lanes. The comparisons are
            // written as selects, which are single min/max instructions (a NaN
            // displacement falls to the other operand, as with f64::min/max).
            for (((x, s), a), b) in xs.iter_mut().zip(s).zip(ac).zip(as_) {
                *x = s + sn * a - cs * b;
            }
            for (l, x) in levels.iter_mut().zip(xs.iter()) {
                *l += 2.0 * if *x > 0.0 { *x } else { 0.0 };
            }
            for ((c, x), z) in contact.iter_mut().zip(xs.iter()).zip(z_weight) {
                let h = if *x > 0.0 { 0.0 } else { w0 - w1 * x };
                *c += h * z;
            }
            let mut mins = [f64::INFINITY; 4];
            let mut chunks = xs.chunks_exact(4);
            for c in &mut chunks {
                for lane in 0..4 {
                    mins[lane] = if c[lane] < mins[lane] { c[lane] } else { mins[lane] };
                }
            }
            let xi_min = chunks.remainder().iter().chain(&mins).fold(f64::INFINITY, |m, v| m.min(*v));
            projected += 2.0 * xi_min.max(0.0);
        }
        let minimum = levels.iter().fold(f64::INFINITY, |m, v| m.min(*v));
        let contact_sum: f64 = contact.iter().sum();
        AreasAt {
            projected_area_cm2: projected * self.dy_cm,
            minimum_area_cm2: minimum * self.dy_cm,
            contact_area_cm2: contact_sum * self.dy_cm * self.thickness_cm,
        }
    }
}

/// All three areas at `t_s`.
pub fn areas_at(kin: &impl FoldDisplacement, grid: &Grid, contact: &ContactCorrection, t_s: f64) -> AreasAt {
    let (projected_area_cm2, contact_area_cm2) = projected_and_contact_cm2(kin, grid, contact, t_s);
    AreasAt { projected_area_cm2, minimum_area_cm2: minimum_area_cm2(kin, grid, t_s), contact_area_cm2 }
}

/// A uniform sampling of an interval: `n_samples` instants t_i = t_start + i/fs.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Sampling {
    pub t_start_s: f64,
    pub sample_rate_hz: f64,
    pub n_samples: usize,
}

impl Sampling {
    /// `n_cycles` cycles of `f0_hz` starting at 0, `samples_per_cycle` each.
    pub fn cycles(f0_hz: f64, n_cycles: usize, samples_per_cycle: usize) -> Sampling {
        Sampling { t_start_s: 0.0, sample_rate_hz: f0_hz * samples_per_cycle as f64, n_samples: n_cycles * samples_per_cycle }
    }
    pub fn t_s(&self, i: usize) -> f64 {
        self.t_start_s + i as f64 / self.sample_rate_hz
    }
    pub fn times_s(&self) -> Vec<f64> {
        (0..self.n_samples).map(|i| self.t_s(i)).collect()
    }
}

/// The glottographic waveforms sampled over an interval.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Glottograms {
    pub t_s: Vec<f64>,
    pub projected_area_cm2: Vec<f64>,
    pub minimum_area_cm2: Vec<f64>,
    pub contact_area_cm2: Vec<f64>,
    /// EGG = k1/(c + k2), dimensionless.
    pub egg: Vec<f64>,
}

/// Projected, minimum and contact areas and the EGG at every instant of `s`.
pub fn glottograms(kin: &impl FoldDisplacement, grid: &Grid, contact: &ContactCorrection, egg: &EggParams, s: &Sampling) -> Glottograms {
    let mut g = Glottograms { t_s: s.times_s(), ..Default::default() };
    for &t in &g.t_s {
        let a = areas_at(kin, grid, contact, t);
        g.projected_area_cm2.push(a.projected_area_cm2);
        g.minimum_area_cm2.push(a.minimum_area_cm2);
        g.contact_area_cm2.push(a.contact_area_cm2);
        g.egg.push(egg.egg(a.contact_area_cm2));
    }
    g
}

/// The projected glottal area (A10.7.1.3) sampled over `s`, cm².
pub fn projected_area_waveform_cm2(kin: &impl FoldDisplacement, grid: &Grid, s: &Sampling) -> Vec<f64> {
    (0..s.n_samples).map(|i| projected_and_contact_cm2(kin, grid, &ContactCorrection::None, s.t_s(i)).0).collect()
}

/// The minimum glottal area (A10.7.1.4) sampled over `s`, cm².
pub fn minimum_area_waveform_cm2(kin: &impl FoldDisplacement, grid: &Grid, s: &Sampling) -> Vec<f64> {
    (0..s.n_samples).map(|i| minimum_area_cm2(kin, grid, s.t_s(i))).collect()
}

/// The contact area (A10.7.2.1, optionally corrected by A10.7.2.2) sampled over `s`, cm².
pub fn contact_area_waveform_cm2(kin: &impl FoldDisplacement, grid: &Grid, contact: &ContactCorrection, s: &Sampling) -> Vec<f64> {
    (0..s.n_samples).map(|i| projected_and_contact_cm2(kin, grid, contact, s.t_s(i)).1).collect()
}

/// The EGG (A10.7.3.1) sampled over `s`.
pub fn egg_waveform(kin: &impl FoldDisplacement, grid: &Grid, contact: &ContactCorrection, egg: &EggParams, s: &Sampling) -> Vec<f64> {
    contact_area_waveform_cm2(kin, grid, contact, s).into_iter().map(|c| egg.egg(c)).collect()
}

#[cfg(test)]
mod evaluator_tests {
    use super::*;
    use crate::kinematics::{FoldKinematics, RibbonParams, TitzeParams};

    #[test]
    fn when_grid_precomputed_expect_same_areas_as_pointwise_evaluation() {
        let ribbon = FoldKinematics::ChildersWu(RibbonParams { f0_hz: 130.0, xi_m_cm: 0.1, qa: 0.1, qs: 0.8, phi_v_rad: 1.0, phi_h_rad: 0.4, phi_m_rad: 0.785, length_cm: 1.4, thickness_cm: 0.3 });
        let titze = FoldKinematics::Titze1984(TitzeParams { f0_hz: 100.0, xi_m_cm: 0.12, qa: 0.2, qs: 1.0, qb: 0.5, qp: 0.2, length_cm: 1.4, thickness_cm: 0.3 });
        for kin in [ribbon, titze] {
            for contact in [ContactCorrection::None, ContactCorrection::Incompressible { boundary_cm: 0.1 }] {
                let grid = Grid { n_length: 17, n_depth: 9 };
                let e = GridEvaluator::new(&kin, &grid, &contact).unwrap();
                for i in 0..200 {
                    let t = i as f64 * 3.7e-5;
                    let (a, b) = (areas_at(&kin, &grid, &contact, t), e.areas_at(t));
                    // Same sums in the same order; sin(ωt − θ) expanded: rounding only.
                    for (x, y) in [(a.projected_area_cm2, b.projected_area_cm2), (a.minimum_area_cm2, b.minimum_area_cm2), (a.contact_area_cm2, b.contact_area_cm2)] {
                        assert!((x - y).abs() <= 1e-12 * (1.0 + x.abs()), "{x} vs {y}");
                    }
                }
            }
        }
    }
}
