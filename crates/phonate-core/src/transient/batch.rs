//! A batch: up to W variants of one graph (a sweep's runs) stepped together,
//! their main sparse solves done in W SIMD lanes of one pattern walk
//! (`kernel/lanes.rs`).
//!
//! Each lane is a whole [`Transient`]: its parameters, sources, Newton and
//! probes are its own, and the one solve per step that touches every stored
//! entry (the linear graph's x = A⁻¹(b − h), the fast path's y = A0⁻¹(b − h))
//! runs in the lanes, with each lane's own factors. A linear lane under the
//! trapezoidal rule keeps its history h in the batch too (`HistoryLanes`):
//! the lanes' right-hand sides hold −h, each lane adds its sources there,
//! and one pass across the lanes builds the next h and the divergence test
//! from the lanes' solutions, so its step is the sources, the solve, that
//! pass and its elements' accepted states. A lane solve and that pass run
//! the lane's own operations in the lane's own order, so every lane's
//! samples are those of the same run alone, whatever the batch, to the bit.
//! A lane whose step needs anything else (new factors at a new α or after a
//! contour, a refreshed reference point, the general path) takes its
//! history back and does it by itself within its step, and a lane whose
//! kernel has another structure solves by itself; a lane that fails leaves
//! the batch with its error and the others go on. Allocation-free per step.

use super::{simd, StepPlan, Transient};
use crate::error::SimError;
use crate::kernel::lanes::LaneLu;

/// Which factors a lane's slot of the batch kernel holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Slot {
    /// None yet, or another lane's.
    Empty,
    /// The lane's factors of this generation.
    Copied(u64),
    /// The lane's kernel of this generation has another structure.
    Foreign(u64),
}

/// A lane's state in the batch.
#[derive(Debug)]
pub enum LaneState {
    Running,
    /// Retired by the caller (its run is complete, or a probe failed).
    Done,
    /// Its step failed: the error, as the same run alone reports it.
    Failed(SimError),
}

/// The trapezoidal history of the lanes that keep it in the batch, by
/// unknown (1..n) and lane, with what its pass reads: each lane's diagonal
/// storage and divergence scales, copied when the lane hands its history
/// over. While `owned[l]`, lane l's own h and b − h are stale and the batch
/// kernel's right-hand side of lane l holds −h.
struct HistoryLanes<const W: usize> {
    h: Vec<[f64; W]>,
    cd: Vec<[f64; W]>,
    inv_scale: Vec<[f64; W]>,
    owned: [bool; W],
}

impl<const W: usize> HistoryLanes<W> {
    fn new(m: usize) -> HistoryLanes<W> {
        HistoryLanes { h: vec![[0.0; W]; m], cd: vec![[0.0; W]; m], inv_scale: vec![[0.0; W]; m], owned: [false; W] }
    }

    /// Lane `l`'s history into the batch, with −h into `b`. Allocates nothing.
    fn take(&mut self, l: usize, t: &Transient, b: &mut [[f64; W]]) {
        if self.owned[l] {
            return;
        }
        let m = self.h.len();
        let own = t.hist[1..].iter().zip(&t.base_rhs[1..]).zip(&t.c_split.diag[1..]).zip(&t.inv_scale[1..]);
        let here = self.h.iter_mut().zip(&mut b[..m]).zip(&mut self.cd).zip(&mut self.inv_scale);
        for ((((h, b), c), s), (((th, tb), tc), ts)) in here.zip(own) {
            (h[l], b[l], c[l], s[l]) = (*th, *tb, *tc, *ts);
        }
        self.owned[l] = true;
    }

    /// Lane `l`'s history back to it (h, and −h as its next right-hand side
    /// before sources, as its own history pass leaves them), with its last
    /// solution, which its elements read in the batch (`x`).
    fn give_back(&mut self, l: usize, t: &mut Transient, b: &[[f64; W]], x: &[[f64; W]]) {
        if !self.owned[l] {
            return;
        }
        for j in 0..self.h.len() {
            t.hist[j + 1] = self.h[j][l];
            t.base_rhs[j + 1] = b[j][l];
            t.x[j + 1] = x[j][l];
        }
        t.x[0] = 0.0;
        t.rhs_is_minus_h = true;
        self.owned[l] = false;
    }

    /// The trapezoidal history pass of `Transient::store_history` on every
    /// lane at once, from the solutions `x`: h ← −(2α·c·x + h) and b = −h on
    /// the diagonal storage, then each owned lane's other storage entries in
    /// its own order; true at `[l]` when lane l's x passes the divergence
    /// test. A lane not owned gets numbers nobody reads.
    fn pass(&mut self, lanes: &[Transient], a2: &[f64; W], b: &mut [[f64; W]], x: &[[f64; W]]) -> [bool; W] {
        let m = self.h.len();
        let (h, b, x) = (&mut self.h[..m], &mut b[..m], &x[..m]);
        let bounded = diagonal_history(h, b, x, &self.cd, &self.inv_scale, a2);
        for (l, t) in lanes.iter().enumerate().filter(|(l, _)| self.owned[*l]) {
            for &(r, c, v) in &t.c_split.off {
                let (r, c) = (r as usize - 1, c as usize - 1);
                h[r][l] -= a2[l] * (v * x[c][l]);
                b[r][l] = -h[r][l];
            }
        }
        bounded
    }
}

/// The diagonal part of `HistoryLanes::pass`: lane l's divergence test in
/// `[l]`. With one α in every lane (one graph's sample rate) the
/// interleaved arrays are passed flat to the single voice's pass, which
/// runs the same operations on every entry; its one answer for all lanes is
/// taken apart lane by lane only when it fails.
fn diagonal_history<const W: usize>(h: &mut [[f64; W]], b: &mut [[f64; W]], x: &[[f64; W]], cd: &[[f64; W]], inv_scale: &[[f64; W]], a2: &[f64; W]) -> [bool; W] {
    let m = h.len();
    let (b, x, cd, inv_scale) = (&mut b[..m], &x[..m], &cd[..m], &inv_scale[..m]);
    if a2.iter().all(|a| a.to_bits() == a2[0].to_bits()) {
        if simd::trapezoidal_history::<true>(h.as_flattened_mut(), b.as_flattened_mut(), x.as_flattened(), cd.as_flattened(), None, a2[0], inv_scale.as_flattened()) {
            return [true; W];
        }
    } else {
        for j in 0..m {
            for l in 0..W {
                h[j][l] = -(a2[l] * (cd[j][l] * x[j][l]) + h[j][l]);
                b[j][l] = -h[j][l];
            }
        }
    }
    std::array::from_fn(|l| x.iter().zip(inv_scale).all(|(x, s)| (x[l] * s[l]).abs() <= 1e12))
}

/// Up to W transients stepped together.
pub struct Batch<const W: usize> {
    lanes: Vec<Transient>,
    states: Vec<LaneState>,
    kernel: Option<LaneLu<W>>,
    history: Option<HistoryLanes<W>>,
    slots: [Slot; W],
    plans: [Option<StepPlan>; W],
    in_lanes: [bool; W],
    lane_solves: u64,
}

impl<const W: usize> Batch<W> {
    /// A batch of the given transients (at most W; each starts where it is).
    pub fn new(lanes: Vec<Transient>) -> Batch<W> {
        assert!(lanes.len() <= W && W > 0, "a batch holds 1..=W lanes");
        let states = lanes.iter().map(|_| LaneState::Running).collect();
        Batch { lanes, states, kernel: None, history: None, slots: [Slot::Empty; W], plans: [None; W], in_lanes: [false; W], lane_solves: 0 }
    }

    pub fn len(&self) -> usize {
        self.lanes.len()
    }

    pub fn is_empty(&self) -> bool {
        self.lanes.is_empty()
    }

    /// Lane `i`, for its probes. A running linear lane's solution and
    /// history may be the batch's: its `x()` is current again once it is
    /// retired or taken back (`into_lanes`).
    pub fn lane(&self, i: usize) -> &Transient {
        &self.lanes[i]
    }

    pub fn state(&self, i: usize) -> &LaneState {
        &self.states[i]
    }

    /// How many lane-steps had their main solve in the lanes (the rest
    /// solved by themselves).
    pub fn lane_solves(&self) -> u64 {
        self.lane_solves
    }

    /// Whether any lane still runs.
    pub fn any_running(&self) -> bool {
        self.states.iter().any(|s| matches!(s, LaneState::Running))
    }

    /// Stops stepping lane `i` (its run is complete, or its caller failed it).
    /// Its history and solution are its own again: the batch's lanes of a
    /// retired run are solved on (with garbage) while the others go on.
    pub fn retire(&mut self, i: usize) {
        if matches!(self.states[i], LaneState::Running) {
            self.states[i] = LaneState::Done;
            self.give_back(i);
        }
    }

    /// The lanes, each with its history, for the caller to take back when
    /// the batch is done.
    pub fn into_lanes(mut self) -> (Vec<Transient>, Vec<LaneState>) {
        for l in 0..self.lanes.len() {
            self.give_back(l);
        }
        (self.lanes, self.states)
    }

    /// Lane `l`'s history and solution back to it, when the batch holds them.
    fn give_back(&mut self, l: usize) {
        if let (Some(hist), Some(k)) = (self.history.as_mut(), self.kernel.as_mut()) {
            let (b, x) = k.rhs_and_solution();
            hist.give_back(l, &mut self.lanes[l], b, x);
        }
    }

    /// One step of every running lane; a lane whose step fails leaves the
    /// batch (`LaneState::Failed`). Allocates nothing.
    pub fn step(&mut self) {
        self.in_lanes = [false; W];
        let mut a2 = [0.0; W];
        // Lanes, their states, plans and α are indexed together.
        #[allow(clippy::needless_range_loop)]
        for i in 0..self.lanes.len() {
            self.plans[i] = None;
            if !matches!(self.states[i], LaneState::Running) {
                continue;
            }
            let whole = self.lanes[i].history_fits_lanes();
            let plan = if whole { self.lanes[i].begin_params() } else { self.lanes[i].begin_step() };
            let plan = match plan {
                Ok(plan) => plan,
                Err(e) => {
                    self.states[i] = LaneState::Failed(e);
                    continue;
                }
            };
            self.plans[i] = Some(plan);
            self.in_lanes[i] = self.load_lane(i);
            self.lane_solves += self.in_lanes[i] as u64;
            if whole {
                self.place_history(i, plan);
                a2[i] = 2.0 * plan.alpha;
            }
        }
        let mut bounded = [false; W];
        let owned = self.history.as_ref().map_or([false; W], |h| h.owned);
        if let Some(k) = self.kernel.as_mut().filter(|_| self.in_lanes.iter().any(|b| *b)) {
            let mut rhs: [Option<&[f64]>; W] = [None; W];
            for (i, t) in self.lanes.iter().enumerate().filter(|(i, _)| self.in_lanes[*i] && !owned[*i]) {
                rhs[i] = Some(t.main_rhs());
            }
            if rhs.iter().any(|r| r.is_some()) {
                k.set_rhs_lanes(&rhs);
            }
            k.solve();
            if let Some(hist) = self.history.as_mut().filter(|h| h.owned.iter().any(|o| *o)) {
                let (b, x) = k.rhs_and_solution();
                bounded = hist.pass(&self.lanes, &a2, b, x);
            }
            // A lane whose history is here reads its solution here too.
            let mut targets: [Option<&mut [f64]>; W] = std::array::from_fn(|_| None);
            for (i, t) in self.lanes.iter_mut().enumerate().filter(|(i, _)| self.in_lanes[*i] && !owned[*i]) {
                targets[i] = Some(t.presolved_target());
            }
            if targets.iter().any(|t| t.is_some()) {
                k.solutions_into(&mut targets);
            }
        }
        for i in 0..self.lanes.len() {
            let Some(plan) = self.plans[i] else { continue };
            let whole_in_lanes = owned[i] && self.in_lanes[i];
            if whole_in_lanes && !bounded[i] {
                // The failed divergence test names its unknown from the lane's own x.
                self.give_back(i);
            }
            let r = match self.kernel.as_mut().filter(|_| whole_in_lanes) {
                Some(k) => self.lanes[i].finish_in_lanes(plan, bounded[i], k.rhs_and_solution().1.as_flattened(), W, i),
                None => self.lanes[i].finish_step(plan),
            };
            if let Err(e) = r {
                self.states[i] = LaneState::Failed(e);
                self.give_back(i);
            }
        }
    }

    /// For a lane that may keep its history in the batch: when its solve is
    /// in the lanes this step, its history there (taken over if it was its
    /// own) and its sources added to it; otherwise its history back and its
    /// own sources, for a step by itself.
    fn place_history(&mut self, i: usize, plan: StepPlan) {
        let lane = &mut self.lanes[i];
        match (self.kernel.as_mut(), self.history.as_mut()) {
            (Some(k), Some(hist)) if self.in_lanes[i] => {
                let (b, _) = k.rhs_and_solution();
                hist.take(i, lane, b);
                lane.excite_lane(plan.t_s, b.as_flattened_mut(), W, i);
            }
            (Some(k), Some(hist)) => {
                let (b, x) = k.rhs_and_solution();
                hist.give_back(i, lane, b, x);
                lane.excite(plan.t_s);
            }
            _ => lane.excite(plan.t_s),
        }
    }

    /// Puts lane `i`'s factors into the batch kernel when they changed;
    /// false when this step's main solve is the lane's own.
    fn load_lane(&mut self, i: usize) -> bool {
        let plan = self.plans[i].expect("planned");
        let Some((k, generation)) = self.lanes[i].batchable_main_solve(&plan) else { return false };
        match self.slots[i] {
            Slot::Copied(g) if g == generation => {}
            Slot::Foreign(g) if g == generation => return false,
            _ => match self.kernel.as_mut() {
                None => {
                    // The first kernel sets the batch's structure; it fills
                    // every slot, which the other lanes then own no longer.
                    let lanes = LaneLu::new(k);
                    self.history = Some(HistoryLanes::new(lanes.rhs_len()));
                    self.kernel = Some(lanes);
                    self.slots = [Slot::Empty; W];
                    self.slots[i] = Slot::Copied(generation);
                }
                Some(lanes) if lanes.same_structure(k) => {
                    lanes.set_lane(i, k);
                    self.slots[i] = Slot::Copied(generation);
                }
                Some(_) => {
                    self.slots[i] = Slot::Foreign(generation);
                    return false;
                }
            },
        }
        true
    }
}
