//! Transient analysis: the implicit time step.
//!
//! The system `F(x) + dQ(x)/dt = b(t)` is discretized by the integrator the
//! graph selects. Every method writes the derivative at step n as
//! `dQ/dt ≈ α·Q_n + h_n`, with `h_n` built from past values only:
//! - trapezoidal: α = 2/dt, h = −(α·Q_{n−1} + Q̇_{n−1});
//! - backward Euler: α = 1/dt, h = −α·Q_{n−1};
//! - BDF2: α = 3/(2dt), h = −(4·Q_{n−1} − Q_{n−2})/(2dt) (backward Euler first).
//!
//! Each step then solves `F(x) + α·Q(x) = b − h` by Newton. The linear part
//! `G + α·C` is constant, so a linear graph is factored once and each step is one
//! sparse solve; nonlinear graphs refactor numerically (the symbolic LU is
//! computed once per graph) at every Newton iteration. The step starts from a
//! zero history: x = 0 at t = −dt, which is the zero initial state.

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::sparse::linalg::lu as splu;
use faer::sparse::{SparseColMatRef, SymbolicSparseColMatRef};
use faer::{Conj, MatMut, Par};

use crate::circuit::Circuit;
use crate::element::{Excite, Load, OutputKind, View};
use crate::error::SimError;
use crate::graph::Integrator;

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
    qdot_prev: Vec<f64>,
    hist: Vec<f64>,
    b: Vec<f64>,
    base_rhs: Vec<f64>,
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
    probe_vals: Vec<f64>,
    probe_base_prev: Vec<f64>,
    /// Newton iterations summed over all steps.
    pub newton_iterations: u64,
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
            .map_err(|e| SimError::Singular { t_s: 0.0, node: "-".into(), unknown: "-".into(), detail: format!("{e:?}") })?;
        let factor_mem = MemBuffer::new(symbolic.factorize_numeric_lu_scratch::<f64>(Par::Seq, Default::default()));
        let solve_mem = MemBuffer::new(symbolic.solve_in_place_scratch::<f64>(1, Par::Seq));
        let dt = 1.0 / circuit.settings.sample_rate_hz;
        let n_probes = circuit.probes.len();
        Ok(Transient {
            dt,
            step_index: 0,
            n,
            nnz,
            x: vec![0.0; n],
            x_iter: vec![0.0; n],
            q_prev: vec![0.0; n],
            q_prev2: vec![0.0; n],
            qdot_prev: vec![0.0; n],
            hist: vec![0.0; n],
            b: vec![0.0; n],
            base_rhs: vec![0.0; n],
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
            probe_vals: vec![0.0; n_probes],
            probe_base_prev: vec![0.0; n_probes],
            newton_iterations: 0,
            circuit,
        })
    }

    /// Back to the zero initial state.
    pub fn reset(&mut self) {
        self.step_index = 0;
        for v in [&mut self.x, &mut self.q_prev, &mut self.q_prev2, &mut self.qdot_prev] {
            v.iter_mut().for_each(|z| *z = 0.0);
        }
        self.probe_base_prev.iter_mut().for_each(|z| *z = 0.0);
        for e in &mut self.circuit.elements {
            e.reset();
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
    pub fn stored_energy(&self) -> f64 {
        let view = View { x: &self.x, t_s: self.t_s() };
        self.circuit.elements.iter().map(|e| e.stored_energy(&view)).sum()
    }

    fn alpha_and_history(&mut self) -> f64 {
        let dt = self.dt;
        let method = self.circuit.settings.integrator;
        let first = self.step_index == 0;
        match method {
            Integrator::Trapezoidal => {
                let a = 2.0 / dt;
                for i in 0..self.n {
                    self.hist[i] = -(a * self.q_prev[i] + self.qdot_prev[i]);
                }
                a
            }
            Integrator::BackwardEuler => {
                let a = 1.0 / dt;
                for i in 0..self.n {
                    self.hist[i] = -a * self.q_prev[i];
                }
                a
            }
            Integrator::Bdf2 if first => {
                let a = 1.0 / dt;
                for i in 0..self.n {
                    self.hist[i] = -a * self.q_prev[i];
                }
                a
            }
            Integrator::Bdf2 => {
                let a = 1.5 / dt;
                for i in 0..self.n {
                    self.hist[i] = -(4.0 * self.q_prev[i] - self.q_prev2[i]) / (2.0 * dt);
                }
                a
            }
        }
    }

    fn factor(&mut self, t_s: f64) -> Result<(), SimError> {
        let m = self.n - 1;
        let sym = SymbolicSparseColMatRef::new_checked(m, m, &self.circuit.col_ptr, None, &self.circuit.row_idx);
        let a = SparseColMatRef::new(sym, &self.jac[..self.nnz]);
        self.symbolic
            .factorize_numeric_lu(&mut self.numeric, a, Par::Seq, MemStack::new(&mut self.factor_mem), Default::default())
            .map(|_| ())
            .map_err(|e| SimError::Singular { t_s, node: "-".into(), unknown: "-".into(), detail: format!("{e:?}") })
    }

    fn solve_into_x(&mut self) {
        let m = self.n - 1;
        let lu = splu::LuRef::new_unchecked(&self.symbolic, &self.numeric);
        lu.solve_in_place_with_conj(Conj::No, MatMut::from_column_major_slice_mut(&mut self.x[1..], m, 1), Par::Seq, MemStack::new(&mut self.solve_mem));
        self.x[0] = 0.0;
    }

    fn check_finite(&self, t_s: f64) -> Result<(), SimError> {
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

    /// Advances one time step.
    pub fn step(&mut self) -> Result<(), SimError> {
        let t_s = self.step_index as f64 * self.dt;
        self.b.iter_mut().for_each(|v| *v = 0.0);
        {
            let mut ex = Excite { t_s, dt_s: self.dt, b: &mut self.b };
            for e in &self.circuit.elements {
                e.excite(&mut ex);
            }
        }
        let alpha = self.alpha_and_history();
        for i in 0..self.n {
            self.base_rhs[i] = self.b[i] - self.hist[i];
        }
        self.base_rhs[0] = 0.0;

        if self.circuit.is_linear() {
            if alpha != self.factored_alpha {
                for k in 0..self.nnz {
                    self.jac[k] = self.circuit.g[k] + alpha * self.circuit.c[k];
                }
                self.factor(t_s)?;
                self.factored_alpha = alpha;
            }
            self.x.copy_from_slice(&self.base_rhs);
            self.solve_into_x();
            self.newton_iterations += 1;
            self.check_finite(t_s)?;
        } else {
            self.x_iter.copy_from_slice(&self.x);
            let rtol = self.circuit.settings.newton_rtol;
            let max_it = self.circuit.settings.newton_max_iterations;
            let mut converged = false;
            let mut worst = (0usize, 0.0f64);
            for _ in 0..max_it {
                self.load_nonlinear(t_s);
                for k in 0..self.nnz {
                    self.jac[k] = self.circuit.g[k] + alpha * self.circuit.c[k];
                }
                // rhs = b − h + J_nl·x_k − F_nl(x_k) − α·Q_nl(x_k)
                self.x.copy_from_slice(&self.base_rhs);
                for i in 1..self.n {
                    self.x[i] -= self.f_nl[i] + alpha * self.q_nl[i];
                }
                for &p in &self.circuit.nonlinear_positions {
                    let p = p as usize;
                    let j = self.df_nl[p] + alpha * self.dq_nl[p];
                    self.jac[p] += j;
                    let (r, c) = self.circuit.value_rc[p];
                    self.x[r as usize] += j * self.x_iter[c as usize];
                }
                self.factor(t_s)?;
                self.solve_into_x();
                self.newton_iterations += 1;
                self.check_finite(t_s)?;
                let mut ok = true;
                worst = (0, 0.0);
                for i in 1..self.n {
                    let d = (self.x[i] - self.x_iter[i]).abs();
                    let tol = rtol * (self.x[i].abs() + self.circuit.scale(i));
                    if d > tol {
                        ok = false;
                        if d / tol > worst.1 {
                            worst = (i, d / tol);
                        }
                    }
                }
                self.x_iter.copy_from_slice(&self.x);
                if ok {
                    converged = true;
                    break;
                }
            }
            if !converged {
                let (node, unknown) = self.circuit.describe(worst.0);
                return Err(SimError::NewtonFailed {
                    t_s,
                    iterations: max_it,
                    node,
                    unknown,
                    value: self.x[worst.0],
                    change: worst.1 * rtol * (self.x[worst.0].abs() + self.circuit.scale(worst.0)),
                });
            }
            // Storage terms at the accepted point, for the history.
            self.load_nonlinear(t_s);
        }

        // Q_n = C·x + Q_nl(x); Q̇_n = α·Q_n + h.
        std::mem::swap(&mut self.q_prev2, &mut self.q_prev);
        self.q_prev.iter_mut().for_each(|v| *v = 0.0);
        for col in 1..self.n {
            let xc = self.x[col];
            if xc == 0.0 {
                continue;
            }
            for k in self.circuit.col_ptr[col - 1]..self.circuit.col_ptr[col] {
                self.q_prev[self.circuit.row_idx[k] + 1] += self.circuit.c[k] * xc;
            }
        }
        if !self.circuit.is_linear() {
            for i in 1..self.n {
                self.q_prev[i] += self.q_nl[i];
            }
        }
        for i in 0..self.n {
            self.qdot_prev[i] = alpha * self.q_prev[i] + self.hist[i];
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
