//! Transient analysis: the implicit time step.
//!
//! The system `F(x) + dQ(x)/dt = b(t)` is discretized by the integrator the
//! graph selects (`integrator.rs`): every method writes the derivative at step
//! n as `dQ/dt ≈ α·Q_n + h_n`, with `h_n` built from past values only. Each
//! step then solves `R(x) = F(x) + α·Q(x) − (b − h) = 0`. The linear part
//! `G + α·C` is constant, so a linear graph is factored once per α and each
//! step is one sparse solve (`linear_solver.rs`: faer, or the compiled kernel
//! once it reproduced faer's solve). Nonlinear graphs run Newton in delta
//! form, `x ← x − J⁻¹R(x)`, so the converged point solves R = 0 exactly
//! whatever the accuracy of J⁻¹: on the low-rank fast path (`low_rank/`),
//! one sparse solve per step and Newton in the space of the nonlinear ports,
//! or on the general path (`newton.rs`), which refactors J numerically at
//! every iteration (the symbolic LU is computed once per graph) and is the
//! fallback when the fast path fails after a refresh of its reference point.
//! `simd.rs` holds the vector passes that run four lanes wide with AVX2.
//!
//! The step starts from a zero history: x = 0 at t = −dt, the zero initial state.

pub mod batch;
mod integrator;
pub(crate) mod linear_solver;
mod low_rank;
mod newton;
mod params;
mod simd;

use crate::circuit::Circuit;
use crate::element::{OutputKind, View};
use crate::error::SimError;
use crate::kernel;
use linear_solver::LinearSolver;
use low_rank::LowRank;
use params::ParamPhase;

use crate::element::ParamEffect;

/// The linear storage C split into its diagonal (by unknown) and its other
/// nonzero entries (row, col, value), in storage order, with the storage
/// positions each came from (for `refresh_storage`).
fn split_storage(circuit: &Circuit, split: &mut StorageSplit) {
    split.diag.iter_mut().for_each(|v| *v = 0.0);
    split.off.clear();
    split.diag_pos.clear();
    split.off_pos.clear();
    for (k, &(r, c)) in circuit.value_rc.iter().enumerate().take(circuit.nnz()) {
        match circuit.c[k] {
            0.0 => {}
            v if r == c => {
                split.diag[r as usize] = v;
                split.diag_pos.push((k as u32, r));
            }
            v => {
                split.off.push((r, c, v));
                split.off_pos.push(k as u32);
            }
        }
    }
}

/// `split_storage` again after a restamp, in place: when C's nonzero
/// entries are where they were (same count, each old one still nonzero),
/// only their values are copied, which is the same split for a tract whose
/// areas move (a contour changes values, not which entries are zero);
/// otherwise the full split, and true (which entries store changed).
/// Allocates nothing (every buffer has room for nnz).
fn refresh_storage(circuit: &Circuit, split: &mut StorageSplit) -> bool {
    let c = &circuit.c[..circuit.nnz()];
    let same = c.iter().filter(|v| **v != 0.0).count() == split.diag_pos.len() + split.off_pos.len()
        && split.diag_pos.iter().all(|&(k, _)| c[k as usize] != 0.0)
        && split.off_pos.iter().all(|&k| c[k as usize] != 0.0);
    if !same {
        split_storage(circuit, split);
        return true;
    }
    for &(k, r) in &split.diag_pos {
        split.diag[r as usize] = c[k as usize];
    }
    for (e, &k) in split.off.iter_mut().zip(&split.off_pos) {
        e.2 = c[k as usize];
    }
    false
}

/// C split for the history pass: its diagonal by unknown (most storage sits
/// on one unknown: a capacitance to ground, an inertance) and its other
/// nonzero entries (row, col, value), so Q = C·x is one vectorized pass plus
/// a short scatter; and where each came from in the value arrays.
pub(crate) struct StorageSplit {
    pub(crate) diag: Vec<f64>,
    pub(crate) off: Vec<(u32, u32, f64)>,
    diag_pos: Vec<(u32, u32)>,
    off_pos: Vec<u32>,
}

/// The time-stepping engine of one circuit. Allocation-free after construction.
pub struct Transient {
    pub circuit: Circuit,
    dt: f64,
    step_index: u64,
    n: usize,
    nnz: usize,
    x: Vec<f64>,
    x_iter: Vec<f64>,
    q_prev: Vec<f64>,
    q_prev2: Vec<f64>,
    /// h_n of `dQ/dt ≈ α·Q_n + h_n`. The trapezoidal rule carries it from
    /// step to step (built at the end of the last one); the others build it
    /// from Q at the start of each.
    hist: Vec<f64>,
    /// b − h: the sources' excitation minus the history.
    base_rhs: Vec<f64>,
    /// Whether `base_rhs` holds −h and no excitation yet: the trapezoidal
    /// history pass leaves it so; a step that failed after its sources did not.
    rhs_is_minus_h: bool,
    jac: Vec<f64>,
    f_nl: Vec<f64>,
    q_nl: Vec<f64>,
    df_nl: Vec<f64>,
    dq_nl: Vec<f64>,
    /// faer's LUs and the compiled kernel.
    solver: LinearSolver,
    /// The α at which a linear graph's matrix is factored in `solver`.
    factored_alpha: f64,
    /// G + α·C at `lin_alpha`, and the same by rows (unknowns 1..n): row
    /// pointers, column unknowns, storage positions and values.
    jac_lin: Vec<f64>,
    csr_ptr: Vec<u32>,
    csr_col: Vec<u32>,
    csr_pos: Vec<u32>,
    csr_val: Vec<f64>,
    lin_alpha: f64,
    residual: Vec<f64>,
    /// The solution two steps back, for the predictor; during a step, the
    /// previous one.
    x_prev2: Vec<f64>,
    /// Boxed: the step moves it out and back (`newton`), one pointer then.
    low_rank: Option<Box<LowRank>>,
    /// The contours and what each element last received.
    params: ParamPhase,
    /// The linear storage C split for the history pass.
    c_split: StorageSplit,
    /// Scratch of `forget_algebraic_history`: whether each row stores anything.
    row_stores: Vec<bool>,
    /// G and C changed since the main matrix was last factored.
    linear_changed: bool,
    inv_scale: Vec<f64>,
    /// Typical magnitude of each unknown (the absolute part of the Newton tolerance).
    scale: Vec<f64>,
    /// How often the low-rank reference point was refreshed.
    pub low_rank_refreshes: u64,
    probe_vals: Vec<f64>,
    probe_base_prev: Vec<f64>,
    /// Newton iterations summed over all steps.
    pub newton_iterations: u64,
    /// Make the fast path rebuild every unknown at every port-space iteration,
    /// as it must for elements that read unknowns beyond their Jacobian's
    /// columns (tests set it to exercise that mode on every graph).
    pub full_iterates: bool,
    /// Whether `q_nl` already holds Q_nl at the accepted point of this step.
    q_at_accepted: bool,
    /// Whether a batch wrote this step's main solve of `base_rhs` into its
    /// target (`presolved_target`), so the step uses it instead of solving.
    presolved: bool,
}

/// What the first half of a step leaves for the second.
#[derive(Clone, Copy, Debug)]
pub struct StepPlan {
    t_s: f64,
    alpha: f64,
}
impl Transient {
    pub fn new(mut circuit: Circuit) -> Result<Transient, SimError> {
        if let Some(i) = circuit.elements.iter().position(|e| !e.transient_capable()) {
            return Err(SimError::Unsupported(format!(
                "node `{}` is an AC-only reference load; it cannot run in the time domain (use `phonate ac`)",
                circuit.element_names[i]
            )));
        }
        let n = circuit.unknowns.len();
        let nnz = circuit.nnz();
        let m = n - 1;
        // Every element must take its contours' values: a field it cannot
        // vary is bad input, found here rather than at the first step (which
        // applies the t = 0 values again).
        let linear_controls = circuit.freeze_controls_at(0.0)? == ParamEffect::Linear;
        let solver = LinearSolver::new(&circuit)?;
        let params = ParamPhase::new(circuit.controls.clone(), circuit.settings.sample_rate_hz, circuit.settings.control_rate_hz);
        let dt = 1.0 / circuit.settings.sample_rate_hz;
        let n_probes = circuit.probes.len();
        // The CSC pattern (unknowns 1..n, stored 0-based) transposed to rows.
        let mut csr_ptr = vec![0u32; m + 1];
        for &r in &circuit.row_idx {
            csr_ptr[r + 1] += 1;
        }
        for i in 0..m {
            csr_ptr[i + 1] += csr_ptr[i];
        }
        let mut fill = csr_ptr.clone();
        let (mut csr_col, mut csr_pos) = (vec![0u32; nnz], vec![0u32; nnz]);
        for col in 0..m {
            for k in circuit.col_ptr[col]..circuit.col_ptr[col + 1] {
                let r = circuit.row_idx[k];
                let at = fill[r] as usize;
                csr_col[at] = (col + 1) as u32;
                csr_pos[at] = k as u32;
                fill[r] += 1;
            }
        }
        // Whether a contour reaches the linear stamps (found at t = 0): then
        // every entry has room, so a restamp never allocates.
        let room = if linear_controls { nnz } else { 0 };
        let mut c_split = StorageSplit { diag: vec![0.0; n], off: Vec::with_capacity(room), diag_pos: Vec::with_capacity(room), off_pos: Vec::with_capacity(room) };
        split_storage(&circuit, &mut c_split);
        Ok(Transient {
            dt,
            step_index: 0,
            n,
            nnz,
            x: vec![0.0; n],
            x_iter: vec![0.0; n],
            q_prev: vec![0.0; n],
            q_prev2: vec![0.0; n],
            hist: vec![0.0; n],
            base_rhs: vec![0.0; n],
            rhs_is_minus_h: true,
            jac: vec![0.0; nnz + 1],
            f_nl: vec![0.0; n],
            q_nl: vec![0.0; n],
            df_nl: vec![0.0; nnz + 1],
            dq_nl: vec![0.0; nnz + 1],
            solver,
            factored_alpha: f64::NAN,
            jac_lin: vec![0.0; nnz + 1],
            csr_ptr,
            csr_col,
            csr_pos,
            csr_val: vec![0.0; nnz],
            lin_alpha: f64::NAN,
            residual: vec![0.0; n],
            x_prev2: vec![0.0; n],
            low_rank: LowRank::new(&circuit, n).map(Box::new),
            params,
            c_split,
            row_stores: vec![false; n],
            linear_changed: false,
            inv_scale: (0..n).map(|i| if i == 0 { 0.0 } else { 1.0 / circuit.scale(i) }).collect(),
            scale: (0..n).map(|i| if i == 0 { 1.0 } else { circuit.scale(i) }).collect(),
            low_rank_refreshes: 0,
            probe_vals: vec![0.0; n_probes],
            probe_base_prev: vec![0.0; n_probes],
            newton_iterations: 0,
            full_iterates: false,
            q_at_accepted: false,
            presolved: false,
            circuit,
        })
    }

    /// Back to the zero initial state.
    pub fn reset(&mut self) {
        self.step_index = 0;
        for v in [&mut self.x, &mut self.q_prev, &mut self.q_prev2, &mut self.x_prev2, &mut self.hist, &mut self.base_rhs] {
            v.iter_mut().for_each(|z| *z = 0.0);
        }
        self.probe_base_prev.iter_mut().for_each(|z| *z = 0.0);
        self.rhs_is_minus_h = true;
        self.params.reset();
        for e in &mut self.circuit.elements {
            e.reset();
        }
        // The fast path starts again from its first reference point, with no
        // warm start: a reset run is bit-identical to a fresh one.
        if let Some(lr) = self.low_rank.as_mut() {
            lr.restart();
        }
        self.newton_iterations = 0;
    }

    pub fn dt_s(&self) -> f64 {
        self.dt
    }
    /// Time of the last completed step.
    pub fn t_s(&self) -> f64 {
        (self.step_index.saturating_sub(1)) as f64 * self.dt
    }
    pub fn steps_done(&self) -> u64 {
        self.step_index
    }
    /// The solution of the last step (index 0 is ground).
    pub fn x(&self) -> &[f64] {
        &self.x
    }
    /// Probe values of the last step, in `circuit.probes` order.
    pub fn probe_values(&self) -> &[f64] {
        &self.probe_vals
    }
    /// Whether the compiled kernel (`kernel/`) holds the current
    /// factorization, i.e. it reproduced faer's solve and is being used.
    pub fn uses_compiled_kernel(&self) -> bool {
        self.solver.uses_compiled_kernel()
    }
    /// Whether that kernel runs in the level order (`kernel::level_order`)
    /// rather than faer's.
    pub fn kernel_in_level_order(&self) -> bool {
        self.solver.kernel_in_level_order()
    }
    /// For tests: with every contour frozen at `t_s` (G and C stamped
    /// again), the main matrix of the last step's α (G + αC, plus the
    /// nonlinear Jacobian at the last loaded point on a nonlinear graph)
    /// refactored numerically on the compiled kernel, against a fresh faer
    /// factorization of the same matrix: the relative difference of their
    /// solves (`LinearSolver::refactor_against_faer`), or None when the
    /// kernel does not hold the factors. Run at least one step first; the
    /// next step factors again and re-applies every contour.
    pub fn refactor_against_faer_at(&mut self, t_s: f64, seed: u64) -> Result<Option<f64>, SimError> {
        self.circuit.freeze_controls_at(t_s)?;
        let alpha = if self.circuit.is_linear() { self.factored_alpha } else { self.low_rank.as_ref().map_or(self.lin_alpha, |lr| lr.alpha()) };
        for k in 0..self.nnz {
            self.jac[k] = self.circuit.g[k] + alpha * self.circuit.c[k];
        }
        if !self.circuit.is_linear() {
            for &p in &self.circuit.nonlinear_positions {
                let p = p as usize;
                self.jac[p] += self.df_nl[p] + alpha * self.dq_nl[p];
            }
        }
        let r = self.solver.refactor_against_faer(&self.circuit, &self.jac[..self.nnz], seed).map_err(|e| SimError::Singular { t_s, detail: format!("{e:?}") })?;
        // The main factors now hold this matrix: factor again at the next step.
        self.params.reset();
        self.linear_values_changed();
        self.factored_alpha = f64::NAN;
        Ok(r)
    }

    /// Energy stored in all elements at the last step, erg.
    pub fn stored_energy(&self) -> f64 {
        let view = View::new(&self.x, self.t_s());
        self.circuit.elements.iter().map(|e| e.stored_energy(&view)).sum()
    }

    /// Advances one time step: α and b − h, the solve (linear, or Newton on
    /// a nonlinear graph), then the history, the elements' accepted states
    /// and the probes at the accepted point.
    pub fn step(&mut self) -> Result<(), SimError> {
        let plan = self.begin_step()?;
        self.finish_step(plan)
    }

    /// The first half of a step: the parameter phase, α and the history,
    /// and the sources, which leave b − h in `base_rhs`.
    pub fn begin_step(&mut self) -> Result<StepPlan, SimError> {
        let plan = self.begin_params()?;
        self.excite(plan.t_s);
        Ok(plan)
    }

    /// `begin_step` before the sources: the parameter phase, α and the history.
    pub(crate) fn begin_params(&mut self) -> Result<StepPlan, SimError> {
        let t_s = self.step_index as f64 * self.dt;
        if !self.params.is_empty() && self.params.apply(self.step_index, t_s, &mut self.circuit)? == ParamEffect::Linear {
            self.linear_values_changed();
        }
        let alpha = self.alpha_and_history();
        Ok(StepPlan { t_s, alpha })
    }

    /// Whether a batch may keep this transient's history in its lanes: a
    /// linear graph under the trapezoidal rule, whose step is the main
    /// solve and one history pass (`batch.rs`).
    pub(crate) fn history_fits_lanes(&self) -> bool {
        self.circuit.is_linear() && self.circuit.settings.integrator == crate::graph::Integrator::Trapezoidal
    }

    /// The end of a linear step whose solve and history pass a batch ran
    /// (`bounded` its divergence test): what `finish_step` does after them.
    /// Its x stays as it was: the elements and probes read the solution in
    /// the batch (`x_lanes`, W values per unknown 1..n, this lane's at
    /// `lane`), which the batch copies back when it hands the history back,
    /// as it does before a failed divergence test, whose error names the
    /// unknown from x.
    pub(crate) fn finish_in_lanes(&mut self, plan: StepPlan, bounded: bool, x_lanes: &[f64], stride: usize, lane: usize) -> Result<(), SimError> {
        self.newton_iterations += 1;
        if !bounded {
            return Err(self.unbounded_error(plan.t_s));
        }
        accept_at(&mut self.circuit, &mut self.probe_vals, &mut self.probe_base_prev, self.dt, &View { x: x_lanes, t_s: plan.t_s, stride, lane });
        self.step_index += 1;
        Ok(())
    }

    /// The second half: the solve (linear, or Newton on a nonlinear graph),
    /// then the history, the elements' accepted states and the probes.
    pub fn finish_step(&mut self, plan: StepPlan) -> Result<(), SimError> {
        let r = if self.circuit.is_linear() { self.solve_linear(plan.t_s, plan.alpha) } else { self.solve_nonlinear(plan.t_s, plan.alpha) };
        // A presolve is for this step's first main solve only.
        self.presolved = false;
        r?;
        // A linear step's divergence test runs in the history pass, which
        // reads x anyway; on failure the step's history is not used again.
        if !self.store_history(plan.alpha, self.circuit.is_linear()) {
            return Err(self.unbounded_error(plan.t_s));
        }
        self.accept(plan.t_s);
        self.step_index += 1;
        Ok(())
    }

    /// Whether this step's first main solve (after `begin_step`) is of
    /// `base_rhs` with the factors the compiled kernel holds now, which
    /// a batch may then solve in a lane: a linear graph whose matrix needs
    /// no new factors, or the fast path with its A0 ready. The kernel and
    /// its factors' generation, when so.
    pub(crate) fn batchable_main_solve(&self, plan: &StepPlan) -> Option<(&kernel::CompiledLu, u64)> {
        let ready = if self.circuit.is_linear() {
            plan.alpha == self.factored_alpha && !self.linear_changed
        } else {
            self.circuit.settings.fast_path && self.low_rank.as_ref().is_some_and(|lr| lr.is_ready_at(plan.alpha))
        };
        if ready {
            self.solver.main_kernel()
        } else {
            None
        }
    }

    /// How often the main factors changed (factored, refactored or compiled):
    /// each change is a step whose main solve a batch leaves to the lane.
    pub fn main_factor_changes(&self) -> u64 {
        self.solver.generation()
    }

    /// b − h of this step (unknowns 1..n), after `begin_step`.
    pub(crate) fn main_rhs(&self) -> &[f64] {
        &self.base_rhs[1..]
    }

    /// Where this step's main solve goes (unknowns 1..n): a batch writes
    /// it there, and `finish_step` then uses it instead of solving. Only
    /// after `batchable_main_solve` said yes.
    pub(crate) fn presolved_target(&mut self) -> &mut [f64] {
        self.presolved = true;
        match self.low_rank.as_mut().filter(|_| !self.circuit.is_linear()) {
            Some(lr) => &mut lr.main_solution_mut()[1..],
            None => &mut self.x[1..],
        }
    }

    /// The parameter phase changed G and C: stamp them again, split the new
    /// storage, and make the next solve refactor (numerically, on the
    /// compiled kernel's structure, when it holds the factors). Allocates nothing.
    fn linear_values_changed(&mut self) {
        self.circuit.restamp_linear();
        if refresh_storage(&self.circuit, &mut self.c_split) {
            self.forget_algebraic_history();
        }
        self.linear_changed = true;
        // The nonlinear paths: G + αC by rows again, and a new A0.
        self.lin_alpha = f64::NAN;
        if let Some(lr) = self.low_rank.as_mut() {
            lr.restart();
        }
    }

    /// A row whose storage a contour removed (a tube section closed to zero
    /// area: its row is U = 0 now) keeps no history: a row without Q has
    /// dQ/dt = 0, so the trapezoidal rule's carried h, and the Q backward
    /// Euler and BDF2 build h from, are set to 0 there. Otherwise the old
    /// h would stay in the algebraic row (a Nyquist-rate flow under the
    /// trapezoidal rule, a two-sample click under BDF2). Rows that never
    /// stored anything already have h = 0 and are left as they are, so
    /// graphs whose storage never vanishes keep their samples. Allocates nothing.
    fn forget_algebraic_history(&mut self) {
        let stores = &mut self.row_stores;
        stores.iter_mut().for_each(|v| *v = false);
        for (r, &c) in self.c_split.diag.iter().enumerate() {
            stores[r] |= c != 0.0;
        }
        for &(r, _, c) in &self.c_split.off {
            stores[r as usize] |= c != 0.0;
        }
        for &r in &self.circuit.nonlinear_element_rows {
            stores[r] = true;
        }
        for (r, _) in stores.iter().enumerate().skip(1).filter(|(_, s)| !**s) {
            if self.hist[r] != 0.0 || self.q_prev[r] != 0.0 || self.q_prev2[r] != 0.0 {
                (self.hist[r], self.base_rhs[r], self.q_prev[r], self.q_prev2[r]) = (0.0, 0.0, 0.0, 0.0);
            }
        }
    }

    /// A linear graph's step: one solve, with G + αC factored (and the kernel
    /// compiled) again only when α changed, or refactored in place when a
    /// contour changed G or C.
    fn solve_linear(&mut self, t_s: f64, alpha: f64) -> Result<(), SimError> {
        if alpha != self.factored_alpha || self.linear_changed {
            for k in 0..self.nnz {
                self.jac[k] = self.circuit.g[k] + alpha * self.circuit.c[k];
            }
            let jac = &self.jac[..self.nnz];
            // A new α compiles (and checks) again; a contour's change only refactors.
            let refactored = alpha == self.factored_alpha && self.solver.refactor_main(jac);
            if !refactored {
                self.solver.factor_main(&self.circuit, jac).map_err(|e| SimError::Singular { t_s, detail: format!("{e:?}") })?;
                self.solver.compile_kernel(&self.circuit, jac);
            }
            self.factored_alpha = alpha;
            self.linear_changed = false;
        }
        if !std::mem::take(&mut self.presolved) {
            self.solver.solve_main_into(&self.base_rhs, &mut self.x);
        }
        self.x[0] = 0.0;
        self.newton_iterations += 1;
        // The divergence test follows in `store_history`'s pass.
        Ok(())
    }

    /// G + α·C into `jac_lin` and its row copy, when α changed.
    fn set_linear_jacobian(&mut self, alpha: f64) {
        if alpha != self.lin_alpha {
            for k in 0..self.nnz {
                self.jac_lin[k] = self.circuit.g[k] + alpha * self.circuit.c[k];
            }
            for (v, &p) in self.csr_val.iter_mut().zip(&self.csr_pos) {
                *v = self.jac_lin[p as usize];
            }
            self.lin_alpha = alpha;
        }
    }

    /// The elements' accepted states and the probes at the accepted point.
    fn accept(&mut self, t_s: f64) {
        let view = View::new(&self.x, t_s);
        accept_at(&mut self.circuit, &mut self.probe_vals, &mut self.probe_base_prev, self.dt, &view);
    }
}

/// `Transient::accept` at the point `view` shows (the transient's own x, or
/// its lane of a batch's solutions).
fn accept_at(circuit: &mut Circuit, probe_vals: &mut [f64], probe_base_prev: &mut [f64], dt: f64, view: &View) {
    for e in &mut circuit.elements {
        e.accept(view);
    }
    for (k, p) in circuit.probes.iter().enumerate() {
        probe_vals[k] = match p.info.kind {
            OutputKind::Instant => circuit.elements[p.element].output(p.output, view),
            OutputKind::Derivative { of, scale } => {
                let v = circuit.elements[p.element].output(of, view);
                let d = scale * (v - probe_base_prev[k]) / dt;
                probe_base_prev[k] = v;
                d
            }
        };
    }
}
