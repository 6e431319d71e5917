//! Contours: a parameter that follows time. A contour is a list of points
//! (t_s, value) and an interpolation between them; before the first point and
//! after the last the value holds. Values are vectors (one number for a scalar
//! field), interpolated element by element. The graph's `controls:` section
//! and `--control NODE.FIELD=FILE.csv` both become a [`Control`]
//! (`graph/controls.rs` checks them); the solver's parameter phase evaluates
//! each at the start of a step and hands changed values to the element
//! (`Element::set_param`).
//!
//! A control may also carry generators ([`GeneratorSpec`]): the perturbations
//! of a real voice (Klatt & Klatt 1990's flutter; jitter and shimmer, the
//! cycle-to-cycle variation that Praat measures, REFERENCE_NEXT §5), which
//! multiply the value of the points (or of the field, without points). A
//! contour stays a function of time alone: its value at t does not depend on
//! the times it was asked before, so a reset run and `ac --at` see the same
//! values as a fresh run.

use std::f64::consts::PI;
use std::sync::{Mutex, PoisonError};

use serde::{Deserialize, Serialize};

/// How a contour goes from one point to the next.
#[derive(Copy, Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum Interpolation {
    /// Straight lines between the points (the default).
    #[default]
    Linear,
    /// Each point's value holds until the next point.
    Step,
    /// A raised cosine between the points: ½(1 − cos πu) of the way at fraction u,
    /// so the contour's slope is zero at every point (no clicks at onsets).
    Smooth,
}

/// Points (t_s, value) with values of `width` numbers each, stored flat,
/// and the generators that multiply a one-number value.
#[derive(Clone, Debug, PartialEq)]
pub struct Contour {
    times_s: Vec<f64>,
    values: Vec<f64>,
    width: usize,
    pub interpolation: Interpolation,
    generators: Option<Generators>,
}

impl Contour {
    /// `values` holds `times_s.len()` rows of `width` numbers. The caller has
    /// checked that the times are finite and strictly increasing and that
    /// there is at least one point.
    pub fn new(times_s: Vec<f64>, values: Vec<f64>, width: usize, interpolation: Interpolation) -> Contour {
        assert!(!times_s.is_empty() && width > 0 && values.len() == times_s.len() * width, "a contour needs points of one width");
        Contour { times_s, values, width, interpolation, generators: None }
    }

    /// The contour with `specs` multiplying its value; the caller has checked
    /// each spec ([`GeneratorSpec::problems`]), that the width is 1, that no
    /// kind appears twice, and that a cycle-to-cycle generator without
    /// `period_s` is on a frequency (its own period is the cycle).
    pub fn with_generators(mut self, specs: Vec<GeneratorSpec>) -> Contour {
        assert!(specs.is_empty() || self.width == 1, "generators multiply a one-number value");
        self.generators = (!specs.is_empty()).then(|| Generators::new(specs));
        self
    }

    /// The generators of this contour, as given.
    pub fn generators(&self) -> &[GeneratorSpec] {
        self.generators.as_ref().map_or(&[], |g| &g.specs)
    }

    pub fn width(&self) -> usize {
        self.width
    }

    pub fn times_s(&self) -> &[f64] {
        &self.times_s
    }

    fn row(&self, i: usize) -> &[f64] {
        &self.values[i * self.width..(i + 1) * self.width]
    }

    /// The contour's value at `t_s` into `out` (length `width`), the
    /// generators' factor included; allocates nothing.
    pub fn eval_into(&self, t_s: f64, out: &mut [f64]) {
        self.points_into(t_s, out);
        if let Some(g) = &self.generators {
            let base = |t: f64| {
                let mut v = [0.0];
                self.points_into(t, &mut v);
                v[0]
            };
            out[0] *= g.factor(t_s, &base);
        }
    }

    /// The points' interpolated value at `t_s`, without the generators.
    fn points_into(&self, t_s: f64, out: &mut [f64]) {
        let n = self.times_s.len();
        // Index of the first point after t: 0 before the first, n after the last.
        let k = self.times_s.partition_point(|&t| t <= t_s);
        if k == 0 {
            out.copy_from_slice(self.row(0));
            return;
        }
        if k == n || self.interpolation == Interpolation::Step {
            out.copy_from_slice(self.row(k - 1));
            return;
        }
        let (t0, t1) = (self.times_s[k - 1], self.times_s[k]);
        let u = (t_s - t0) / (t1 - t0);
        let w = match self.interpolation {
            Interpolation::Smooth => 0.5 * (1.0 - (std::f64::consts::PI * u).cos()),
            _ => u,
        };
        for ((o, a), b) in out.iter_mut().zip(self.row(k - 1)).zip(self.row(k)) {
            // a + w·(b − a) is exact at w = 0; at w = 1 the next segment takes over.
            *o = a + w * (b - a);
        }
    }

    /// Whether the value at `t_s` equals the value at every later time.
    pub fn settled_at(&self, t_s: f64) -> bool {
        self.generators.is_none() && t_s >= self.times_s[self.times_s.len() - 1]
    }
}

/// A perturbation generator of a control, as written in the graph:
/// `generators: [Flutter(amplitude_percent: 25.0), Jitter(percent: 1.0, seed: 7)]`.
/// Each multiplies the control's value (its points', or the field's own
/// value when the control has no points); several multiply together.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum GeneratorSpec {
    /// Klatt & Klatt (1990) eq. 1, as a factor: ΔF0/F0 = (FL/50)/100 ·
    /// [sin(2π·12.7t) + sin(2π·7.1t) + sin(2π·4.7t)], FL = `amplitude_percent`
    /// (0–100; 25 sounds natural). The value is multiplied by 1 + ΔF0/F0.
    Flutter { amplitude_percent: f64 },
    /// Cycle-to-cycle jitter: the value is divided by 1 + ε_k for cycle k, so
    /// a frequency's period is T(1 + ε_k); ε_k is Gaussian with σ = (p/100)·√π/2,
    /// which makes the expected local jitter (Praat) equal to p = `percent`.
    /// The cycles: periods of the value itself (a field in Hz), or of
    /// `period_s`; the held value changes at `phase` (0 to 1) of a cycle, so
    /// it can change where the voice's pulse is and the pulse-to-pulse
    /// periods are the held ones.
    Jitter {
        percent: f64,
        seed: u64,
        #[serde(default)]
        period_s: Option<f64>,
        #[serde(default)]
        phase: f64,
    },
    /// Cycle-to-cycle shimmer: the value is multiplied by 1 + ε_k, ε_k as for
    /// jitter, so the expected local shimmer (Praat, %) of the value is `percent`.
    Shimmer {
        percent: f64,
        seed: u64,
        #[serde(default)]
        period_s: Option<f64>,
        #[serde(default)]
        phase: f64,
    },
}

/// Largest jitter or shimmer percent: with σ = 8.9% at 10%, a factor
/// 1 + ε_k ≤ 0 needs an 11σ draw (probability below 1e-28 a cycle); a
/// pathological voice has a few percent (Praat's manual: MDVP's thresholds
/// 1.04% jitter, 3.81% shimmer).
pub const MAX_PERTURBATION_PERCENT: f64 = 10.0;

/// Klatt & Klatt (1990) eq. 1's three flutter frequencies, Hz.
const FLUTTER_HZ: [f64; 3] = [12.7, 7.1, 4.7];

impl GeneratorSpec {
    /// The generator's name as written (`Flutter`, `Jitter`, `Shimmer`).
    pub fn name(&self) -> &'static str {
        match self {
            GeneratorSpec::Flutter { .. } => "Flutter",
            GeneratorSpec::Jitter { .. } => "Jitter",
            GeneratorSpec::Shimmer { .. } => "Shimmer",
        }
    }

    /// The `period_s` of a cycle-to-cycle generator, and whether it is one.
    pub fn cycle_period_s(&self) -> (bool, Option<f64>) {
        match self {
            GeneratorSpec::Flutter { .. } => (false, None),
            GeneratorSpec::Jitter { period_s, .. } | GeneratorSpec::Shimmer { period_s, .. } => (true, *period_s),
        }
    }

    /// Every problem with the numbers (nothing is clamped).
    pub fn problems(&self) -> Vec<String> {
        let mut p = Vec::new();
        match self {
            GeneratorSpec::Flutter { amplitude_percent: a } => {
                if !(a.is_finite() && (0.0..=100.0).contains(a)) {
                    p.push(format!("Flutter: `amplitude_percent` must be from 0 to 100 (Klatt & Klatt 1990's FL), got {a}"));
                }
            }
            GeneratorSpec::Jitter { percent, period_s, phase, .. } | GeneratorSpec::Shimmer { percent, period_s, phase, .. } => {
                if !(phase.is_finite() && (0.0..1.0).contains(phase)) {
                    p.push(format!("{}: `phase` is a fraction of a cycle, from 0 to below 1, got {phase}", self.name()));
                }
                if !(percent.is_finite() && (0.0..=MAX_PERTURBATION_PERCENT).contains(percent)) {
                    p.push(format!("{}: `percent` must be from 0 to {MAX_PERTURBATION_PERCENT}, got {percent}", self.name()));
                }
                if let Some(t) = period_s {
                    if !(t.is_finite() && *t > 0.0) {
                        p.push(format!("{}: `period_s` must be finite and > 0, got {t}", self.name()));
                    }
                }
            }
        }
        p
    }
}

/// A cycle-to-cycle generator at run time.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Held {
    /// Divides (jitter) or multiplies (shimmer) the value.
    divides: bool,
    sigma: f64,
    stream: u64,
    /// None: the cycles are the periods of the value itself.
    period_s: Option<f64>,
    /// Fraction of a cycle at which the held value changes.
    phase: f64,
}

impl Held {
    fn factor(&self, k: u64) -> f64 {
        let z = phonate_rng::Xoshiro256::seed_from_u64(phonate_rng::stream_seed(self.stream, k)).normal();
        let f = 1.0 + self.sigma * z;
        if self.divides {
            1.0 / f
        } else {
            f
        }
    }

    /// The index of the held value at `cycles` (cycles since t = 0 of the
    /// value itself, or t/period_s): it changes at phase + k.
    fn index(&self, cycles: f64) -> u64 {
        (cycles - self.phase + 1.0).floor().max(0.0) as u64
    }
}

/// The stretch of the value's own phase that holds the last time asked: a
/// cache of the walk from t = 0, so each step costs O(1). Over
/// [start_s, end_s) the jitter's index is `k` and the phase grows at `v_hz`.
#[derive(Clone, Copy, Debug)]
struct Cycle {
    k: u64,
    start_s: f64,
    end_s: f64,
    cycles_at_start: f64,
    v_hz: f64,
}

/// The generators of one contour at run time.
#[derive(Debug)]
struct Generators {
    specs: Vec<GeneratorSpec>,
    /// FL/5000 of the flutter, 0 without one.
    flutter: f64,
    jitter: Option<Held>,
    shimmer: Option<Held>,
    /// A Mutex (no allocation to lock) rather than a Cell keeps a graph Sync.
    own: Mutex<Option<Cycle>>,
}

impl Clone for Generators {
    fn clone(&self) -> Self {
        Generators::new(self.specs.clone())
    }
}

impl PartialEq for Generators {
    fn eq(&self, other: &Self) -> bool {
        self.specs == other.specs
    }
}

impl Generators {
    fn new(specs: Vec<GeneratorSpec>) -> Generators {
        let mut g = Generators { specs: Vec::new(), flutter: 0.0, jitter: None, shimmer: None, own: Mutex::new(None) };
        // σ with E|ε_{k+1} − ε_k| = 2σ/√π = p/100 for independent Gaussian draws.
        let sigma = |p: f64| p / 100.0 * PI.sqrt() / 2.0;
        for s in &specs {
            match *s {
                GeneratorSpec::Flutter { amplitude_percent } => g.flutter = amplitude_percent / 5000.0,
                // Distinct streams for the two kinds, so one seed gives unrelated draws.
                GeneratorSpec::Jitter { percent, seed, period_s, phase } => g.jitter = Some(Held { divides: true, sigma: sigma(percent), stream: phonate_rng::stream_seed(seed, 1), period_s, phase }),
                GeneratorSpec::Shimmer { percent, seed, period_s, phase } => g.shimmer = Some(Held { divides: false, sigma: sigma(percent), stream: phonate_rng::stream_seed(seed, 2), period_s, phase }),
            }
        }
        g.specs = specs;
        g
    }

    fn flutter_factor(&self, t_s: f64) -> f64 {
        if self.flutter == 0.0 {
            return 1.0;
        }
        1.0 + self.flutter * FLUTTER_HZ.iter().map(|f| (2.0 * PI * f * t_s).sin()).sum::<f64>()
    }

    /// The jitter's factor at `t_s`, with `own_k` its index on the value's own cycles.
    fn jitter_factor(&self, t_s: f64, own_k: u64) -> f64 {
        match self.jitter {
            Some(h) => h.factor(match h.period_s {
                Some(p) => h.index(t_s / p),
                None => own_k,
            }),
            None => 1.0,
        }
    }

    /// The factor at `t_s` of a contour whose points give `base`.
    fn factor(&self, t_s: f64, base: &dyn Fn(f64) -> f64) -> f64 {
        let needs_own = [self.jitter, self.shimmer].iter().flatten().any(|h| h.period_s.is_none());
        let (k, cycles) = if needs_own { self.own_phase(t_s, base) } else { (0, 0.0) };
        let mut f = self.flutter_factor(t_s) * self.jitter_factor(t_s, k);
        if let Some(h) = self.shimmer {
            f *= h.factor(h.index(match h.period_s {
                Some(p) => t_s / p,
                None => cycles,
            }));
        }
        f
    }

    /// The jitter's index and the value's own phase (cycles since t = 0) at
    /// `t_s`. The phase grows at the value v (points, flutter and jitter;
    /// shimmer does not set a cycle) held from the start of each stretch:
    /// stretch 0 ends at the jitter's phase (a whole cycle at phase 0), each
    /// later one lasts one cycle, 1/v(t_k).
    fn own_phase(&self, t_s: f64, base: &dyn Fn(f64) -> f64) -> (u64, f64) {
        let first = self.jitter.map_or(0.0, |h| h.phase);
        let first = if first > 0.0 { first } else { 1.0 };
        let stretch = |k: u64, start_s: f64, cycles_at_start: f64| {
            let v = base(start_s) * self.flutter_factor(start_s) * self.jitter_factor(start_s, k);
            let span = if k == 0 { first } else { 1.0 };
            // A value that is not a positive frequency holds (the element refuses it).
            let end_s = if v > 0.0 && v.is_finite() { start_s + span / v } else { f64::INFINITY };
            // A period below the time's resolution cannot end: hold this stretch.
            Cycle { k, start_s, end_s: if end_s > start_s { end_s } else { f64::INFINITY }, cycles_at_start, v_hz: v }
        };
        let mut guard = self.own.lock().unwrap_or_else(PoisonError::into_inner);
        let mut c = match *guard {
            Some(c) if t_s >= c.start_s => c,
            _ => stretch(0, 0.0, 0.0),
        };
        while t_s >= c.end_s {
            let cycles = if c.k == 0 { first } else { c.cycles_at_start + 1.0 };
            c = stretch(c.k + 1, c.end_s, cycles);
        }
        *guard = Some(c);
        (c.k, c.cycles_at_start + (t_s - c.start_s) * c.v_hz)
    }
}

/// A contour bound to one field of one node (index in graph order).
#[derive(Clone, Debug, PartialEq)]
pub struct Control {
    pub node: usize,
    /// `NODE.FIELD` as the user wrote it.
    pub path: String,
    pub field: String,
    pub contour: Contour,
}

/// A contour from a CSV file: two columns `t_s,value` (an optional header line
/// whose first cell is not a number), one point per line; blank lines and
/// lines starting with `#` are skipped. Errors name the line.
pub fn parse_contour_csv(text: &str) -> Result<(Vec<f64>, Vec<f64>), String> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let (mut times, mut values) = (Vec::new(), Vec::new());
    for (i, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let cells: Vec<&str> = line.split(',').map(str::trim).collect();
        let header = times.is_empty() && cells.first().is_some_and(|c| c.parse::<f64>().is_err());
        if header {
            continue;
        }
        if cells.len() != 2 {
            return Err(format!("line {}: expected two columns `t_s,value`, found {}", i + 1, cells.len()));
        }
        let num = |c: &str, what: &str| c.parse::<f64>().map_err(|_| format!("line {}: {what} `{c}` is not a number", i + 1));
        times.push(num(cells[0], "time")?);
        values.push(num(cells[1], "value")?);
    }
    if times.is_empty() {
        return Err("no points (expected lines `t_s,value`)".into());
    }
    Ok((times, values))
}

/// The first problem with a contour's times: empty, non-finite, or not
/// strictly increasing (1-based point numbers, as a user counts them).
pub fn check_times(times_s: &[f64]) -> Result<(), String> {
    if times_s.is_empty() {
        return Err("a contour needs at least one point".into());
    }
    for (i, &t) in times_s.iter().enumerate() {
        if !t.is_finite() {
            return Err(format!("point {}: the time must be finite, got {t}", i + 1));
        }
        if i > 0 && !(t > times_s[i - 1]) {
            return Err(format!("point {}: times must be strictly increasing ({t} s after {} s)", i + 1, times_s[i - 1]));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn at(c: &Contour, t: f64) -> Vec<f64> {
        let mut out = vec![0.0; c.width()];
        c.eval_into(t, &mut out);
        out
    }

    #[test]
    fn when_evaluating_each_interpolation_expect_the_closed_forms() {
        let points = || (vec![0.0, 1.0, 3.0], vec![0.0, 10.0, 2.0, 4.0, 2.0, 8.0]);
        let (t, v) = points();
        let lin = Contour::new(t, v, 2, Interpolation::Linear);
        assert_eq!(at(&lin, -1.0), vec![0.0, 10.0], "holds before the first point");
        assert_eq!(at(&lin, 0.5), vec![1.0, 7.0]);
        assert_eq!(at(&lin, 2.0), vec![2.0, 6.0]);
        assert_eq!(at(&lin, 9.0), vec![2.0, 8.0], "holds after the last point");
        let (t, v) = points();
        let step = Contour::new(t, v, 2, Interpolation::Step);
        assert_eq!(at(&step, 0.99), vec![0.0, 10.0]);
        assert_eq!(at(&step, 1.0), vec![2.0, 4.0]);
        let (t, v) = points();
        let smooth = Contour::new(t, v, 2, Interpolation::Smooth);
        // Raised cosine: half way at the midpoint (cos(π/2) rounds to 6e-17),
        // ½(1 − cos(π/4)) at a quarter.
        let h = at(&smooth, 0.5);
        assert!((h[0] - 1.0).abs() < 1e-15 && (h[1] - 7.0).abs() < 1e-15, "{h:?}");
        let w = 0.5 * (1.0 - (std::f64::consts::PI / 4.0).cos());
        let q = at(&smooth, 0.25);
        assert!((q[0] - 2.0 * w).abs() < 1e-15 && (q[1] - (10.0 - 6.0 * w)).abs() < 1e-14, "{q:?}");
        assert!(smooth.settled_at(3.0) && !smooth.settled_at(2.9));
    }

    #[test]
    fn when_reading_a_contour_csv_expect_points_and_located_errors() {
        assert_eq!(parse_contour_csv("t_s,value\n0,1\n0.5, 2\n").unwrap(), (vec![0.0, 0.5], vec![1.0, 2.0]));
        assert_eq!(parse_contour_csv("\u{feff}0,1\n").unwrap(), (vec![0.0], vec![1.0]));
        assert_eq!(parse_contour_csv("0,1\n0.5,x\n").unwrap_err(), "line 2: value `x` is not a number");
        assert_eq!(parse_contour_csv("0,1,2\n").unwrap_err(), "line 1: expected two columns `t_s,value`, found 3");
        assert!(parse_contour_csv("t_s,value\n").is_err());
        assert_eq!(check_times(&[0.0, 0.0]).unwrap_err(), "point 2: times must be strictly increasing (0 s after 0 s)");
        assert!(check_times(&[0.0, f64::NAN]).is_err());
        assert!(check_times(&[]).is_err());
    }

    /// The times in [0, t_end) where the contour's value changes, sampled every `dt`.
    fn changes(c: &Contour, t_end: f64, dt: f64) -> Vec<(f64, f64)> {
        let mut out = Vec::new();
        let mut last = f64::NAN;
        let mut v = [0.0];
        for i in 0..(t_end / dt) as usize {
            let t = i as f64 * dt;
            c.eval_into(t, &mut v);
            if v[0] != last {
                out.push((t, v[0]));
                last = v[0];
            }
        }
        out
    }

    fn local(x: &[f64]) -> f64 {
        let d: f64 = x.windows(2).map(|w| (w[1] - w[0]).abs()).sum::<f64>() / (x.len() - 1) as f64;
        d / (x.iter().sum::<f64>() / x.len() as f64)
    }

    #[test]
    fn when_jitter_on_a_frequency_expect_held_cycles_of_its_own_period_with_the_requested_local_jitter() {
        let c = Contour::new(vec![0.0], vec![100.0], 1, Interpolation::Linear).with_generators(vec![GeneratorSpec::Jitter { percent: 1.0, seed: 7, period_s: None, phase: 0.3 }]);
        // Sampled every 1 µs: each value holds for one period of itself
        // (1/v, to the µs), so the periods are T(1 + ε_k).
        let ch = changes(&c, 20.0, 1e-6);
        // The first change is at 0.3 of the first period (`phase`).
        assert!((ch[1].0 - 0.3 / ch[0].1).abs() < 1.1e-6, "{:?}", &ch[..2]);
        let mut periods = Vec::new();
        for w in ch[1..].windows(2) {
            let (t0, v0) = w[0];
            assert!(((w[1].0 - t0) - 1.0 / v0).abs() < 1.1e-6, "cycle at {t0} s lasts {} s, its period {}", w[1].0 - t0, 1.0 / v0);
            periods.push(1.0 / v0);
        }
        // Local jitter of ~2000 periods: expected 1% exactly (σ√π/2 rule);
        // its sampling spread over 2000 correlated pairs is ~1.7%, so 6% is
        // 3.5 standard deviations.
        let j = local(&periods);
        assert!(periods.len() > 1900 && (j / 0.01 - 1.0).abs() < 0.06, "{} periods, local jitter {j}", periods.len());
        // A function of time alone: asked again out of order, the same values.
        let (mut a, mut b) = ([0.0], [0.0]);
        c.eval_into(13.3, &mut a);
        c.eval_into(0.2, &mut b);
        let fresh = c.clone();
        let (mut a2, mut b2) = ([0.0], [0.0]);
        fresh.eval_into(0.2, &mut b2);
        fresh.eval_into(13.3, &mut a2);
        assert_eq!((a, b), (a2, b2));
    }

    #[test]
    fn when_shimmer_with_a_period_and_flutter_expect_held_factors_and_klatts_sum_of_sines() {
        let c = Contour::new(vec![0.0, 1.0], vec![2.0, 4.0], 1, Interpolation::Linear).with_generators(vec![GeneratorSpec::Shimmer { percent: 3.0, seed: 1, period_s: Some(0.01), phase: 0.0 }]);
        // Over each 10 ms cycle the factor holds: value / base is constant.
        let ratio = |t: f64| {
            let mut v = [0.0];
            c.eval_into(t, &mut v);
            v[0] / (2.0 + 2.0 * t.min(1.0))
        };
        assert!((ratio(0.5012) - ratio(0.5098)).abs() < 1e-12 && ratio(0.5012) != ratio(0.5102));
        let factors: Vec<f64> = (0..3000).map(|k| ratio(k as f64 * 0.01 + 0.005)).collect();
        // Expected local shimmer 3% (σ√π/2 rule); spread ~1.4% over 3000, so 6%.
        assert!((local(&factors) / 0.03 - 1.0).abs() < 0.06, "{}", local(&factors));
        // Klatt & Klatt (1990) eq. 1 with FL = 25%: ΔF0/F0 = (25/50)/100·Σ sin.
        let f = Contour::new(vec![0.0], vec![100.0], 1, Interpolation::Linear).with_generators(vec![GeneratorSpec::Flutter { amplitude_percent: 25.0 }]);
        let t = 0.123;
        let mut v = [0.0];
        f.eval_into(t, &mut v);
        let klatt = 100.0 + (25.0 / 50.0) * (100.0 / 100.0) * [12.7, 7.1, 4.7].iter().map(|h: &f64| (2.0 * PI * h * t).sin()).sum::<f64>();
        assert!((v[0] - klatt).abs() < 1e-12, "{} vs {klatt}", v[0]);
        assert!(!f.settled_at(1e9), "a generator never settles");
    }

    #[test]
    fn when_generator_numbers_bad_expect_each_named() {
        assert!(GeneratorSpec::Jitter { percent: -1.0, seed: 0, period_s: None, phase: 0.0 }.problems()[0].contains("`percent` must be from 0 to 10"));
        assert!(GeneratorSpec::Shimmer { percent: 1.0, seed: 0, period_s: Some(0.0), phase: 0.5 }.problems()[0].contains("`period_s` must be finite and > 0"));
        assert!(GeneratorSpec::Flutter { amplitude_percent: 101.0 }.problems()[0].contains("0 to 100"));
    }
}
