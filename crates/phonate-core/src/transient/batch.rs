//! A batch: up to W variants of one graph (a sweep's runs) stepped together,
//! their main sparse solves done in W SIMD lanes of one pattern walk
//! (`kernel/lanes.rs`).
//!
//! Each lane is a whole [`Transient`]: its parameters, sources, history,
//! Newton and probes are its own, and only the one solve per step that
//! touches every stored entry (the linear graph's x = A⁻¹(b − h), the fast
//! path's y = A0⁻¹(b − h)) runs in the lanes, with each lane's own factors.
//! A lane solve is bit-identical to the lane's own (`LaneLu`), so every
//! lane's samples are those of the same run alone, whatever the batch.
//! A lane whose step needs anything else (new factors at a new α or after a
//! contour, a refreshed reference point, the general path) does it by itself
//! within its step, and a lane whose kernel has another structure solves by
//! itself; a lane that fails leaves the batch with its error and the others
//! go on. Allocation-free per step.

use super::{StepPlan, Transient};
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

/// Up to W transients stepped together.
pub struct Batch<const W: usize> {
    lanes: Vec<Transient>,
    states: Vec<LaneState>,
    kernel: Option<LaneLu<W>>,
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
        Batch { lanes, states, kernel: None, slots: [Slot::Empty; W], plans: [None; W], in_lanes: [false; W], lane_solves: 0 }
    }

    pub fn len(&self) -> usize {
        self.lanes.len()
    }

    pub fn is_empty(&self) -> bool {
        self.lanes.is_empty()
    }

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
    pub fn retire(&mut self, i: usize) {
        if matches!(self.states[i], LaneState::Running) {
            self.states[i] = LaneState::Done;
        }
    }

    /// The lanes, for the caller to take back when the batch is done.
    pub fn into_lanes(self) -> (Vec<Transient>, Vec<LaneState>) {
        (self.lanes, self.states)
    }

    /// One step of every running lane; a lane whose step fails leaves the
    /// batch (`LaneState::Failed`). Allocates nothing.
    pub fn step(&mut self) {
        self.in_lanes = [false; W];
        for i in 0..self.lanes.len() {
            self.plans[i] = None;
            if !matches!(self.states[i], LaneState::Running) {
                continue;
            }
            match self.lanes[i].begin_step() {
                Ok(plan) => self.plans[i] = Some(plan),
                Err(e) => {
                    self.states[i] = LaneState::Failed(e);
                    continue;
                }
            }
            self.in_lanes[i] = self.load_lane(i);
            self.lane_solves += self.in_lanes[i] as u64;
        }
        if let Some(k) = self.kernel.as_mut().filter(|_| self.in_lanes.iter().any(|b| *b)) {
            let mut rhs: [Option<&[f64]>; W] = [None; W];
            for (i, t) in self.lanes.iter().enumerate().filter(|(i, _)| self.in_lanes[*i]) {
                rhs[i] = Some(t.main_rhs());
            }
            k.set_rhs_lanes(&rhs);
            k.solve();
            let mut targets: [Option<&mut [f64]>; W] = std::array::from_fn(|_| None);
            for (i, t) in self.lanes.iter_mut().enumerate().filter(|(i, _)| self.in_lanes[*i]) {
                targets[i] = Some(t.presolved_target());
            }
            k.solutions_into(&mut targets);
        }
        for i in 0..self.lanes.len() {
            let Some(plan) = self.plans[i] else { continue };
            if let Err(e) = self.lanes[i].finish_step(plan) {
                self.states[i] = LaneState::Failed(e);
            }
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
                    self.kernel = Some(LaneLu::new(k));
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
