//! Fitting the Childers–Wu ribbon model to measured glottographic waveforms
//! (glottal area, optionally EGG) by simulated annealing: the waveform-matching
//! optimization of Childers App. A10.8 and Figure A10.31 (Wu 1996).
//!
//! **Error distance.** Over the K whole cycles used (K ≥ 2, at most
//! [`FitConfig::max_cycles`]), both waveforms resampled to
//! [`WORK_SAMPLES_PER_CYCLE`] samples per cycle of the estimated F0:
//!
//! ```text
//! area:  e_A = ‖a_meas − a_model‖₂ / ‖a_meas‖₂                  (the brief's "percentage error distance", 0.05 in Fig. A10.31)
//! EGG:   e_E = ‖g_meas − k1·G‖₂ / ‖g_meas − mean(g_meas)‖₂,      G = 1/(c + k2)
//! objective J = e_A² + w·e_E²                                    (w = FitConfig::egg_weight, default 1; J = e_A² without EGG)
//! ```
//!
//! The area is in cm² (no normalization: its scale is ξm·L and is fitted). The
//! EGG is in arbitrary units and is taken to be proportional to the tissue
//! impedance (higher = less contact, the convention of EGG = k1/(c + k2),
//! A10.7.3.1; no offset); its unknown scale is absorbed by k1, which is the
//! closed-form least-squares gain for each candidate (so k1 is reported in
//! "measured EGG units × cm²"), and its error is normalized by the RMS of its
//! AC part, because the DC level of an impedance is large and uninformative.
//!
//! **Parameters.** Annealed: ξm, Qa, Qs, φv, φh and, with an EGG, k2 (log
//! scale), inside [`Bounds`]. F0 is estimated first from the area's
//! autocorrelation ([`crate::f0`]) and then refined within ±`f0_rel` of it. φm is
//! not annealed: φm only enters as 2πft − φm, i.e. it is a time shift, so it is
//! found by phase alignment (the best circular shift over one period) and then
//! refined; it therefore absorbs the start time of the recording. L and T are
//! held fixed ([`FitConfig::length_cm`], `thickness_cm`): the area scales as
//! ξm·L, and T enters the areas only through z/T, so neither is identifiable
//! separately from ξm (and from k2, for the contact area ∝ T).
//!
//! **Search.** Stage A (global, `anneal.rs`): [`FitConfig::restarts`]
//! independent annealing runs, restart r drawing from its own xoshiro256**
//! stream seeded by `phonate_rng::stream_seed(seed, r)`, run in parallel with
//! rayon; the objective uses the coarse grid and the one-period average of the
//! measured waveforms (exact for a periodic model at the estimated F0), with
//! [`PHASE_BINS`] phase bins and an exhaustive circular-shift search. The best
//! restart (lowest objective, ties to the lowest index) is independent of the
//! number of threads. The CLI's default budget is 8 restarts × 20 000 moves;
//! the tests use less. Stage B (local, `refine.rs`): Levenberg–Marquardt at the
//! fine grid from the three best restarts (the lowest fine-grid objective
//! wins), on every sample of the K cycles, over the annealed parameters plus f0
//! and φm (a least-squares problem: the residuals are the terms of J).
//!
//! **Annealing schedule** (Stage A, per restart; Corana et al. 1987): start at a
//! uniform random point of the unit box; each move changes one coordinate, in
//! turn, by a uniform step in ±s_d (reflected at the walls), with its own s_d
//! that starts at 0.25 and adapts after every 10 moves of each coordinate
//! towards 40–60% acceptance (with a the acceptance of those 10 moves, s_d is
//! multiplied by 1 + 2(a − 0.6)/0.4 above 60%, divided by 1 + 2(0.4 − a)/0.4
//! below 40%, and kept in [1e-5, 1]); Metropolis acceptance at
//! temperature T_k = T0 (T1/T0)^(k/(n−1)) with T0 = 0.02 and T1 = 1e-7 (J is a
//! squared relative error: 0.02 accepts a 1.4-fold worse error early on, 1e-7
//! is far below the 4e-4 floor that 2% noise sets).
//!
//! The random draws come from `phonate_rng`, the workspace's one seeded
//! generator, whose streams stay identical bit for bit across platforms and
//! dependency upgrades, so a seed gives the same fit everywhere.
//!
//! Code map: `prepare.rs` (checks, F0, resampling), `template.rs` (the fast
//! one-cycle model and the unit-box coordinates), `anneal.rs` (Stage A),
//! `refine.rs` (Stage B), and here the configuration, the result and
//! [`fit_ribbon`], which chains them.

mod anneal;
mod prepare;
mod refine;
mod template;

use std::f64::consts::PI;

use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::glottogram::{glottograms, ContactCorrection, EggParams, Sampling, DEFAULT_BOUNDARY_CM};
use crate::kinematics::{Grid, RibbonParams};
use anneal::{anneal, Restart};
pub use prepare::estimate_f0_hz;
use prepare::prepare;
use refine::{levenberg_marquardt, FineObjective};
use template::egg_error;

/// Phase bins per cycle of the Stage A objective (a shift resolution of 2π/64 ≈ 0.1 rad; Stage B refines φm continuously).
pub const PHASE_BINS: usize = 64;
/// Samples per cycle of the working (resampled) waveforms on which the error distance is computed.
pub const WORK_SAMPLES_PER_CYCLE: usize = 128;
/// Stage A optima refined in Stage B.
const REFINED_RESTARTS: usize = 3;

/// A measured waveform: strictly increasing times (s) and finite values.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Waveform {
    pub t_s: Vec<f64>,
    pub values: Vec<f64>,
}

/// Which glottal area the measured waveform is compared with.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum AreaMeasure {
    /// The projected area (A10.7.1.3): what a camera above the glottis sees.
    Projected,
    /// The minimum area (A10.7.1.4): the one that sets the airflow.
    Minimum,
}

/// Search box of the annealed parameters (the physical ranges of [`RibbonParams`]).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Bounds {
    pub xi_m_cm: (f64, f64),
    pub qa: (f64, f64),
    pub qs: (f64, f64),
    pub phi_v_rad: (f64, f64),
    pub phi_h_rad: (f64, f64),
    /// EGG shunt k2, cm² (searched on a log scale).
    pub egg_k2_cm2: (f64, f64),
    /// f0 is refined within ±f0_rel of the autocorrelation estimate.
    pub f0_rel: f64,
}

impl Default for Bounds {
    /// The typical ranges of the `RibbonParams` table: ξm 0.02–0.2 cm, Qa −0.5–2,
    /// Qs −1–3, φv and φh 0–π; k2 0.05–20 cm² (from a small fraction to 50
    /// times the ~0.4 cm² full contact area of a 1.4 × 0.3 cm fold); f0 ±3% (the
    /// autocorrelation estimate of a periodic waveform with 2% noise is within
    /// 0.1%; 3% leaves room for jitter).
    fn default() -> Self {
        Bounds { xi_m_cm: (0.02, 0.2), qa: (-0.5, 2.0), qs: (-1.0, 3.0), phi_v_rad: (0.0, PI), phi_h_rad: (0.0, PI), egg_k2_cm2: (0.05, 20.0), f0_rel: 0.03 }
    }
}

/// Everything the fit needs besides the waveforms.
#[derive(Clone, Debug, PartialEq)]
pub struct FitConfig {
    /// Glottal length L, cm (held fixed).
    pub length_cm: f64,
    /// Fold thickness T, cm (held fixed).
    pub thickness_cm: f64,
    pub contact: ContactCorrection,
    pub area_measure: AreaMeasure,
    pub bounds: Bounds,
    /// Grid of Stage A (annealing).
    pub coarse_grid: Grid,
    /// Grid of Stage B (refinement) and of the reported waveforms.
    pub fine_grid: Grid,
    /// Independent annealing runs.
    pub restarts: usize,
    /// Annealing moves per restart.
    pub iterations: usize,
    /// Objective evaluations of the Stage B refinement.
    pub refine_evaluations: usize,
    pub seed: u64,
    /// Threads (0: rayon's default, one per core). Results do not depend on it.
    pub jobs: usize,
    /// Weight w of the EGG term, J = e_A² + w e_E².
    pub egg_weight: f64,
    /// Search range of the F0 estimate, Hz.
    pub f0_search_hz: (f64, f64),
    /// At most this many whole cycles are fitted (the first ones of the overlap of the records).
    pub max_cycles: usize,
}

impl Default for FitConfig {
    /// L = 1.4 cm, T = 0.3 cm as in `graphs/ribbon_a.ron`; the incompressible
    /// contact correction with D = 0.1 cm as the `ribbon_glottis` node's default;
    /// coarse grid 20 × 10 and the node's 40 × 20 grid for the refinement.
    fn default() -> Self {
        FitConfig {
            length_cm: 1.4,
            thickness_cm: 0.3,
            contact: ContactCorrection::Incompressible { boundary_cm: DEFAULT_BOUNDARY_CM },
            area_measure: AreaMeasure::Projected,
            bounds: Bounds::default(),
            coarse_grid: Grid { n_length: 20, n_depth: 10 },
            fine_grid: Grid::default(),
            restarts: 8,
            iterations: 4000,
            refine_evaluations: 1500,
            seed: 1,
            jobs: 0,
            egg_weight: 1.0,
            f0_search_hz: (50.0, 600.0),
            max_cycles: 16,
        }
    }
}

/// Why a fit could not start.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum FitError {
    #[error("{signal}: {message}")]
    BadWaveform { signal: &'static str, message: String },
    #[error("{signal}: no periodicity found between {f_min_hz:.1} and {f_max_hz:.1} Hz (the normalized autocorrelation never reaches 0.5); a glottal waveform with at least two cycles is needed")]
    NoPeriod { signal: &'static str, f_min_hz: f64, f_max_hz: f64 },
    #[error("{signal}: only {cycles:.2} cycles of F0 = {f0_hz:.2} Hz (in the overlap of the records); at least two whole cycles are needed")]
    TooFewCycles { signal: &'static str, cycles: f64, f0_hz: f64 },
    #[error("fit configuration: {0}")]
    BadConfig(String),
}

/// Measured and model waveforms over the fitted cycles (for plots and records).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FitCurves {
    pub t_s: Vec<f64>,
    pub measured_area_cm2: Vec<f64>,
    pub model_area_cm2: Vec<f64>,
    pub measured_egg: Option<Vec<f64>>,
    pub model_egg: Option<Vec<f64>>,
}

/// The outcome of [`fit_ribbon`].
#[derive(Clone, Debug, PartialEq)]
pub struct FitResult {
    /// The fitted ribbon (φm includes the recording's start time; L, T as configured).
    pub params: RibbonParams,
    /// k1 (least-squares gain, measured EGG units × cm²) and k2 (cm²), with an EGG.
    pub egg: Option<EggParams>,
    /// e_A of the module docs, on the fine grid.
    pub error_distance: f64,
    /// e_E of the module docs.
    pub egg_error_distance: Option<f64>,
    /// J = e_A² + w e_E².
    pub objective: f64,
    /// The autocorrelation F0 of the measured area, Hz.
    pub f0_estimate_hz: f64,
    /// Whole cycles fitted.
    pub cycles: usize,
    /// Stage A objective of each restart (coarse grid), in restart order.
    pub restart_objectives: Vec<f64>,
    pub best_restart: usize,
    /// Objective evaluations in total.
    pub evaluations: u64,
    pub curves: FitCurves,
}

fn check_config(cfg: &FitConfig) -> Result<(), FitError> {
    let mut p: Vec<String> = Vec::new();
    for (name, v) in [("length_cm", cfg.length_cm), ("thickness_cm", cfg.thickness_cm)] {
        if !(v.is_finite() && v > 0.0) {
            p.push(format!("{name} must be finite and > 0, got {v}"));
        }
    }
    for q in cfg.contact.problems().into_iter().chain(cfg.coarse_grid.problems()).chain(cfg.fine_grid.problems()) {
        p.push(format!("{}: {}", q.field, q.message));
    }
    let b = &cfg.bounds;
    for (name, r) in [("xi_m_cm", b.xi_m_cm), ("qa", b.qa), ("qs", b.qs), ("phi_v_rad", b.phi_v_rad), ("phi_h_rad", b.phi_h_rad), ("egg_k2_cm2", b.egg_k2_cm2)] {
        if !(r.0.is_finite() && r.1.is_finite() && r.0 < r.1) {
            p.push(format!("bounds of {name} must be finite with lo < hi, got {r:?}"));
        }
    }
    if !(b.xi_m_cm.0 > 0.0 && b.egg_k2_cm2.0 > 0.0) {
        p.push("the lower bounds of xi_m_cm and egg_k2_cm2 must be > 0".into());
    }
    if !(b.f0_rel > 0.0 && b.f0_rel < 0.5) {
        p.push(format!("f0_rel must be in (0, 0.5), got {}", b.f0_rel));
    }
    if cfg.restarts < 1 || cfg.iterations < 1 {
        p.push(format!("restarts and iterations must be >= 1, got {} and {}", cfg.restarts, cfg.iterations));
    }
    if !(cfg.egg_weight.is_finite() && cfg.egg_weight >= 0.0) {
        p.push(format!("egg_weight must be finite and >= 0, got {}", cfg.egg_weight));
    }
    if !(cfg.f0_search_hz.0 > 0.0 && cfg.f0_search_hz.1 > cfg.f0_search_hz.0) {
        p.push(format!("f0_search_hz must satisfy 0 < lo < hi, got {:?}", cfg.f0_search_hz));
    }
    if p.is_empty() {
        Ok(())
    } else {
        Err(FitError::BadConfig(p.join("; ")))
    }
}

/// Units of work reported through `progress` by [`fit_ribbon`] in total.
pub fn progress_total(cfg: &FitConfig) -> u64 {
    (cfg.restarts * cfg.iterations + cfg.refine_evaluations) as u64
}

/// Fits the ribbon model to a measured glottal area (cm², times in s) and
/// optionally an EGG (arbitrary units), as described in the module docs.
/// `progress` is called with increments of work done (see [`progress_total`]).
pub fn fit_ribbon(area: &Waveform, egg: Option<&Waveform>, cfg: &FitConfig, progress: &(dyn Fn(u64) + Sync)) -> Result<FitResult, FitError> {
    check_config(cfg)?;
    let prep = prepare(area, egg, cfg)?;
    let dim = if egg.is_some() { 6 } else { 5 };

    // Stage A: independent restarts; rayon's collect keeps the restart order.
    let run = || -> Vec<Restart> { (0..cfg.restarts).into_par_iter().map(|r| anneal(&prep, cfg, dim, phonate_rng::stream_seed(cfg.seed, r as u64), progress)).collect() };
    let restarts = if cfg.jobs > 0 {
        match rayon::ThreadPoolBuilder::new().num_threads(cfg.jobs).build() {
            Ok(pool) => pool.install(run),
            Err(_) => run(),
        }
    } else {
        run()
    };
    // Stage B from the REFINED_RESTARTS best restarts (ties to the lower index);
    // the lowest fine-grid objective wins. Sequential, so deterministic.
    let mut order: Vec<usize> = (0..restarts.len()).collect();
    order.sort_by(|&i, &j| restarts[i].objective.total_cmp(&restarts[j].objective).then(i.cmp(&j)));
    let mut fine = FineObjective::new(&prep, cfg, dim);
    let n_refined = order.len().min(REFINED_RESTARTS);
    let per_refine = (cfg.refine_evaluations / n_refined).max(2 * (dim + 3));
    let mut refined: Option<(Vec<f64>, f64, usize)> = None;
    let mut e1 = 0;
    for &ri in &order[..n_refined] {
        let a = &restarts[ri];
        let phi_m_cycles = (prep.f0_est * prep.t0 + a.shift as f64 / PHASE_BINS as f64).rem_euclid(1.0);
        let mut x0 = a.x.clone();
        x0.push(0.5); // f0 = the estimate
        x0.push(phi_m_cycles);
        let (x, j, e) = levenberg_marquardt(&mut fine, &x0, per_refine);
        e1 += e;
        if refined.as_ref().is_none_or(|r| j < r.1) {
            refined = Some((x, j, ri));
        }
    }
    let Some((x2, _, best_restart)) = refined else {
        return Err(FitError::BadConfig("no restart to refine".into()));
    };
    progress(cfg.refine_evaluations as u64);
    let v = fine.values(&x2);

    let params = RibbonParams {
        f0_hz: v.f0_hz,
        xi_m_cm: v.shape.xi_m_cm,
        qa: v.shape.qa,
        qs: v.shape.qs,
        phi_v_rad: v.shape.phi_v_rad,
        phi_h_rad: v.shape.phi_h_rad,
        phi_m_rad: v.phi_m_rad,
        length_cm: cfg.length_cm,
        thickness_cm: cfg.thickness_cm,
    };
    // The reported waveforms and errors come from the library's own glottograms
    // (not the template above), so the phase bookkeeping is checked every time.
    let mut egg_params = v.k2.map(|k2| EggParams { k1_cm2: 1.0, k2_cm2: k2 });
    let curves_of = |egg_p: &EggParams| {
        let s = Sampling { t_start_s: prep.t_s[0], sample_rate_hz: prep.f0_est * WORK_SAMPLES_PER_CYCLE as f64, n_samples: prep.t_s.len() };
        glottograms(&params, &cfg.fine_grid, &cfg.contact, egg_p, &s)
    };
    let g = curves_of(&egg_params.unwrap_or_default());
    let model_area = match cfg.area_measure {
        AreaMeasure::Projected => g.projected_area_cm2.clone(),
        AreaMeasure::Minimum => g.minimum_area_cm2.clone(),
    };
    let err2: f64 = prep.area.iter().zip(&model_area).map(|(a, b)| (a - b) * (a - b)).sum();
    let asq: f64 = prep.area.iter().map(|a| a * a).sum();
    let error_distance = (err2 / asq).sqrt();
    let (mut egg_error_distance, mut model_egg) = (None, None);
    if let (Some(ep), Some(m)) = (egg_params.as_mut(), &prep.egg) {
        // g.egg was computed with k1 = 1: it is the shape G = 1/(c + k2).
        let (k1, e) = egg_error(m, &g.egg);
        ep.k1_cm2 = k1;
        egg_error_distance = Some(e);
        model_egg = Some(g.egg.iter().map(|x| k1 * x).collect());
    }
    let objective = error_distance * error_distance + egg_error_distance.map_or(0.0, |e| cfg.egg_weight * e * e);
    Ok(FitResult {
        params,
        egg: egg_params,
        error_distance,
        egg_error_distance,
        objective,
        f0_estimate_hz: prep.f0_est,
        cycles: prep.cycles,
        restart_objectives: restarts.iter().map(|r| r.objective).collect(),
        best_restart,
        evaluations: (cfg.restarts * (cfg.iterations + 1) + e1) as u64,
        curves: FitCurves { t_s: prep.t_s.clone(), measured_area_cm2: prep.area.clone(), model_area_cm2: model_area, measured_egg: prep.egg.clone(), model_egg },
    })
}

#[cfg(test)]
mod tests {
    use super::template::{Shape, Template};
    use super::*;
    use crate::glottogram::glottograms;

    #[test]
    fn when_template_expect_library_glottograms() {
        // The fast template (angle-addition form) against the library's direct
        // evaluation of ξ: the same discretization, so only rounding differs
        // (1e-12 cm² on areas of ~0.1 cm²).
        let cfg = FitConfig { fine_grid: Grid { n_length: 12, n_depth: 7 }, ..FitConfig::default() };
        let p = RibbonParams { f0_hz: 150.0, xi_m_cm: 0.11, qa: -0.1, qs: 0.7, phi_v_rad: 1.2, phi_h_rad: 0.6, phi_m_rad: 0.0, length_cm: cfg.length_cm, thickness_cm: cfg.thickness_cm };
        let s = Shape { xi_m_cm: p.xi_m_cm, qa: p.qa, qs: p.qs, phi_v_rad: p.phi_v_rad, phi_h_rad: p.phi_h_rad };
        let n = 32;
        let g = glottograms(&p, &cfg.fine_grid, &cfg.contact, &EggParams::default(), &Sampling::cycles(p.f0_hz, 1, n));
        for measure in [AreaMeasure::Projected, AreaMeasure::Minimum] {
            let c = FitConfig { area_measure: measure, ..cfg.clone() };
            let mut tpl = Template::new(c.fine_grid, n);
            let (mut area, mut contact) = (vec![0.0; n], vec![0.0; n]);
            tpl.eval(&s, &c, &mut area, Some(&mut contact));
            let reference = if measure == AreaMeasure::Projected { &g.projected_area_cm2 } else { &g.minimum_area_cm2 };
            for b in 0..n {
                assert!((area[b] - reference[b]).abs() < 1e-12, "{measure:?} {b}: {} vs {}", area[b], reference[b]);
                assert!((contact[b] - g.contact_area_cm2[b]).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn when_too_short_or_bad_expect_typed_errors() {
        let cfg = FitConfig::default();
        let w = |n: usize, f: f64| Waveform { t_s: (0..n).map(|i| i as f64 * 1e-4).collect(), values: (0..n).map(|i| 0.05 * (1.0 - (2.0 * PI * f * i as f64 * 1e-4).cos())).collect() };
        // 1.5 cycles of 100 Hz.
        assert!(matches!(fit_ribbon(&w(150, 100.0), None, &cfg, &|_| {}), Err(FitError::TooFewCycles { .. }) | Err(FitError::NoPeriod { .. })));
        let mut bad = w(400, 100.0);
        bad.t_s[10] = bad.t_s[9];
        assert!(matches!(fit_ribbon(&bad, None, &cfg, &|_| {}), Err(FitError::BadWaveform { signal: "area", .. })));
        let mut nan = w(400, 100.0);
        nan.values[3] = f64::NAN;
        assert!(matches!(fit_ribbon(&nan, None, &cfg, &|_| {}), Err(FitError::BadWaveform { .. })));
        // A sign-flipped area is refused, not fitted.
        let mut neg = w(400, 100.0);
        neg.values.iter_mut().for_each(|v| *v = -*v);
        let e = fit_ribbon(&neg, None, &cfg, &|_| {}).unwrap_err();
        assert!(matches!(&e, FitError::BadWaveform { signal: "area", message } if message.starts_with("the mean area is -0.05")), "{e}");
    }
}
