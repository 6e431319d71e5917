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
//! **Search.** Stage A (global): [`FitConfig::restarts`] independent annealing
//! runs, each with its own xoshiro256** stream seeded by splitmix64 from the
//! master seed and the restart index, run in parallel with rayon; the objective
//! uses the coarse grid and the one-period average of the measured waveforms
//! (exact for a periodic model at the estimated F0), with [`PHASE_BINS`] phase
//! bins and an exhaustive circular-shift search. The best restart (lowest
//! objective, ties to the lowest index) is independent of the number of threads.
//! The CLI's default budget is 8 restarts × 20 000 moves; the tests use less.
//! Stage B (local): Levenberg–Marquardt at the fine grid from the three best
//! restarts (the lowest fine-grid objective wins), on
//! every sample of the K cycles, over the annealed parameters plus f0 and φm
//! (a least-squares problem: the residuals are the terms of J).
//!
//! **Annealing schedule** (Stage A, per restart): start at a uniform random point
//! of the box; Gaussian moves of all coordinates in the unit box (reflected at
//! the walls) with a step σ that starts at 0.15 and adapts every 20 moves (×1.2
//! above 40% acceptance, ×0.8 below 20%, σ ∈ [1e-4, 0.5]); Metropolis acceptance
//! at temperature T_k = T0 (T1/T0)^(k/(n−1)) with T0 = 0.02 and T1 = 1e-7 (J is
//! a squared relative error: 0.02 accepts a 1.4-fold worse error early on, 1e-7
//! is far below the 4e-4 floor that 2% noise sets).
//!
//! The PRNG is our own (splitmix64 + xoshiro256**, Vigna & Blackman 2018) rather
//! than `rand`: it is 30 lines, and it keeps results identical bit for bit
//! across dependency upgrades (rand's `StdRng` promises no such stability).

use std::f64::consts::PI;

use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::glottogram::{glottograms, ContactCorrection, EggParams, Sampling, DEFAULT_BOUNDARY_CM};
use crate::kinematics::{Grid, RibbonParams};

/// Phase bins per cycle of the Stage A objective (a shift resolution of 2π/64 ≈ 0.1 rad; Stage B refines φm continuously).
pub const PHASE_BINS: usize = 64;
/// Samples per cycle of the working (resampled) waveforms on which the error distance is computed.
pub const WORK_SAMPLES_PER_CYCLE: usize = 128;
/// Phase points of the Stage B model template (linearly interpolated).
const FINE_TEMPLATE_POINTS: usize = 256;
/// Stage A optima refined in Stage B.
const REFINED_RESTARTS: usize = 3;

// ---------------------------------------------------------------- PRNG

/// splitmix64 (Steele, Lea & Flood 2014): one step of the seed expander.
pub fn splitmix64(state: &mut u64) -> u64 {
    *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// xoshiro256** (Blackman & Vigna 2018), seeded by splitmix64.
#[derive(Clone, Debug)]
pub struct Xoshiro256 {
    s: [u64; 4],
}

impl Xoshiro256 {
    pub fn seed_from_u64(seed: u64) -> Self {
        let mut st = seed;
        Xoshiro256 { s: [splitmix64(&mut st), splitmix64(&mut st), splitmix64(&mut st), splitmix64(&mut st)] }
    }
    pub fn next_u64(&mut self) -> u64 {
        let result = self.s[1].wrapping_mul(5).rotate_left(7).wrapping_mul(9);
        let t = self.s[1] << 17;
        self.s[2] ^= self.s[0];
        self.s[3] ^= self.s[1];
        self.s[1] ^= self.s[2];
        self.s[0] ^= self.s[3];
        self.s[2] ^= t;
        self.s[3] = self.s[3].rotate_left(45);
        result
    }
    /// Uniform in [0, 1) with 53 random bits.
    pub fn next_f64(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }
    /// Standard normal (Box–Muller; one value per call, so the stream position is simple).
    pub fn normal(&mut self) -> f64 {
        let u1 = 1.0 - self.next_f64(); // (0, 1]
        let u2 = self.next_f64();
        (-2.0 * u1.ln()).sqrt() * (2.0 * PI * u2).cos()
    }
}

/// The seed of restart `restart` under master seed `seed`.
pub fn restart_seed(seed: u64, restart: usize) -> u64 {
    let mut st = seed ^ (restart as u64).wrapping_mul(0xD1B5_4A32_D192_ED03);
    splitmix64(&mut st)
}

// ---------------------------------------------------------------- inputs and configuration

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

// ---------------------------------------------------------------- preparation

fn check_waveform(signal: &'static str, w: &Waveform) -> Result<(), FitError> {
    let bad = |message: String| FitError::BadWaveform { signal, message };
    if w.t_s.len() != w.values.len() {
        return Err(bad(format!("{} times but {} values", w.t_s.len(), w.values.len())));
    }
    if w.t_s.len() < 8 {
        return Err(bad(format!("{} samples; at least 8 are needed", w.t_s.len())));
    }
    for i in 0..w.t_s.len() {
        if !w.t_s[i].is_finite() || !w.values[i].is_finite() {
            return Err(bad(format!("sample {i}: non-finite value (t = {}, value = {})", w.t_s[i], w.values[i])));
        }
        if i > 0 && w.t_s[i] <= w.t_s[i - 1] {
            return Err(bad(format!("sample {i}: time {} s does not increase (previous {} s)", w.t_s[i], w.t_s[i - 1])));
        }
    }
    Ok(())
}

/// Linear interpolation of `w` at `t` (t inside the record).
fn interp(w: &Waveform, t: f64) -> f64 {
    let ts = &w.t_s;
    let i = ts.partition_point(|&x| x <= t);
    if i == 0 {
        return w.values[0];
    }
    if i >= ts.len() {
        return w.values[ts.len() - 1];
    }
    let (t0, t1) = (ts[i - 1], ts[i]);
    let a = (t - t0) / (t1 - t0);
    w.values[i - 1] * (1.0 - a) + w.values[i] * a
}

/// F0 of a waveform from its autocorrelation after uniform resampling at its mean rate.
pub fn estimate_f0_hz(signal: &'static str, w: &Waveform, f0_search_hz: (f64, f64)) -> Result<f64, FitError> {
    check_waveform(signal, w)?;
    let n = w.t_s.len();
    let dur = w.t_s[n - 1] - w.t_s[0];
    let fs = (n - 1) as f64 / dur;
    let x: Vec<f64> = (0..n).map(|i| interp(w, w.t_s[0] + i as f64 / fs)).collect();
    // f0_autocorrelation_hz needs lag_max + 2 < n/2, lag_max = ceil(fs/f_min).
    let f_min = f0_search_hz.0.max(fs / (n as f64 / 2.0 - 4.0));
    if !(f_min < f0_search_hz.1) || n < 16 {
        return Err(FitError::TooFewCycles { signal, cycles: dur * f0_search_hz.1, f0_hz: f0_search_hz.1 });
    }
    crate::f0::f0_autocorrelation_hz(&x, fs, f_min, f0_search_hz.1).ok_or(FitError::NoPeriod { signal, f_min_hz: f_min, f_max_hz: f0_search_hz.1 })
}

/// The measured waveforms on the working grid.
struct Prepared {
    f0_est: f64,
    t0: f64,
    cycles: usize,
    /// WORK_SAMPLES_PER_CYCLE per cycle.
    t_s: Vec<f64>,
    area: Vec<f64>,
    egg: Option<Vec<f64>>,
    /// Stage A: PHASE_BINS per cycle, averaged over the cycles, and the sum of squares over all samples.
    area_fold: Vec<f64>,
    area_sq: f64,
    egg_fold: Option<Vec<f64>>,
    egg_sq: f64,
    egg_ac_sq: f64,
    /// Σ (g − mean)² of the EGG on the working grid.
    egg_ac_sq_work: f64,
}

fn prepare(area: &Waveform, egg: Option<&Waveform>, cfg: &FitConfig) -> Result<Prepared, FitError> {
    check_waveform("area", area)?;
    // An area is an opening: measurement noise may dip below zero at closure,
    // but a mean that is not positive is a sign or offset error, which the
    // fit would otherwise absorb into a poor error distance.
    let mean_area = area.values.iter().sum::<f64>() / area.values.len() as f64;
    if !(mean_area > 0.0) {
        return Err(FitError::BadWaveform { signal: "area", message: format!("the mean area is {mean_area} cm², not positive; a glottal area is an opening (≥ 0, up to noise at closure)") });
    }
    if let Some(e) = egg {
        check_waveform("egg", e)?;
    }
    let f0_est = estimate_f0_hz("area", area, cfg.f0_search_hz)?;
    let mut t0 = area.t_s[0];
    let mut t1 = area.t_s[area.t_s.len() - 1];
    if let Some(e) = egg {
        t0 = t0.max(e.t_s[0]);
        t1 = t1.min(e.t_s[e.t_s.len() - 1]);
    }
    let cycles_f = (t1 - t0) * f0_est;
    if !(cycles_f >= 2.0) {
        return Err(FitError::TooFewCycles { signal: if egg.is_some() { "area and egg" } else { "area" }, cycles: cycles_f.max(0.0), f0_hz: f0_est });
    }
    let cycles = (cycles_f.floor() as usize).min(cfg.max_cycles.max(2));
    let resample = |w: &Waveform, per_cycle: usize| -> (Vec<f64>, Vec<f64>) {
        let t: Vec<f64> = (0..cycles * per_cycle).map(|i| t0 + i as f64 / (f0_est * per_cycle as f64)).collect();
        let v = t.iter().map(|&ti| interp(w, ti)).collect();
        (t, v)
    };
    let (t_s, area_w) = resample(area, WORK_SAMPLES_PER_CYCLE);
    let egg_w = egg.map(|e| resample(e, WORK_SAMPLES_PER_CYCLE).1);
    let fold = |w: &Waveform| -> (Vec<f64>, f64, f64) {
        let (_, v) = resample(w, PHASE_BINS);
        let mut f = vec![0.0; PHASE_BINS];
        for (i, x) in v.iter().enumerate() {
            f[i % PHASE_BINS] += x / cycles as f64;
        }
        let sq = v.iter().map(|x| x * x).sum::<f64>();
        let mean = v.iter().sum::<f64>() / v.len() as f64;
        let ac = v.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>();
        (f, sq, ac)
    };
    let (area_fold, area_sq, _) = fold(area);
    if !(area_sq > 0.0) {
        return Err(FitError::BadWaveform { signal: "area", message: "the area is zero throughout".into() });
    }
    let (egg_fold, egg_sq, egg_ac_sq) = match egg {
        Some(e) => {
            let (f, sq, ac) = fold(e);
            if !(ac > 0.0) {
                return Err(FitError::BadWaveform { signal: "egg", message: "the EGG is constant".into() });
            }
            (Some(f), sq, ac)
        }
        None => (None, 0.0, 0.0),
    };
    let egg_ac_sq_work = egg_w.as_ref().map_or(0.0, |e| {
        let mean = e.iter().sum::<f64>() / e.len() as f64;
        e.iter().map(|x| (x - mean) * (x - mean)).sum()
    });
    Ok(Prepared { f0_est, t0, cycles, t_s, area: area_w, egg: egg_w, area_fold, area_sq, egg_fold, egg_sq, egg_ac_sq, egg_ac_sq_work })
}

// ---------------------------------------------------------------- fast model template

/// The shape parameters (everything but f0, φm and the EGG gain).
#[derive(Clone, Copy, Debug, PartialEq)]
struct Shape {
    xi_m_cm: f64,
    qa: f64,
    qs: f64,
    phi_v_rad: f64,
    phi_h_rad: f64,
}

/// The ribbon's areas over one cycle at `n_phase` equally spaced phases
/// 2πft = 2π b/n_phase with φm = 0 (the waveform as a function of phase does not
/// depend on f0). Same discretization as [`crate::glottogram`], but with
/// sin(θ − ψ) = sinθ cosψ − cosθ sinψ so each cell costs a few flops.
struct Template {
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
    fn new(grid: Grid, n_phase: usize) -> Template {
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
    fn eval(&mut self, s: &Shape, cfg: &FitConfig, area: &mut [f64], mut contact: Option<&mut [f64]>) {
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

// ---------------------------------------------------------------- parameter vectors

/// Unit-box coordinates ↔ parameters. Layout: [ξm, Qa, Qs, φv, φh, (k2)], then in Stage B [f0, φm].
fn lin(r: (f64, f64), x: f64) -> f64 {
    r.0 + (r.1 - r.0) * x
}
fn shape_of(b: &Bounds, x: &[f64]) -> Shape {
    Shape { xi_m_cm: lin(b.xi_m_cm, x[0]), qa: lin(b.qa, x[1]), qs: lin(b.qs, x[2]), phi_v_rad: lin(b.phi_v_rad, x[3]), phi_h_rad: lin(b.phi_h_rad, x[4]) }
}
fn k2_of(b: &Bounds, x: f64) -> f64 {
    (lin((b.egg_k2_cm2.0.ln(), b.egg_k2_cm2.1.ln()), x)).exp()
}

/// Least-squares EGG gain and residual for model shape `g` against data with dot product `mg` and ‖g‖² `gg`.
fn egg_gain(mg: f64, gg: f64) -> f64 {
    if gg > 0.0 && mg > 0.0 {
        mg / gg
    } else {
        0.0
    }
}

// ---------------------------------------------------------------- Stage A objective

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

struct Restart {
    x: Vec<f64>,
    objective: f64,
    shift: usize,
}

fn reflect(x: f64) -> f64 {
    let y = x.rem_euclid(2.0);
    if y > 1.0 {
        2.0 - y
    } else {
        y
    }
}

/// One annealing run (schedule in the module docs).
fn anneal(prep: &Prepared, cfg: &FitConfig, dim: usize, seed: u64, progress: &(dyn Fn(u64) + Sync)) -> Restart {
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
        y[d] = reflect(x[d] + step[d] * (2.0 * rng.next_f64() - 1.0));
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

// ---------------------------------------------------------------- Stage B objective

struct FineObjective<'a> {
    prep: &'a Prepared,
    cfg: &'a FitConfig,
    tpl: Template,
    area_t: Vec<f64>,
    contact_t: Vec<f64>,
    dim_shape: usize,
}

/// Stage B parameters, all in the unit box except φm (in cycles, unbounded, periodic).
struct FineValues {
    shape: Shape,
    k2: Option<f64>,
    f0_hz: f64,
    phi_m_rad: f64,
}

impl<'a> FineObjective<'a> {
    fn new(prep: &'a Prepared, cfg: &'a FitConfig, dim_shape: usize) -> Self {
        let n = FINE_TEMPLATE_POINTS;
        FineObjective { prep, cfg, tpl: Template::new(cfg.fine_grid, n), area_t: vec![0.0; n], contact_t: vec![0.0; n], dim_shape }
    }
    fn values(&self, x: &[f64]) -> FineValues {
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
/// `obj` from `x0`, with forward-difference Jacobians (step 1e-6 in unit-box
/// coordinates); at most `max_evals` residual evaluations. Returns (x, J, evaluations).
fn levenberg_marquardt(obj: &mut FineObjective, x0: &[f64], max_evals: usize) -> (Vec<f64>, f64, usize) {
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

/// (k1, e_E) of measured EGG `m` against the model shape `g` = 1/(c + k2).
fn egg_error(m: &[f64], g: &[f64]) -> (f64, f64) {
    let mg: f64 = m.iter().zip(g).map(|(a, b)| a * b).sum();
    let gg: f64 = g.iter().map(|b| b * b).sum();
    let k1 = egg_gain(mg, gg);
    let mean = m.iter().sum::<f64>() / m.len() as f64;
    let ac: f64 = m.iter().map(|a| (a - mean) * (a - mean)).sum();
    let res: f64 = m.iter().zip(g).map(|(a, b)| (a - k1 * b) * (a - k1 * b)).sum();
    (k1, (res / ac).sqrt())
}

// ---------------------------------------------------------------- the fit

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
    let run = || -> Vec<Restart> { (0..cfg.restarts).into_par_iter().map(|r| anneal(&prep, cfg, dim, restart_seed(cfg.seed, r), progress)).collect() };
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
    fn when_xoshiro_seeded_expect_reference_stream() {
        // First outputs of splitmix64 from state 0 (Vigna's reference
        // implementation, also the test vector used by the rand_xoshiro crate).
        let mut s = 0u64;
        assert_eq!(splitmix64(&mut s), 0xE220_A839_7B1D_CDAF);
        assert_eq!(splitmix64(&mut s), 0x6E78_9E6A_A1B9_65F4);
        // Uniform draws lie in [0, 1) and average to 0.5 within 4σ (σ = 1/√(12·n)).
        let mut r = Xoshiro256::seed_from_u64(7);
        let n = 100_000;
        let mean = (0..n).map(|_| r.next_f64()).sum::<f64>() / n as f64;
        assert!((mean - 0.5).abs() < 4.0 / (12.0 * n as f64).sqrt());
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
