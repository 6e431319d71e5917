//! Stage A, the global search: the coarse-grid objective on the one-period
//! average of the measured waveforms, with an exhaustive circular-shift search
//! for φm, and one simulated-annealing run per restart (schedule in the module
//! docs of [`super`]).

use phonate_rng::Xoshiro256;

use super::prepare::Prepared;
use super::template::{egg_gain, k2_of, reflect, shape_of, Template};
use super::{FitConfig, PHASE_BINS};

/// The Stage A objective J at one point of the unit box, with its scratch.
struct CoarseObjective<'a> {
    prep: &'a Prepared,
    cfg: &'a FitConfig,
    tpl: Template,
    area: Vec<f64>,
    contact: Vec<f64>,
    g: Vec<f64>,
}

impl<'a> CoarseObjective<'a> {
    fn new(prep: &'a Prepared, cfg: &'a FitConfig) -> Self {
        CoarseObjective { prep, cfg, tpl: Template::new(cfg.coarse_grid, PHASE_BINS), area: vec![0.0; PHASE_BINS], contact: vec![0.0; PHASE_BINS], g: vec![0.0; PHASE_BINS] }
    }
    /// (J, best shift j): the model at working sample i is the template at bin (i − j) mod PHASE_BINS.
    fn eval(&mut self, x: &[f64]) -> (f64, usize) {
        let b = &self.cfg.bounds;
        let s = shape_of(b, x);
        let with_egg = self.prep.egg_fold.is_some();
        self.tpl.eval(&s, self.cfg, &mut self.area, if with_egg { Some(&mut self.contact) } else { None });
        let kc = self.prep.cycles as f64;
        let n = PHASE_BINS;
        let tt: f64 = self.area.iter().map(|a| a * a).sum();
        let mut gg = 0.0;
        if with_egg {
            let k2 = k2_of(b, x[5]);
            for i in 0..n {
                self.g[i] = 1.0 / (self.contact[i] + k2);
            }
            gg = self.g.iter().map(|v| v * v).sum();
        }
        let (mut best, mut best_j) = (f64::INFINITY, 0);
        for j in 0..n {
            let mut cross = 0.0;
            let mut cross_g = 0.0;
            for bin in 0..n {
                let tb = (bin + n - j) % n;
                cross += self.prep.area_fold[bin] * self.area[tb];
                if with_egg {
                    cross_g += self.prep.egg_fold.as_ref().map_or(0.0, |e| e[bin]) * self.g[tb];
                }
            }
            let ea = (self.prep.area_sq - 2.0 * kc * cross + kc * tt).max(0.0) / self.prep.area_sq;
            let mut jv = ea;
            if with_egg {
                let k1 = egg_gain(cross_g, gg);
                let ee = (self.prep.egg_sq - 2.0 * k1 * kc * cross_g + k1 * k1 * kc * gg).max(0.0) / self.prep.egg_ac_sq;
                jv += self.cfg.egg_weight * ee;
            }
            if jv < best {
                best = jv;
                best_j = j;
            }
        }
        (best, best_j)
    }
}

/// The best point of one annealing run and the phase shift found there.
pub(super) struct Restart {
    pub(super) x: Vec<f64>,
    pub(super) objective: f64,
    /// The best circular shift, in phase bins.
    pub(super) shift: usize,
}

/// One annealing run (schedule in the module docs).
pub(super) fn anneal(prep: &Prepared, cfg: &FitConfig, dim: usize, seed: u64, progress: &(dyn Fn(u64) + Sync)) -> Restart {
    const T0: f64 = 0.02;
    const T1: f64 = 1e-7;
    const ADAPT: usize = 10;
    let mut rng = Xoshiro256::seed_from_u64(seed);
    let mut obj = CoarseObjective::new(prep, cfg);
    let mut x: Vec<f64> = (0..dim).map(|_| rng.next_f64()).collect();
    let (mut fx, jx) = obj.eval(&x);
    let mut best = Restart { x: x.clone(), objective: fx, shift: jx };
    // Corana et al. (1987): one coordinate per move, each with its own step,
    // adapted every ADAPT sweeps towards 40–60% acceptance.
    let mut step = vec![0.25; dim];
    let mut accepted = vec![0usize; dim];
    let n_it = cfg.iterations.max(1);
    let mut y = x.clone();
    for it in 0..n_it {
        let temp = T0 * (T1 / T0).powf(it as f64 / (n_it.max(2) - 1) as f64);
        let d = it % dim;
        y.copy_from_slice(&x);
        y[d] = reflect(x[d] + step[d] * rng.symmetric());
        let (fy, jy) = obj.eval(&y);
        let u = rng.next_f64();
        if fy <= fx || u < (-(fy - fx) / temp).exp() {
            x.copy_from_slice(&y);
            fx = fy;
            accepted[d] += 1;
            if fx < best.objective {
                best = Restart { x: x.clone(), objective: fx, shift: jy };
            }
        }
        if (it + 1) % (ADAPT * dim) == 0 {
            for k in 0..dim {
                let rate = accepted[k] as f64 / ADAPT as f64;
                if rate > 0.6 {
                    step[k] *= 1.0 + 2.0 * (rate - 0.6) / 0.4;
                } else if rate < 0.4 {
                    step[k] /= 1.0 + 2.0 * (0.4 - rate) / 0.4;
                }
                step[k] = step[k].clamp(1e-5, 1.0);
                accepted[k] = 0;
            }
        }
        if (it + 1) % 256 == 0 {
            progress(256);
        }
    }
    progress((n_it % 256) as u64);
    best
}
