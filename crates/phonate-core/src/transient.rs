//! Transient analysis: the implicit time step.
//!
//! The system `F(x) + dQ(x)/dt = b(t)` is discretized by the integrator the
//! graph selects. Every method writes the derivative at step n as
//! `dQ/dt ≈ α·Q_n + h_n`, with `h_n` built from past values only:
//! - trapezoidal: α = 2/dt, h = −(α·Q_{n−1} + Q̇_{n−1}) = −(2α·Q_{n−1} + h_{n−1})
//!   (Q̇_{n−1} = α·Q_{n−1} + h_{n−1}), so h is carried from step to step and
//!   updated in one pass at the end of each, with no Q or Q̇ stored;
//! - backward Euler: α = 1/dt, h = −α·Q_{n−1};
//! - BDF2: α = 3/(2dt), h = −(4·Q_{n−1} − Q_{n−2})/(2dt) (backward Euler first).
//!
//! Each step then solves `R(x) = F(x) + α·Q(x) − (b − h) = 0`. The linear part
//! `G + α·C` is constant, so a linear graph is factored once and each step is one
//! sparse solve. Nonlinear graphs run Newton in delta form, `x ← x − J⁻¹R(x)`,
//! so the converged point solves R = 0 exactly whatever the accuracy of J⁻¹:
//! - the fast path factors A0 = G + αC + J_nl(x_ref) once and precomputes
//!   Z = A0⁻¹P_K, the responses to the k rows K of the nonlinear elements (the
//!   tract seen from the glottis as a source behind an impedance). Each step
//!   makes one sparse solve, then runs Newton in the k-dimensional port space
//!   on the few unknowns C the nonlinear elements read (`newton_reduced_with`) to
//!   √rtol, or, while A0 is unchanged, starts from port coordinates
//!   extrapolated from the last two steps (`newton_fast`), and finishes with
//!   delta-form steps J⁻¹R by the Woodbury identity to rtol (`refine_ports_with`). Every iterate is x = y − Z'·u (Z' = A0⁻¹P_K',
//!   K' ⊇ K every row the nonlinear elements touch, their linear entries'
//!   rows as well), which satisfies every row outside K' up to rounding, so R
//!   is computed on K' alone, the iterate is built only on the unknowns those
//!   rows read, and a step changes u only. That step is the one the general
//!   path would accept (its convergence test is implied by a bound on u's
//!   change), and it restores the digits the port-space form loses when J_nl
//!   is large (a closing glottis): one sparse solve per step in all, and one
//!   rebuild of x. Linear terms of a nonlinear element (KCL ±U, the
//!   kinematics dx/dt = v) are declared as linear entries, so K holds only
//!   the truly nonlinear rows (3 for two masses);
//! - the general path refactors J numerically at every iteration (the symbolic
//!   LU is computed once per graph); it is the fallback when the k×k system is
//!   singular or the fast Newton does not converge after a refresh of A0.
//!
//! The step starts from a zero history: x = 0 at t = −dt, the zero initial state.

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::sparse::linalg::lu as splu;
use faer::sparse::{SparseColMatRef, SymbolicSparseColMatRef};
use faer::{Conj, MatMut, Par};

use crate::circuit::Circuit;
use crate::element::{Excite, Load, OutputKind, View};
use crate::error::SimError;
use crate::graph::Integrator;
use crate::kernel::CompiledLu;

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
    symbolic: splu::SymbolicLu<usize>,
    numeric: splu::NumericLu<usize, f64>,
    factor_mem: MemBuffer,
    solve_mem: MemBuffer,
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
    low_rank: Option<LowRank>,
    /// The compiled kernel of the matrix in `numeric` (A or A0), when enabled.
    compiled: Option<CompiledLu>,
    /// Whether `compiled` holds the factorization now in `numeric`.
    compiled_valid: bool,
    kernel_work: Vec<f64>,
    /// The kernel's elimination order by levels (`kernel::level_order`),
    /// and faer's row and column orders copied for a fallback build.
    level_order: Option<(Vec<usize>, Vec<usize>)>,
    compiled_levels: bool,
    faer_rows: Vec<usize>,
    faer_cols: Vec<usize>,
    check_a: Vec<f64>,
    check_b: Vec<f64>,
    /// The linear storage C split into its diagonal (by unknown; most
    /// storage sits on one unknown: a capacitance to ground, an inertance)
    /// and its other nonzero entries (row, col, value), so Q = C·x is one
    /// vectorized pass plus a short scatter.
    c_diag: Vec<f64>,
    c_off: Vec<(u32, u32, f64)>,
    inv_scale: Vec<f64>,
    /// Typical magnitude of each unknown (the absolute part of the Newton tolerance).
    scale: Vec<f64>,
    numeric_general: splu::NumericLu<usize, f64>,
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
}

impl Transient {
    pub fn new(circuit: Circuit) -> Result<Transient, SimError> {
        if let Some(i) = circuit.elements.iter().position(|e| !e.transient_capable()) {
            return Err(SimError::Unsupported(format!(
                "node `{}` is an AC-only reference load; it cannot run in the time domain (use `phonate ac`)",
                circuit.element_names[i]
            )));
        }
        let n = circuit.unknowns.len();
        let nnz = circuit.nnz();
        let m = n - 1;
        let sym = SymbolicSparseColMatRef::new_checked(m, m, &circuit.col_ptr, None, &circuit.row_idx);
        let symbolic = splu::factorize_symbolic_lu(sym, Default::default())
            .map_err(|e| SimError::Singular { t_s: 0.0, detail: format!("the sparsity pattern could not be factored ({e:?})") })?;
        let factor_mem = MemBuffer::new(symbolic.factorize_numeric_lu_scratch::<f64>(Par::Seq, Default::default()));
        let solve_mem = MemBuffer::new(symbolic.solve_in_place_scratch::<f64>(1, Par::Seq));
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
        // Diagonals that G, C or a nonlinear element can make nonzero, and
        // the rows of nonlinear entries (matrix index = unknown − 1).
        let mut last = vec![false; m];
        for &p in &circuit.nonlinear_positions {
            last[circuit.value_rc[p as usize].0 as usize - 1] = true;
        }
        let diag_nonzero: Vec<bool> = (0..m)
            .map(|j| {
                (circuit.col_ptr[j]..circuit.col_ptr[j + 1])
                    .filter(|&k| circuit.row_idx[k] == j)
                    .any(|k| circuit.g[k] != 0.0 || circuit.c[k] != 0.0 || circuit.nonlinear_positions.binary_search(&(k as u32)).is_ok())
            })
            .collect();
        let mut c_diag = vec![0.0; n];
        let mut c_off = Vec::new();
        for (k, &(r, c)) in circuit.value_rc.iter().enumerate().take(nnz) {
            match circuit.c[k] {
                0.0 => {}
                v if r == c => c_diag[r as usize] = v,
                v => c_off.push((r, c, v)),
            }
        }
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
            symbolic,
            numeric: splu::NumericLu::new(),
            factor_mem,
            solve_mem,
            factored_alpha: f64::NAN,
            jac_lin: vec![0.0; nnz + 1],
            csr_ptr,
            csr_col,
            csr_pos,
            csr_val: vec![0.0; nnz],
            lin_alpha: f64::NAN,
            residual: vec![0.0; n],
            x_prev2: vec![0.0; n],
            low_rank: LowRank::new(&circuit, n),
            compiled: None,
            compiled_valid: false,
            kernel_work: vec![0.0; n],
            level_order: if circuit.settings.compiled_kernel { crate::kernel::level_order(m, &circuit.col_ptr, &circuit.row_idx, &diag_nonzero, &last) } else { None },
            compiled_levels: false,
            faer_rows: vec![0; n - 1],
            faer_cols: vec![0; n - 1],
            check_a: vec![0.0; n],
            check_b: vec![0.0; n],
            c_diag,
            c_off,
            inv_scale: (0..n).map(|i| if i == 0 { 0.0 } else { 1.0 / circuit.scale(i) }).collect(),
            scale: (0..n).map(|i| if i == 0 { 1.0 } else { circuit.scale(i) }).collect(),
            numeric_general: splu::NumericLu::new(),
            low_rank_refreshes: 0,
            probe_vals: vec![0.0; n_probes],
            probe_base_prev: vec![0.0; n_probes],
            newton_iterations: 0,
            full_iterates: false,
            q_at_accepted: false,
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
        for e in &mut self.circuit.elements {
            e.reset();
        }
        // The fast path starts again from its first reference point, with no
        // warm start: a reset run is bit-identical to a fresh one.
        if let Some(lr) = self.low_rank.as_mut() {
            lr.ready = false;
            lr.u_history = 0;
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
    /// Energy stored in all elements at the last step, erg.
    /// Whether the compiled kernel (`kernel.rs`) holds the current
    /// factorization, i.e. it reproduced faer's solve and is being used.
    pub fn uses_compiled_kernel(&self) -> bool {
        self.compiled.is_some() && self.compiled_valid
    }
    /// Whether that kernel runs in the level order (`kernel::level_order`)
    /// rather than faer's.
    pub fn kernel_in_level_order(&self) -> bool {
        self.uses_compiled_kernel() && self.compiled_levels
    }
    pub fn stored_energy(&self) -> f64 {
        let view = View { x: &self.x, t_s: self.t_s() };
        self.circuit.elements.iter().map(|e| e.stored_energy(&view)).sum()
    }

    fn alpha_and_history(&mut self) -> f64 {
        let dt = self.dt;
        let method = self.circuit.settings.integrator;
        let first = self.step_index == 0;
        let (hist, q, q2) = (&mut self.hist[..], &self.q_prev[..], &self.q_prev2[..]);
        match method {
            // h is carried from the end of the last step (`step`).
            Integrator::Trapezoidal => 2.0 / dt,
            Integrator::BackwardEuler => {
                let a = 1.0 / dt;
                for (h, q) in hist.iter_mut().zip(q) {
                    *h = -a * q;
                }
                a
            }
            Integrator::Bdf2 if first => {
                let a = 1.0 / dt;
                for (h, q) in hist.iter_mut().zip(q) {
                    *h = -a * q;
                }
                a
            }
            Integrator::Bdf2 => {
                let a = 1.5 / dt;
                for ((h, q), q2) in hist.iter_mut().zip(q).zip(q2) {
                    *h = -(4.0 * q - q2) / (2.0 * dt);
                }
                a
            }
        }
    }

    /// Factors `self.jac` into the main (`general = false`) or the general-path numeric LU.
    fn factor(&mut self, t_s: f64, general: bool) -> Result<(), SimError> {
        let m = self.n - 1;
        let sym = SymbolicSparseColMatRef::new_checked(m, m, &self.circuit.col_ptr, None, &self.circuit.row_idx);
        let a = SparseColMatRef::new(sym, &self.jac[..self.nnz]);
        let num = if general { &mut self.numeric_general } else { &mut self.numeric };
        self.symbolic
            .factorize_numeric_lu(num, a, Par::Seq, MemStack::new(&mut self.factor_mem), Default::default())
            .map(|_| ())
            .map_err(|e| SimError::Singular { t_s, detail: format!("{e:?}") })
    }

    /// Solves in place with the main (`general = false`) or general-path LU.
    fn solve(symbolic: &splu::SymbolicLu<usize>, numeric: &splu::NumericLu<usize, f64>, mem: &mut MemBuffer, v: &mut [f64]) {
        let m = v.len() - 1;
        let lu = splu::LuRef::new_unchecked(symbolic, numeric);
        lu.solve_in_place_with_conj(Conj::No, MatMut::from_column_major_slice_mut(&mut v[1..], m, 1), Par::Seq, MemStack::new(mem));
        v[0] = 0.0;
    }

    /// Solves in place with the factorization in `numeric` (A or A0): the
    /// compiled kernel when it holds it, faer's solve otherwise.
    fn solve_main(&mut self, v: &mut [f64]) {
        match self.compiled.as_ref().filter(|_| self.compiled_valid) {
            Some(k) => {
                k.solve(&mut v[1..], &mut self.kernel_work);
                v[0] = 0.0;
            }
            None => Self::solve(&self.symbolic, &self.numeric, &mut self.solve_mem, v),
        }
    }

    /// Solves A·x = b (`b` into `x`) with the factorization in `numeric`:
    /// the kernel reads b and writes x directly; faer's solve copies first.
    fn solve_main_into(&mut self, b: &[f64], x: &mut [f64]) {
        match self.compiled.as_ref().filter(|_| self.compiled_valid) {
            Some(k) => {
                k.solve_into(&b[1..], &mut x[1..]);
                x[0] = 0.0;
            }
            None => {
                x.copy_from_slice(b);
                Self::solve(&self.symbolic, &self.numeric, &mut self.solve_mem, x);
            }
        }
    }

    /// Compiles the matrix in `jac` (factored by faer in `numeric`) into the
    /// kernel: in the level order when it reproduces faer's solve, else in
    /// faer's own orders when that does, else not at all.
    fn compile_kernel(&mut self) {
        self.compiled_valid = false;
        if !self.circuit.settings.compiled_kernel {
            return;
        }
        let order = self.level_order.take();
        let ok = order.as_ref().is_some_and(|(rows, cols)| self.compile_in(rows, cols));
        self.level_order = order;
        self.compiled_levels = ok;
        if ok {
            return;
        }
        let (mut rows, mut cols) = (std::mem::take(&mut self.faer_rows), std::mem::take(&mut self.faer_cols));
        {
            let lu = splu::LuRef::new_unchecked(&self.symbolic, &self.numeric);
            rows.copy_from_slice(lu.row_perm().arrays().0);
            cols.copy_from_slice(lu.col_perm().arrays().0);
        }
        self.compile_in(&rows, &cols);
        (self.faer_rows, self.faer_cols) = (rows, cols);
    }

    /// Builds the kernel in the given orders and keeps it if it reproduces
    /// faer's solve.
    fn compile_in(&mut self, rows: &[usize], cols: &[usize]) -> bool {
        let m = self.n - 1;
        let built = match &mut self.compiled {
            Some(k) => k.rebuild(&self.circuit.col_ptr, &self.circuit.row_idx, &self.jac[..self.nnz], rows, cols),
            None => {
                self.compiled = CompiledLu::new(m, &self.circuit.col_ptr, &self.circuit.row_idx, &self.jac[..self.nnz], rows, cols);
                self.compiled.is_some()
            }
        };
        let Some(k) = self.compiled.as_ref().filter(|_| built) else { return false };
        // Check against faer on a deterministic pseudo-random right-hand side.
        let (a, b) = (&mut self.check_a, &mut self.check_b);
        let mut seed = 0x9e3779b97f4a7c15u64;
        a[0] = 0.0;
        for v in a.iter_mut().skip(1) {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            *v = (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5;
        }
        b.copy_from_slice(a);
        Self::solve(&self.symbolic, &self.numeric, &mut self.solve_mem, a);
        k.solve(&mut b[1..], &mut self.kernel_work);
        let norm = a.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let diff = a.iter().zip(b.iter()).fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
        self.compiled_valid = diff <= 1e-9 * norm;
        self.compiled_valid
    }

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

    /// R(x_iter) = (G + αC)·x + F_nl + α·Q_nl − (b − h), after `load_nonlinear`;
    /// by rows, so each entry is accumulated in a register.
    fn compute_residual(&mut self, alpha: f64) {
        let x = &self.x_iter;
        self.residual[0] = 0.0;
        for i in 1..self.n {
            let (a, b) = (self.csr_ptr[i - 1] as usize, self.csr_ptr[i] as usize);
            let mut acc = self.f_nl[i] + alpha * self.q_nl[i] - self.base_rhs[i];
            for (&c, &v) in self.csr_col[a..b].iter().zip(&self.csr_val[a..b]) {
                acc += v * x[c as usize];
            }
            self.residual[i] = acc;
        }
    }

    /// Factors A0 at the current iterate and precomputes Z' = A0⁻¹·P_K' (whose columns K are Z).
    fn prepare_low_rank(&mut self, alpha: f64) -> bool {
        self.compiled_valid = false;
        let Some(lr) = self.low_rank.as_mut() else { return false };
        for k in 0..self.nnz {
            self.jac[k] = self.jac_lin[k];
        }
        for (i, &p) in self.circuit.nonlinear_positions.iter().enumerate() {
            let p = p as usize;
            lr.j0[i] = self.df_nl[p] + alpha * self.dq_nl[p];
            self.jac[p] += lr.j0[i];
        }
        lr.alpha = alpha;
        let m = self.n - 1;
        let sym = SymbolicSparseColMatRef::new_checked(m, m, &self.circuit.col_ptr, None, &self.circuit.row_idx);
        let a = SparseColMatRef::new(sym, &self.jac[..self.nnz]);
        if self.symbolic.factorize_numeric_lu(&mut self.numeric, a, Par::Seq, MemStack::new(&mut self.factor_mem), Default::default()).is_err() {
            return false;
        }
        // A rebuild reuses the first compile's buffers: O(m³) flops, no allocation.
        self.compile_kernel();
        let mut lr = self.low_rank.take().expect("checked above");
        let n = self.n;
        let (k, kr) = (lr.rows.len(), lr.check_rows.len());
        let mut finite = true;
        for j in 0..kr {
            let col = &mut lr.z_check[j * n..(j + 1) * n];
            col.iter_mut().for_each(|v| *v = 0.0);
            col[lr.check_rows[j]] = 1.0;
            self.solve_main(col);
            finite &= col.iter().all(|v| v.is_finite());
        }
        self.low_rank = Some(lr);
        if !finite {
            return false;
        }
        let lr = self.low_rank.as_mut().expect("just put back");
        let nc = lr.cols.len();
        for ci in 0..nc {
            for j in 0..k {
                lr.zc[ci * k + j] = lr.z_check[lr.k_in_check[j] * n + lr.cols[ci]];
            }
            for j in 0..kr {
                lr.zc_check[ci * kr + j] = lr.z_check[j * n + lr.cols[ci]];
            }
        }
        for (di, &d) in lr.d_rows.iter().enumerate() {
            for j in 0..kr {
                lr.zd_check[di * kr + j] = lr.z_check[j * n + d];
            }
        }
        for j in 0..kr {
            let col = &lr.z_check[j * n..(j + 1) * n];
            lr.zmax[j] = (1..n).fold(0.0f64, |m, i| m.max(col[i].abs() / self.scale[i]));
        }
        lr.ready = true;
        lr.u_history = 0;
        if !lr.checked && !self.check_ports() {
            return false;
        }
        true
    }

    /// Once per graph, at the reference point in `x_iter` (loaded): the
    /// nonlinear elements must write F and Q only in the rows K (else the
    /// reduced form does not hold, and the general path is used); whether they
    /// read only the unknowns C decides if iterations may skip the others.
    fn check_ports(&mut self) -> bool {
        let n = self.n;
        let mut lr = self.low_rank.take().expect("prepared");
        let np = self.circuit.nonlinear_positions.len();
        let in_k = |i: usize, lr: &LowRank| lr.rows.binary_search(&i).is_ok();
        let writes_k_only = (1..n).all(|i| in_k(i, &lr) || (self.f_nl[i] == 0.0 && self.q_nl[i] == 0.0));
        // The snapshot holds F, Q and x (n each), then dF and dQ per position.
        lr.snap[..n].copy_from_slice(&self.f_nl);
        lr.snap[n..2 * n].copy_from_slice(&self.q_nl);
        lr.snap[2 * n..3 * n].copy_from_slice(&self.x_iter);
        for (idx, &p) in self.circuit.nonlinear_positions.iter().enumerate() {
            lr.snap[3 * n + idx] = self.df_nl[p as usize];
            lr.snap[3 * n + np + idx] = self.dq_nl[p as usize];
        }
        for i in 1..n {
            if lr.cols.binary_search(&i).is_err() {
                self.x_iter[i] = 1.001 * self.x_iter[i] + 1e-3 * self.scale[i];
            }
        }
        self.load_nonlinear(self.t_s());
        let (f0, q0, x0, d0) = (&lr.snap[..n], &lr.snap[n..2 * n], &lr.snap[2 * n..3 * n], &lr.snap[3 * n..]);
        let mut same = f0 == &self.f_nl[..] && q0 == &self.q_nl[..];
        for (idx, &p) in self.circuit.nonlinear_positions.iter().enumerate() {
            same &= d0[idx] == self.df_nl[p as usize] && d0[np + idx] == self.dq_nl[p as usize];
        }
        self.x_iter.copy_from_slice(x0);
        self.load_nonlinear(self.t_s());
        lr.ports_only = same && !self.full_iterates;
        lr.checked = true;
        self.low_rank = Some(lr);
        writes_k_only
    }

    /// The fast path's step: y = A0⁻¹·(b − h) (the one sparse solve), then
    /// either a warm start in port coordinates, u extrapolated from the last
    /// two steps (valid while A0 is unchanged; the port iterations are then
    /// not needed), or the port iterations from the predictor; then the
    /// delta-form steps of `refine_ports_with`.
    fn newton_fast(&mut self, lr: &mut LowRank, t_s: f64, alpha: f64) -> Result<(), Failure> {
        let (b, mut y) = (std::mem::take(&mut self.base_rhs), std::mem::take(&mut lr.y));
        self.solve_main_into(&b, &mut y);
        (self.base_rhs, lr.y) = (b, y);
        if lr.u_history >= 2 {
            for ((u, u1), u2) in lr.u.iter_mut().zip(&lr.u_prev).zip(&lr.u_prev2) {
                *u = 2.0 * u1 - u2;
            }
            if !lr.ports_only {
                y_minus_z_times::<false>(&mut self.x_iter, &lr.y, &lr.z_check, &lr.u, self.n, &self.inv_scale);
                self.x_iter[0] = 0.0;
            }
        } else {
            self.newton_reduced_with(lr, t_s, alpha)?;
        }
        let r = self.refine_ports_with(lr, t_s, alpha);
        if r.is_ok() {
            std::mem::swap(&mut lr.u_prev2, &mut lr.u_prev);
            lr.u_prev.copy_from_slice(&lr.u);
            lr.u_history += 1;
        }
        r
    }

    /// Newton in the port space: the fast path. A0 = G + αC + J0 is factored
    /// once (J0 the nonlinear Jacobian at a reference point) with Z = A0⁻¹·P_K.
    /// With v = A0⁻¹·R(x_p) at the predictor x_p, every x = x_p + Δ with
    /// A0·Δ = −R(x_p) − P_K·σ is Δ = −v − Z·σ, and R(x) = 0 becomes σ = G(x)
    /// on the k rows K, G(x) = g(x) − g(x_p) − J0·Δ with g = F_nl + α·Q_nl.
    /// The Newton step on σ from any x, by the Woodbury identity, is
    ///   σ⁺ = G(x) − M⁻¹·E·(Δ + v + Z·G(x)),  M = I + E·Z,  E = J_nl(x) − J0,
    /// and reads only the unknowns C of the nonlinear entries, so one sparse
    /// solve (y = A0⁻¹·(b − h), which gives v on C) serves the whole step.
    /// It stops at √rtol with u = P_K·(g̃(x_p) + σ) in `u` (x = y − Z'·u, built
    /// whole only for elements that read beyond C): that form loses digits to
    /// cancellation when J0 is large (near closure), and the delta-form steps
    /// of `refine_ports_with` that follow restore them.
    fn newton_reduced_with(&mut self, lr: &mut LowRank, t_s: f64, alpha: f64) -> Result<(), Failure> {
        let rtol = self.circuit.settings.newton_rtol;
        let max_it = self.circuit.settings.newton_max_iterations;
        let (n, k, nc) = (self.n, lr.rows.len(), lr.cols.len());
        // The port iterations only bring the ports close: the delta-form steps
        // of `refine_ports_with` converge to rtol, and Newton's quadratic rate takes a
        // port step of √rtol to about rtol in one of them.
        let loose = 1.0 / rtol.sqrt();
        self.x_iter.copy_from_slice(&self.x);
        // v = A0⁻¹·R(x_p) = x_p − y + Z·g̃(x_p), y = A0⁻¹·(b − h) (in `lr.y`),
        // g̃ = g − J0·x: v is needed on C only (the rounding this form adds is
        // removed by the delta-form steps that follow).
        self.load_nonlinear_on(t_s, &lr.check_rows);
        for (g, &r) in lr.gp.iter_mut().zip(&lr.rows) {
            *g = self.f_nl[r] + alpha * self.q_nl[r];
        }
        lr.gtp.copy_from_slice(&lr.gp);
        for (idx, &j0) in lr.j0.iter().enumerate() {
            lr.gtp[lr.pos_row[idx]] -= j0 * self.x[lr.cols[lr.pos_ci[idx]]];
        }
        for ci in 0..nc {
            let c = lr.cols[ci];
            let zrow = &lr.zc[ci * k..(ci + 1) * k];
            lr.v_c[ci] = self.x[c] - lr.y[c] + zrow.iter().zip(&lr.gtp).map(|(z, g)| z * g).sum::<f64>();
        }
        lr.d_c.iter_mut().for_each(|d| *d = 0.0);
        let mut worst = (0usize, 0.0f64);
        for it in 0..max_it {
            if it > 0 {
                self.load_nonlinear_on(t_s, &lr.check_rows);
            }
            let positions = &self.circuit.nonlinear_positions;
            for ((g, &r), gp) in lr.gt.iter_mut().zip(&lr.rows).zip(&lr.gp) {
                *g = self.f_nl[r] + alpha * self.q_nl[r] - gp;
            }
            for (idx, &j0) in lr.j0.iter().enumerate() {
                lr.gt[lr.pos_row[idx]] -= j0 * lr.d_c[lr.pos_ci[idx]];
            }
            for ci in 0..nc {
                let zrow = &lr.zc[ci * k..(ci + 1) * k];
                lr.a_c[ci] = lr.d_c[ci] + lr.v_c[ci] + zrow.iter().zip(&lr.gt).map(|(z, g)| z * g).sum::<f64>();
            }
            if !lr.solve_capacitance(positions, &self.df_nl, &self.dq_nl, alpha) {
                return Err(Failure::Singular);
            }
            for ((s, g), w) in lr.s.iter_mut().zip(&lr.gt).zip(&lr.w) {
                *s = g - w;
            }
            self.newton_iterations += 1;
            // The next iterate on C, and whether C has converged.
            let mut ok = true;
            worst = (0, 0.0);
            let mut finite = true;
            for ci in 0..nc {
                let c = lr.cols[ci];
                let zrow = &lr.zc[ci * k..(ci + 1) * k];
                let dn = -(lr.v_c[ci] + zrow.iter().zip(&lr.s).map(|(z, s)| z * s).sum::<f64>());
                let xn = self.x[c] + dn;
                let ratio = (dn - lr.d_c[ci]).abs() / (rtol * (xn.abs() + self.scale[c]));
                ok &= ratio <= loose;
                if !(ratio <= worst.1) {
                    worst = (c, ratio);
                }
                finite &= (xn * self.inv_scale[c]).abs() <= 1e12;
                lr.d_c[ci] = dn;
                self.x_iter[c] = xn;
            }
            if !finite {
                self.x.copy_from_slice(&self.x_iter);
                return Err(Failure::NotFinite);
            }
            // x = x_p − v − Z·σ = y − Z·(g̃(x_p) + σ) = y − Z'·u, u = P_K·(g̃(x_p) + σ).
            lr.u.iter_mut().for_each(|v| *v = 0.0);
            for ((&jc, g), s) in lr.k_in_check.iter().zip(&lr.gtp).zip(&lr.s) {
                lr.u[jc] = g + s;
            }
            if !lr.ports_only {
                y_minus_z_times::<false>(&mut self.x_iter, &lr.y, &lr.z_check, &lr.u, n, &self.inv_scale);
                self.x_iter[0] = 0.0;
            }
            if ok {
                return Ok(());
            }
        }
        self.x.copy_from_slice(&self.x_iter);
        Err(Failure::NotConverged { worst: worst.0, ratio: worst.1 })
    }

    /// Newton in delta form, x ← x − J⁻¹·R(x), from the port-space result,
    /// to the general path's tolerance. Every iterate is x = y − Z'·u with
    /// Z' = A0⁻¹·P_K' (K' = K and every other row a nonlinear element declares
    /// an entry in), so the rows outside K' hold up to rounding: A0·Z' = P_K'
    /// and only the rows K carry nonlinear terms. R is then computed on K'
    /// alone, and J⁻¹·r = Z'·(r_K' − P_K·M⁻¹·E·(Z'·r_K')_C) by Woodbury, so a
    /// step changes u only. The rows K' are where the rounding of y − Z'·u
    /// lands: its cancellation is largest in the unknowns the nonlinear rows
    /// drive (the glottal flow, the fold states), and K' holds every row they
    /// appear in. The iterate is built on the unknowns D that the rows K'
    /// read, and whole only when accepted. The result is left in `self.x`.
    fn refine_ports_with(&mut self, lr: &mut LowRank, t_s: f64, alpha: f64) -> Result<(), Failure> {
        let rtol = self.circuit.settings.newton_rtol;
        let max_it = self.circuit.settings.newton_max_iterations;
        let (n, kr) = (self.n, lr.check_rows.len());
        let mut worst = (0usize, f64::INFINITY);
        let mut whole = !lr.ports_only;
        for it in 0..max_it {
            if !whole {
                for (di, &d) in lr.d_rows.iter().enumerate() {
                    let zrow = &lr.zd_check[di * kr..(di + 1) * kr];
                    self.x_iter[d] = lr.y[d] - zrow.iter().zip(&lr.u).map(|(z, u)| z * u).sum::<f64>();
                }
            }
            self.load_nonlinear_on(t_s, &lr.check_rows);
            for (j, &r) in lr.check_rows.iter().enumerate() {
                let (a, b) = (self.csr_ptr[r - 1] as usize, self.csr_ptr[r] as usize);
                let mut acc = self.f_nl[r] + alpha * self.q_nl[r] - self.base_rhs[r];
                for (&c, &v) in self.csr_col[a..b].iter().zip(&self.csr_val[a..b]) {
                    acc += v * self.x_iter[c as usize];
                }
                lr.r_check[j] = acc;
            }
            for ci in 0..lr.cols.len() {
                let zrow = &lr.zc_check[ci * kr..(ci + 1) * kr];
                lr.a_c[ci] = zrow.iter().zip(&lr.r_check).map(|(z, r)| z * r).sum::<f64>();
            }
            if !lr.solve_capacitance(&self.circuit.nonlinear_positions, &self.df_nl, &self.dq_nl, alpha) {
                return Err(Failure::Singular);
            }
            // t = r_K' − P_K·w: the step is Δ = Z'·t, and x − Δ = y − Z'·(u + t).
            for (j, &jc) in lr.k_in_check.iter().enumerate() {
                lr.r_check[jc] -= lr.w[j];
            }
            for (u, t) in lr.u.iter_mut().zip(&lr.r_check) {
                *u += t;
            }
            self.newton_iterations += 1;
            // |Δ_i| ≤ Σ_j |Z'_ij|·|t_j| ≤ scale_i·Σ_j zmax_j·|t_j|, so the general
            // path's test |Δ_i| ≤ rtol·(|x_i| + scale_i) holds for every i when
            // Σ_j zmax_j·|t_j| ≤ rtol. Otherwise another step is cheaper than
            // checking row by row, which is done only on the last allowed step
            // (so a loose bound cannot fail a converged iterate) and for elements
            // that read the whole iterate.
            let bound: f64 = lr.zmax.iter().zip(&lr.r_check).map(|(z, t)| z * t.abs()).sum();
            // Accepted on the bound: x = y − Z'·u is built straight into x,
            // with the divergence test in the same pass.
            let accepted_whole = bound <= rtol;
            let ok = if accepted_whole {
                if !y_minus_z_times::<true>(&mut self.x, &lr.y, &lr.z_check, &lr.u, n, &self.inv_scale) {
                    return Err(Failure::NotFinite);
                }
                self.x[0] = 0.0;
                true
            } else if it + 1 < max_it && lr.ports_only {
                false
            } else {
                let mut ok = true;
                worst = (0, 0.0);
                for i in 1..n {
                    let (mut xi, mut di) = (lr.y[i], 0.0);
                    for j in 0..kr {
                        let z = lr.z_check[j * n + i];
                        xi -= z * lr.u[j];
                        di += z * lr.r_check[j];
                    }
                    self.x_iter[i] = xi;
                    let ratio = di.abs() / (rtol * (xi.abs() + self.scale[i]));
                    ok &= ratio <= 1.0;
                    if !(ratio <= worst.1) {
                        worst = (i, ratio);
                    }
                }
                whole = true;
                ok
            };
            self.x_iter[0] = 0.0;
            if ok {
                if !accepted_whole {
                    self.x.copy_from_slice(&self.x_iter);
                    if !self.finite_and_bounded() {
                        return Err(Failure::NotFinite);
                    }
                }
                // Q_nl at the accepted point x − Δ to first order, from the
                // last load at x: Q(x − Δ) = Q(x) − dQ/dx·Δ + O(Δ²), and
                // |Δ| ≤ rtol·(|x| + scale), so the remainder is below rounding.
                // Q_nl lives on K and reads C, where Δ = Z'_C·t.
                for ci in 0..lr.cols.len() {
                    let zrow = &lr.zc_check[ci * kr..(ci + 1) * kr];
                    lr.a_c[ci] = zrow.iter().zip(&lr.r_check).map(|(z, t)| z * t).sum::<f64>();
                }
                for (idx, &p) in self.circuit.nonlinear_positions.iter().enumerate() {
                    self.q_nl[lr.rows[lr.pos_row[idx]]] -= self.dq_nl[p as usize] * lr.a_c[lr.pos_ci[idx]];
                }
                self.q_at_accepted = true;
                return Ok(());
            }
            // Not converged: the next iterate is built on D (or whole, above).
        }
        self.x.copy_from_slice(&self.x_iter);
        Err(Failure::NotConverged { worst: worst.0, ratio: worst.1 })
    }

    /// One pass: NaN fails the comparison, so it is caught with divergence.
    fn finite_and_bounded(&self) -> bool {
        bounded(&self.x, &self.inv_scale)
    }

    fn check_finite(&self, t_s: f64) -> Result<(), SimError> {
        if self.finite_and_bounded() {
            return Ok(());
        }
        for (i, v) in self.x.iter().enumerate().skip(1) {
            if !v.is_finite() {
                let (node, unknown) = self.circuit.describe(i);
                return Err(SimError::NonFinite { t_s, node, unknown, value: *v });
            }
            if v.abs() > 1e12 * self.circuit.scale(i) {
                let (node, unknown) = self.circuit.describe(i);
                return Err(SimError::Diverged { t_s, node, unknown, value: *v });
            }
        }
        Ok(())
    }

    /// Loads every nonlinear element at `x_iter` into the F, Q and Jacobian buffers.
    fn load_nonlinear(&mut self, t_s: f64) {
        self.f_nl.iter_mut().for_each(|v| *v = 0.0);
        self.q_nl.iter_mut().for_each(|v| *v = 0.0);
        self.load_elements(t_s);
    }

    /// As `load_nonlinear`, clearing F and Q only on `rows`: the fast path's
    /// rows K', where its elements were checked to write (`check_ports`) and
    /// the only rows it reads. The general path loads whole.
    fn load_nonlinear_on(&mut self, t_s: f64, rows: &[usize]) {
        for &r in rows {
            self.f_nl[r] = 0.0;
            self.q_nl[r] = 0.0;
        }
        self.load_elements(t_s);
    }

    fn load_elements(&mut self, t_s: f64) {
        for &p in &self.circuit.nonlinear_positions {
            self.df_nl[p as usize] = 0.0;
            self.dq_nl[p as usize] = 0.0;
        }
        for &e in &self.circuit.nonlinear_elements {
            let mut ctx = Load {
                x: &self.x_iter,
                t_s,
                pos: &self.circuit.pos,
                f: &mut self.f_nl,
                q: &mut self.q_nl,
                df: &mut self.df_nl,
                dq: &mut self.dq_nl,
            };
            self.circuit.elements[e].load(&mut ctx);
        }
        self.f_nl[0] = 0.0;
        self.q_nl[0] = 0.0;
    }

    /// Newton from `self.x`: on the fast path in the port space, then in delta
    /// form by `refine_ports_with`; else in delta form, refactoring J at every
    /// iteration. The result is left in `self.x`.
    /// Failures carry no strings, so a failed fast attempt that falls back
    /// allocates nothing.
    fn newton(&mut self, t_s: f64, alpha: f64, fast: bool) -> Result<(), Failure> {
        if fast {
            let mut lr = self.low_rank.take().expect("fast path prepared");
            let r = self.newton_fast(&mut lr, t_s, alpha);
            self.low_rank = Some(lr);
            return r;
        }
        self.x_iter.copy_from_slice(&self.x);
        let rtol = self.circuit.settings.newton_rtol;
        let max_it = self.circuit.settings.newton_max_iterations;
        let mut worst = (0usize, 0.0f64);
        for _ in 0..max_it {
            self.load_nonlinear(t_s);
            self.compute_residual(alpha);
            self.jac[..self.nnz].copy_from_slice(&self.jac_lin[..self.nnz]);
            for &p in &self.circuit.nonlinear_positions {
                let p = p as usize;
                self.jac[p] += self.df_nl[p] + alpha * self.dq_nl[p];
            }
            if self.factor(t_s, true).is_err() {
                return Err(Failure::Singular);
            }
            Self::solve(&self.symbolic, &self.numeric_general, &mut self.solve_mem, &mut self.residual);
            self.newton_iterations += 1;
            let mut ok = true;
            for ((x, &xi), (&d, &sc)) in self.x.iter_mut().zip(&self.x_iter).zip(self.residual.iter().zip(&self.scale)).skip(1) {
                let xn = xi - d;
                ok &= d.abs() <= rtol * (xn.abs() + sc);
                *x = xn;
            }
            self.x[0] = 0.0;
            if !self.finite_and_bounded() {
                return Err(Failure::NotFinite);
            }
            self.x_iter.copy_from_slice(&self.x);
            if ok {
                return Ok(());
            }
        }
        // The unknown that moved most, relative to its tolerance, in the last iteration.
        for i in 1..self.n {
            let r = self.residual[i].abs() / (rtol * (self.x[i].abs() + self.scale[i]));
            if !(r <= worst.1) {
                worst = (i, r);
            }
        }
        Err(Failure::NotConverged { worst: worst.0, ratio: worst.1 })
    }

    /// The error a user sees for a failure of the last Newton attempt.
    fn describe_failure(&self, f: Failure, t_s: f64) -> SimError {
        match f {
            Failure::Singular => SimError::Singular { t_s, detail: "the Newton matrix is singular".into() },
            Failure::NotFinite => self.check_finite(t_s).err().unwrap_or(SimError::Unsupported("non-finite state".into())),
            Failure::NotConverged { worst, ratio } => {
                let (node, unknown) = self.circuit.describe(worst);
                let rtol = self.circuit.settings.newton_rtol;
                SimError::NewtonFailed {
                    t_s,
                    iterations: self.circuit.settings.newton_max_iterations,
                    node,
                    unknown,
                    value: self.x[worst],
                    change: ratio * rtol * (self.x[worst].abs() + self.circuit.scale(worst)),
                }
            }
        }
    }

    /// Advances one time step.
    pub fn step(&mut self) -> Result<(), SimError> {
        let t_s = self.step_index as f64 * self.dt;
        let alpha = self.alpha_and_history();
        // b − h: the sources add into −h (which the trapezoidal rule's
        // history pass at the end of the last step already wrote).
        if !(self.rhs_is_minus_h && self.circuit.settings.integrator == Integrator::Trapezoidal) {
            for (r, h) in self.base_rhs.iter_mut().zip(&self.hist) {
                *r = -h;
            }
        }
        self.rhs_is_minus_h = false;
        {
            let mut ex = Excite { t_s, dt_s: self.dt, b: &mut self.base_rhs };
            for e in &self.circuit.elements {
                e.excite(&mut ex);
            }
        }
        self.base_rhs[0] = 0.0;

        if self.circuit.is_linear() {
            if alpha != self.factored_alpha {
                for k in 0..self.nnz {
                    self.jac[k] = self.circuit.g[k] + alpha * self.circuit.c[k];
                }
                self.factor(t_s, false)?;
                self.compile_kernel();
                self.factored_alpha = alpha;
            }
            let (b, mut x) = (std::mem::take(&mut self.base_rhs), std::mem::take(&mut self.x));
            self.solve_main_into(&b, &mut x);
            (self.base_rhs, self.x) = (b, x);
            self.newton_iterations += 1;
            self.check_finite(t_s)?;
        } else {
            self.set_linear_jacobian(alpha);
            self.q_at_accepted = false;
            let fast = self.circuit.settings.fast_path && self.low_rank.is_some();
            let mut use_fast = fast;
            if fast && !(self.low_rank.as_ref().unwrap().ready && self.low_rank.as_ref().unwrap().alpha == alpha) {
                self.x_iter.copy_from_slice(&self.x);
                self.load_nonlinear(t_s);
                use_fast = self.prepare_low_rank(alpha);
                if !use_fast {
                    // A0 is singular at this point: keep to the general path.
                    self.low_rank = None;
                }
            }
            // Linear predictor x ≈ 2x_{n−1} − x_{n−2} as Newton's start: on smooth
            // parts of the solution it is O(dt²) accurate and saves an iteration;
            // the converged point does not depend on the start. `x_prev2` then
            // holds x_{n−1}, the restart point of a failed attempt.
            // A warm start (`newton_fast`) reads no predictor and rebuilds x
            // whole, so x_{n−1} only moves to `x_prev2`.
            let warm = use_fast && self.low_rank.as_ref().is_some_and(|lr| lr.u_history >= 2);
            if warm {
                std::mem::swap(&mut self.x, &mut self.x_prev2);
            } else {
                let extrapolate = self.step_index >= 2;
                for (x, x2) in self.x.iter_mut().zip(self.x_prev2.iter_mut()) {
                    let last = *x;
                    if extrapolate {
                        *x = 2.0 * last - *x2;
                    }
                    *x2 = last;
                }
            }
            if self.newton(t_s, alpha, use_fast).is_err() {
                // The reference point of the low-rank update is too far from this
                // state (the k×k system lost its conditioning, or Newton stalled):
                // refresh A0 here and retry, then fall back to refactoring.
                self.x.copy_from_slice(&self.x_prev2);
                let mut done = false;
                if use_fast {
                    self.low_rank_refreshes += 1;
                    self.x_iter.copy_from_slice(&self.x);
                    self.load_nonlinear(t_s);
                    if self.prepare_low_rank(alpha) {
                        done = self.newton(t_s, alpha, true).is_ok();
                    }
                    if !done {
                        self.x.copy_from_slice(&self.x_prev2);
                    }
                }
                if !done {
                    if let Err(f) = self.newton(t_s, alpha, false) {
                        return Err(self.describe_failure(f, t_s));
                    }
                }
            }
            // Storage terms at the accepted point, for the history (the fast
            // path has them to first order in the last step, exact to rounding).
            if !self.q_at_accepted {
                self.x_iter.copy_from_slice(&self.x);
                self.load_nonlinear(t_s);
            }
        }

        // Slices held in locals: a store through `self` would otherwise make
        // the compiler reload every pointer of `self` per entry.
        let (x, cd, h, rhs) = (&self.x[..], &self.c_diag[..], &mut self.hist[..], &mut self.base_rhs[..]);
        if self.circuit.settings.integrator == Integrator::Trapezoidal {
            // With Q_n = C·x + Q_nl(x) and Q̇_n = α·Q_n + h_n, the next step's
            // h_{n+1} = −(α·Q_n + Q̇_n) = −(2α·Q_n + h_n): one pass, no Q or Q̇
            // kept, and −h_{n+1} is the next right-hand side before its sources.
            let a2 = 2.0 * alpha;
            let q_nl = if self.circuit.is_linear() { None } else { Some(&self.q_nl[..]) };
            trapezoidal_history(h, rhs, x, cd, q_nl, a2);
            for &(r, c, v) in &self.c_off {
                h[r as usize] -= a2 * (v * x[c as usize]);
                rhs[r as usize] = -h[r as usize];
            }
            self.rhs_is_minus_h = true;
        } else {
            // Q_n = C·x + Q_nl(x), from which the next step builds its h.
            std::mem::swap(&mut self.q_prev2, &mut self.q_prev);
            let q = &mut self.q_prev[..];
            if self.circuit.is_linear() {
                for ((q, x), c) in q.iter_mut().zip(x).zip(cd) {
                    *q = c * x;
                }
            } else {
                for (((q, x), c), qn) in q.iter_mut().zip(x).zip(cd).zip(&self.q_nl) {
                    *q = qn + c * x;
                }
            }
            for &(r, c, v) in &self.c_off {
                q[r as usize] += v * x[c as usize];
            }
        }
        let view = View { x: &self.x, t_s };
        for e in &mut self.circuit.elements {
            e.accept(&view);
        }
        // Probes.
        for (k, p) in self.circuit.probes.iter().enumerate() {
            self.probe_vals[k] = match p.info.kind {
                OutputKind::Instant => self.circuit.elements[p.element].output(p.output, &view),
                OutputKind::Derivative { of, scale } => {
                    let v = self.circuit.elements[p.element].output(of, &view);
                    let d = scale * (v - self.probe_base_prev[k]) / self.dt;
                    self.probe_base_prev[k] = v;
                    d
                }
            };
        }
        self.step_index += 1;
        Ok(())
    }
}

/// Why a Newton attempt failed (no strings: cheap on the fallback path).
#[derive(Clone, Copy, Debug)]
enum Failure {
    Singular,
    NotFinite,
    NotConverged { worst: usize, ratio: f64 },
}

/// The precomputed part of the reduced (port-space) fast path.
struct LowRank {
    /// Unknowns whose rows hold nonlinear entries (the set K).
    rows: Vec<usize>,
    /// Unknowns the nonlinear entries' columns name (the set C): the ports.
    cols: Vec<usize>,
    /// For each nonlinear value position: its row's index in `rows`, its column's in `cols`.
    pos_row: Vec<usize>,
    pos_ci: Vec<usize>,
    /// Nonlinear Jacobian values at the reference point, per nonlinear position (J0).
    j0: Vec<f64>,
    /// The rows C of Z = A0⁻¹·P_K (the columns K of Z' below), row-major
    /// |C| × k, for the port iterations.
    zc: Vec<f64>,
    /// The rows K' ⊇ K where the closing step computes the residual, each
    /// row of K's index in them, Z' = A0⁻¹·P_K' (n × k'), its rows C
    /// (|C| × k') and the residual on K'.
    check_rows: Vec<usize>,
    k_in_check: Vec<usize>,
    z_check: Vec<f64>,
    zc_check: Vec<f64>,
    r_check: Vec<f64>,
    /// The unknowns D the rows K' read, and the rows D of Z' (|D| × k').
    d_rows: Vec<usize>,
    zd_check: Vec<f64>,
    /// max_i |Z'_ij| / scale_i per column j of Z', for the convergence bound.
    zmax: Vec<f64>,
    /// The iterate's coordinates: x = y − Z'·u; those of the last two
    /// accepted steps, and how many steps since A0 was factored.
    u: Vec<f64>,
    u_prev: Vec<f64>,
    u_prev2: Vec<f64>,
    u_history: usize,
    /// y = A0⁻¹·(b − h), and v = A0⁻¹·R(x_p) on C (x_p, the predictor, is
    /// `Transient::x` until the step ends).
    y: Vec<f64>,
    v_c: Vec<f64>,
    /// g(x_p) and g̃(x_p) on K; G(x) on K; the port-space unknown σ.
    gp: Vec<f64>,
    gtp: Vec<f64>,
    gt: Vec<f64>,
    s: Vec<f64>,
    /// Δ + v + Z·G on C (or any vector on C whose image E·a is wanted), and
    /// Δ = x − x_p on C.
    a_c: Vec<f64>,
    d_c: Vec<f64>,
    m: Vec<f64>,
    w: Vec<f64>,
    alpha: f64,
    ready: bool,
    /// Whether the nonlinear elements were checked to read only C and write
    /// only K (then iterations touch C alone; else every unknown, every time).
    checked: bool,
    ports_only: bool,
    snap: Vec<f64>,
}

impl LowRank {
    /// Largest k for which the dense k×k solve beats a refactorization.
    const MAX_RANK: usize = 64;

    /// Builds M = I + E·Z and w = E·a (E = J_nl − J0 on the nonlinear
    /// positions, a on C in `a_c`) and solves M·s = w into `w`; false when M
    /// is singular.
    fn solve_capacitance(&mut self, positions: &[u32], df: &[f64], dq: &[f64], alpha: f64) -> bool {
        // A constant k lets the compiler unroll the small loops (same arithmetic).
        match self.rows.len() {
            1 => self.solve_capacitance_k(positions, df, dq, alpha, 1),
            2 => self.solve_capacitance_k(positions, df, dq, alpha, 2),
            3 => self.solve_capacitance_k(positions, df, dq, alpha, 3),
            4 => self.solve_capacitance_k(positions, df, dq, alpha, 4),
            k => self.solve_capacitance_k(positions, df, dq, alpha, k),
        }
    }

    #[inline(always)]
    fn solve_capacitance_k(&mut self, positions: &[u32], df: &[f64], dq: &[f64], alpha: f64, k: usize) -> bool {
        // Locals, so the stores below need not reload `self`'s pointers.
        let (m, w, a_c, zc) = (&mut self.m[..k * k], &mut self.w[..k], &self.a_c[..], &self.zc[..]);
        m.iter_mut().for_each(|v| *v = 0.0);
        for i in 0..k {
            m[i * k + i] = 1.0;
        }
        w.iter_mut().for_each(|v| *v = 0.0);
        for (((&p, &j0), &i), &ci) in positions.iter().zip(&self.j0).zip(&self.pos_row).zip(&self.pos_ci) {
            let p = p as usize;
            let e = df[p] + alpha * dq[p] - j0;
            if e == 0.0 {
                continue;
            }
            w[i] += e * a_c[ci];
            for (mij, z) in m[i * k..(i + 1) * k].iter_mut().zip(&zc[ci * k..(ci + 1) * k]) {
                *mij += e * z;
            }
        }
        dense_solve(m, w, k)
    }

    fn new(c: &Circuit, n: usize) -> Option<LowRank> {
        if c.nonlinear_positions.is_empty() {
            return None;
        }
        let rc = |p: &u32| c.value_rc[*p as usize];
        let mut rows: Vec<usize> = c.nonlinear_positions.iter().map(|p| rc(p).0 as usize).collect();
        rows.sort_unstable();
        rows.dedup();
        let mut cols: Vec<usize> = c.nonlinear_positions.iter().map(|p| rc(p).1 as usize).collect();
        cols.sort_unstable();
        cols.dedup();
        let mut check_rows: Vec<usize> = rows.iter().chain(&c.nonlinear_element_rows).copied().collect();
        check_rows.sort_unstable();
        check_rows.dedup();
        let (k, nc, kr) = (rows.len(), cols.len(), check_rows.len());
        if kr > Self::MAX_RANK {
            return None;
        }
        let k_in_check = rows.iter().map(|r| check_rows.binary_search(r).unwrap()).collect();
        let mut d_rows: Vec<usize> = c.value_rc.iter().filter(|(r, _)| check_rows.binary_search(&(*r as usize)).is_ok()).map(|&(_, col)| col as usize).chain(cols.iter().copied()).collect();
        d_rows.sort_unstable();
        d_rows.dedup();
        let nd = d_rows.len();
        let pos_row = c.nonlinear_positions.iter().map(|p| rows.binary_search(&(rc(p).0 as usize)).unwrap()).collect();
        let pos_ci = c.nonlinear_positions.iter().map(|p| cols.binary_search(&(rc(p).1 as usize)).unwrap()).collect();
        Some(LowRank {
            rows,
            cols,
            pos_row,
            pos_ci,
            j0: vec![0.0; c.nonlinear_positions.len()],
            zc: vec![0.0; nc * k],
            check_rows,
            k_in_check,
            z_check: vec![0.0; n * kr],
            zc_check: vec![0.0; nc * kr],
            r_check: vec![0.0; kr],
            d_rows,
            zd_check: vec![0.0; nd * kr],
            zmax: vec![0.0; kr],
            u: vec![0.0; kr],
            u_prev: vec![0.0; kr],
            u_prev2: vec![0.0; kr],
            u_history: 0,
            y: vec![0.0; n],
            v_c: vec![0.0; nc],
            gp: vec![0.0; k],
            gtp: vec![0.0; k],
            gt: vec![0.0; k],
            s: vec![0.0; k],
            a_c: vec![0.0; nc],
            d_c: vec![0.0; nc],
            m: vec![0.0; k * k],
            w: vec![0.0; k],
            alpha: f64::NAN,
            ready: false,
            checked: false,
            ports_only: false,
            snap: vec![0.0; 3 * n + 2 * c.nonlinear_positions.len()],
        })
    }
}

/// Whether every |x_i·inv_scale_i| ≤ 1e12 (NaN fails). AVX2 runs the same
/// operations four lanes wide.
fn bounded(x: &[f64], inv_scale: &[f64]) -> bool {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU supports AVX2, checked just above.
        return unsafe { bounded_avx2(x, inv_scale) };
    }
    bounded_body(x, inv_scale)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn bounded_avx2(x: &[f64], inv_scale: &[f64]) -> bool {
    bounded_body(x, inv_scale)
}

#[inline(always)]
fn bounded_body(x: &[f64], inv_scale: &[f64]) -> bool {
    let mut ok = true;
    for (v, s) in x.iter().zip(inv_scale) {
        ok &= (v * s).abs() <= 1e12;
    }
    ok
}

/// The trapezoidal history pass on the diagonal storage: h ← −(2α·(Q_nl +
/// c·x) + h) and rhs = −h, per unknown (`q_nl` None for a linear graph).
/// AVX2 runs the same operations four lanes wide: identical to the bit.
fn trapezoidal_history(h: &mut [f64], rhs: &mut [f64], x: &[f64], cd: &[f64], q_nl: Option<&[f64]>, a2: f64) {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU supports AVX2, checked just above.
        return unsafe { trapezoidal_history_avx2(h, rhs, x, cd, q_nl, a2) };
    }
    trapezoidal_history_body(h, rhs, x, cd, q_nl, a2)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn trapezoidal_history_avx2(h: &mut [f64], rhs: &mut [f64], x: &[f64], cd: &[f64], q_nl: Option<&[f64]>, a2: f64) {
    trapezoidal_history_body(h, rhs, x, cd, q_nl, a2)
}

#[inline(always)]
fn trapezoidal_history_body(h: &mut [f64], rhs: &mut [f64], x: &[f64], cd: &[f64], q_nl: Option<&[f64]>, a2: f64) {
    match q_nl {
        None => {
            for (((h, r), x), c) in h.iter_mut().zip(rhs.iter_mut()).zip(x).zip(cd) {
                *h = -(a2 * (c * x) + *h);
                *r = -*h;
            }
        }
        Some(q_nl) => {
            for ((((h, r), x), c), qn) in h.iter_mut().zip(rhs.iter_mut()).zip(x).zip(cd).zip(q_nl) {
                *h = -(a2 * (qn + c * x) + *h);
                *r = -*h;
            }
        }
    }
}

/// x = y − Z·s over all n unknowns (Z column-major n × k); with `CHECK`,
/// also the divergence test of `finite_and_bounded` on the result (`inv_scale`
/// unread otherwise), true when it passes. With AVX2 the same operations run
/// four lanes wide: the result is identical to the bit.
fn y_minus_z_times<const CHECK: bool>(x: &mut [f64], y: &[f64], z: &[f64], s: &[f64], n: usize, inv_scale: &[f64]) -> bool {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU supports AVX2, checked just above.
        return unsafe { y_minus_z_times_avx2::<CHECK>(x, y, z, s, n, inv_scale) };
    }
    y_minus_z_times_body::<CHECK>(x, y, z, s, n, inv_scale)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn y_minus_z_times_avx2<const CHECK: bool>(x: &mut [f64], y: &[f64], z: &[f64], s: &[f64], n: usize, inv_scale: &[f64]) -> bool {
    y_minus_z_times_body::<CHECK>(x, y, z, s, n, inv_scale)
}

/// Blocks of eight unknowns, each kept in registers across all k columns.
#[inline(always)]
fn y_minus_z_times_body<const CHECK: bool>(x: &mut [f64], y: &[f64], z: &[f64], s: &[f64], n: usize, inv_scale: &[f64]) -> bool {
    let (x, y) = (&mut x[..n], &y[..n]);
    let inv_scale = if CHECK { &inv_scale[..n] } else { inv_scale };
    let blocks = n / 8;
    let mut ok = true;
    for b in 0..blocks {
        let i = 8 * b;
        let mut acc = [0.0f64; 8];
        acc.copy_from_slice(&y[i..i + 8]);
        for (j, &sj) in s.iter().enumerate() {
            let zj = &z[j * n + i..j * n + i + 8];
            for l in 0..8 {
                acc[l] -= zj[l] * sj;
            }
        }
        x[i..i + 8].copy_from_slice(&acc);
        if CHECK {
            for l in 0..8 {
                ok &= (acc[l] * inv_scale[i + l]).abs() <= 1e12;
            }
        }
    }
    for i in 8 * blocks..n {
        let mut v = y[i];
        for (j, &sj) in s.iter().enumerate() {
            v -= z[j * n + i] * sj;
        }
        x[i] = v;
        if CHECK {
            ok &= (v * inv_scale[i]).abs() <= 1e12;
        }
    }
    ok
}

/// Solves the dense k×k system `m·s = w` (row-major m) in place by Gaussian
/// elimination with partial pivoting; false when a pivot vanishes.
#[inline(always)]
fn dense_solve(m: &mut [f64], w: &mut [f64], k: usize) -> bool {
    let scale = m.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    for col in 0..k {
        let mut best = col;
        for r in col + 1..k {
            if m[r * k + col].abs() > m[best * k + col].abs() {
                best = r;
            }
        }
        if !(m[best * k + col].abs() > 1e-14 * scale) {
            return false;
        }
        if best != col {
            for j in 0..k {
                m.swap(col * k + j, best * k + j);
            }
            w.swap(col, best);
        }
        let d = m[col * k + col];
        for r in col + 1..k {
            let f = m[r * k + col] / d;
            if f != 0.0 {
                for j in col..k {
                    m[r * k + j] -= f * m[col * k + j];
                }
                w[r] -= f * w[col];
            }
        }
    }
    for col in (0..k).rev() {
        let mut v = w[col];
        for j in col + 1..k {
            v -= m[col * k + j] * w[j];
        }
        w[col] = v / m[col * k + col];
    }
    true
}

