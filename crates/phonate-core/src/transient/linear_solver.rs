//! The linear-solver backend: faer's sparse LU on the circuit's frozen pattern
//! (one symbolic analysis per graph, shared with AC) and the compiled kernel of
//! `kernel/`, used only while it reproduces faer's solve.

use std::marker::PhantomData;

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::sparse::linalg::lu as splu;
use faer::sparse::linalg::LuError;
use faer::sparse::{FaerError, SparseColMatRef, SymbolicSparseColMatRef};
use faer::traits::ComplexField;
use faer::{Conj, MatMut, Par};
use phonate_rng::Xoshiro256;

use crate::circuit::Circuit;
use crate::error::SimError;
use crate::kernel::{self, CompiledLu};

/// faer's sparse LU on one pattern (CSC, m × m): the symbolic analysis and
/// the work space of its numeric factorizations and solves, for scalar `T`
/// (f64 in transient, c64 in AC). Numeric factors are kept by the caller, so
/// several of them can share one analysis.
pub(crate) struct SparseLu<T> {
    symbolic: splu::SymbolicLu<usize>,
    factor_mem: MemBuffer,
    solve_mem: MemBuffer,
    scalar: PhantomData<T>,
}

impl<T: ComplexField> SparseLu<T> {
    /// The symbolic analysis of the pattern `col_ptr`, `row_idx` (m = col_ptr.len() − 1).
    pub(crate) fn new(col_ptr: &[usize], row_idx: &[usize]) -> Result<Self, FaerError> {
        let m = col_ptr.len() - 1;
        let sym = SymbolicSparseColMatRef::new_checked(m, m, col_ptr, None, row_idx);
        let symbolic = splu::factorize_symbolic_lu(sym, Default::default())?;
        let factor_mem = MemBuffer::new(symbolic.factorize_numeric_lu_scratch::<T>(Par::Seq, Default::default()));
        let solve_mem = MemBuffer::new(symbolic.solve_in_place_scratch::<T>(1, Par::Seq));
        Ok(SparseLu { symbolic, factor_mem, solve_mem, scalar: PhantomData })
    }

    /// Factors the matrix with values `vals` on the same pattern into `numeric`.
    pub(crate) fn factor(&mut self, numeric: &mut splu::NumericLu<usize, T>, col_ptr: &[usize], row_idx: &[usize], vals: &[T]) -> Result<(), LuError> {
        let m = col_ptr.len() - 1;
        let sym = SymbolicSparseColMatRef::new_checked(m, m, col_ptr, None, row_idx);
        let a = SparseColMatRef::new(sym, vals);
        self.symbolic.factorize_numeric_lu(numeric, a, Par::Seq, MemStack::new(&mut self.factor_mem), Default::default()).map(|_| ())
    }

    /// Solves in place with the factors in `numeric` (`v` holds the m unknowns).
    pub(crate) fn solve(&mut self, numeric: &splu::NumericLu<usize, T>, v: &mut [T]) {
        let m = v.len();
        let lu = splu::LuRef::new_unchecked(&self.symbolic, numeric);
        lu.solve_in_place_with_conj(Conj::No, MatMut::from_column_major_slice_mut(v, m, 1), Par::Seq, MemStack::new(&mut self.solve_mem));
    }
}

/// The transient's two factorizations on one analysis: the main one (A of a
/// linear graph, A0 of the fast path), solved by the compiled kernel when
/// it holds it, and the general path's J, solved by faer. Vectors carry
/// ground at index 0 (read as nothing, written as 0).
pub(crate) struct LinearSolver {
    lu: SparseLu<f64>,
    numeric: splu::NumericLu<usize, f64>,
    numeric_general: splu::NumericLu<usize, f64>,
    kernel_enabled: bool,
    /// The compiled kernel of the matrix in `numeric`, when enabled.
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
    /// Counts every change of the main factors (a factorization, a
    /// refactor, a compile), so a batch knows when a lane's copy is stale.
    generation: u64,
}

impl LinearSolver {
    pub(crate) fn new(circuit: &Circuit) -> Result<LinearSolver, SimError> {
        let n = circuit.unknowns.len();
        let m = n - 1;
        let lu = SparseLu::new(&circuit.col_ptr, &circuit.row_idx)
            .map_err(|e| SimError::Singular { t_s: 0.0, detail: format!("the sparsity pattern could not be factored ({e:?})") })?;
        let kernel_enabled = circuit.settings.compiled_kernel;
        Ok(LinearSolver {
            lu,
            numeric: splu::NumericLu::new(),
            numeric_general: splu::NumericLu::new(),
            kernel_enabled,
            compiled: None,
            compiled_valid: false,
            kernel_work: vec![0.0; n],
            level_order: if kernel_enabled { Self::level_order(circuit) } else { None },
            compiled_levels: false,
            faer_rows: vec![0; m],
            faer_cols: vec![0; m],
            check_a: vec![0.0; n],
            check_b: vec![0.0; n],
            generation: 0,
        })
    }

    /// The kernel's level order for this pattern, from the diagonals that G, C
    /// or a nonlinear element can make nonzero and the rows of nonlinear
    /// entries (matrix index = unknown − 1), which go last.
    fn level_order(circuit: &Circuit) -> Option<(Vec<usize>, Vec<usize>)> {
        let m = circuit.unknowns.len() - 1;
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
        kernel::level_order(m, &circuit.col_ptr, &circuit.row_idx, &diag_nonzero, &last)
    }

    /// Factors `jac` (the circuit's nnz values) into the main LU; the kernel
    /// no longer holds it until `compile_kernel`.
    pub(crate) fn factor_main(&mut self, circuit: &Circuit, jac: &[f64]) -> Result<(), LuError> {
        self.compiled_valid = false;
        self.generation += 1;
        self.lu.factor(&mut self.numeric, &circuit.col_ptr, &circuit.row_idx, jac)
    }

    /// Refactors the main matrix for new values `jac` on the compiled
    /// kernel's structure and orders (O(stored entries of the factors), no
    /// dense work, no faer call, no allocation): true when the kernel holds
    /// the main factorization and every pivot survived. faer's main factors
    /// are then stale; every later use of them follows a `factor_main`.
    /// The kernel was checked against faer when it was compiled, and the
    /// tests hold the refactor to a fresh faer factorization on every graph.
    pub(crate) fn refactor_main(&mut self, jac: &[f64]) -> bool {
        let Some(k) = self.compiled.as_mut().filter(|_| self.compiled_valid) else { return false };
        self.generation += 1;
        self.compiled_valid = k.refactor(jac);
        self.compiled_valid
    }

    /// The numeric refactor of `jac` on the compiled kernel against a fresh
    /// faer factorization of it (in the general path's factors, which hold
    /// nothing between iterations): max |x_kernel − x_faer| / max |x_faer|
    /// for a pseudo-random right-hand side from `seed`, or None when the
    /// kernel does not hold the main factors. For tests.
    pub(crate) fn refactor_against_faer(&mut self, circuit: &Circuit, jac: &[f64], seed: u64) -> Result<Option<f64>, LuError> {
        if !self.refactor_main(jac) {
            return Ok(None);
        }
        self.factor_general(circuit, jac)?;
        let (a, b) = (&mut self.check_a, &mut self.check_b);
        let mut rng = Xoshiro256::seed_from_u64(seed);
        a[0] = 0.0;
        for v in a.iter_mut().skip(1) {
            *v = rng.symmetric();
        }
        b.copy_from_slice(a);
        self.lu.solve(&self.numeric_general, &mut a[1..]);
        let k = self.compiled.as_ref().expect("refactored above");
        k.solve(&mut b[1..], &mut self.kernel_work);
        let norm = a.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let diff = a.iter().zip(b.iter()).fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
        Ok(Some(diff / norm))
    }

    /// Factors `jac` into the general path's LU.
    pub(crate) fn factor_general(&mut self, circuit: &Circuit, jac: &[f64]) -> Result<(), LuError> {
        self.lu.factor(&mut self.numeric_general, &circuit.col_ptr, &circuit.row_idx, jac)
    }

    /// Solves in place with the general path's LU.
    pub(crate) fn solve_general(&mut self, v: &mut [f64]) {
        self.lu.solve(&self.numeric_general, &mut v[1..]);
        v[0] = 0.0;
    }

    /// Solves in place with the main LU: the compiled kernel when it holds
    /// it, faer's solve otherwise.
    pub(crate) fn solve_main(&mut self, v: &mut [f64]) {
        match self.compiled.as_ref().filter(|_| self.compiled_valid) {
            Some(k) => k.solve(&mut v[1..], &mut self.kernel_work),
            None => self.lu.solve(&self.numeric, &mut v[1..]),
        }
        v[0] = 0.0;
    }

    /// Solves A·x = b (`b` into `x`) with the main LU: the kernel reads b and
    /// writes x directly; faer's solve copies first.
    pub(crate) fn solve_main_into(&mut self, b: &[f64], x: &mut [f64]) {
        match self.compiled.as_ref().filter(|_| self.compiled_valid) {
            Some(k) => k.solve_into(&b[1..], &mut x[1..]),
            None => {
                x.copy_from_slice(b);
                self.lu.solve(&self.numeric, &mut x[1..]);
            }
        }
        x[0] = 0.0;
    }

    /// Compiles the matrix `jac` (factored by faer in the main LU) into the
    /// kernel: in the level order when it reproduces faer's solve, else in
    /// faer's own orders when that does, else not at all. The kernel's
    /// factors are recomputed densely (O(m³) flops, no allocation after the
    /// first build) at every call: once per α for a linear graph, and at
    /// every new reference point A0 of the fast path.
    pub(crate) fn compile_kernel(&mut self, circuit: &Circuit, jac: &[f64]) {
        self.compiled_valid = false;
        self.generation += 1;
        if !self.kernel_enabled {
            return;
        }
        let order = self.level_order.take();
        let ok = order.as_ref().is_some_and(|(rows, cols)| self.compile_in(circuit, jac, rows, cols));
        self.level_order = order;
        self.compiled_levels = ok;
        if ok {
            return;
        }
        let (mut rows, mut cols) = (std::mem::take(&mut self.faer_rows), std::mem::take(&mut self.faer_cols));
        {
            let lu = splu::LuRef::new_unchecked(&self.lu.symbolic, &self.numeric);
            rows.copy_from_slice(lu.row_perm().arrays().0);
            cols.copy_from_slice(lu.col_perm().arrays().0);
        }
        self.compile_in(circuit, jac, &rows, &cols);
        (self.faer_rows, self.faer_cols) = (rows, cols);
    }

    /// Builds the kernel in the given orders and keeps it if it reproduces
    /// faer's solve.
    fn compile_in(&mut self, circuit: &Circuit, jac: &[f64], rows: &[usize], cols: &[usize]) -> bool {
        let m = circuit.unknowns.len() - 1;
        let built = match &mut self.compiled {
            Some(k) => k.rebuild(&circuit.col_ptr, &circuit.row_idx, jac, rows, cols),
            None => {
                self.compiled = CompiledLu::new(m, &circuit.col_ptr, &circuit.row_idx, jac, rows, cols);
                self.compiled.is_some()
            }
        };
        let Some(k) = self.compiled.as_ref().filter(|_| built) else { return false };
        // Check against faer on a fixed pseudo-random right-hand side (the
        // same at every build, so a run is reproducible).
        let (a, b) = (&mut self.check_a, &mut self.check_b);
        let mut rng = Xoshiro256::seed_from_u64(0x9e37_79b9_7f4a_7c15);
        a[0] = 0.0;
        for v in a.iter_mut().skip(1) {
            *v = rng.symmetric();
        }
        b.copy_from_slice(a);
        self.lu.solve(&self.numeric, &mut a[1..]);
        k.solve(&mut b[1..], &mut self.kernel_work);
        let norm = a.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let diff = a.iter().zip(b.iter()).fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
        self.compiled_valid = diff <= 1e-9 * norm;
        self.compiled_valid
    }

    /// Whether the compiled kernel holds the main factorization, i.e. it
    /// reproduced faer's solve and is being used.
    pub(crate) fn uses_compiled_kernel(&self) -> bool {
        self.compiled.is_some() && self.compiled_valid
    }

    /// How often the main factors changed.
    pub(crate) fn generation(&self) -> u64 {
        self.generation
    }

    /// The compiled kernel when it holds the main factorization, and the
    /// generation of those factors.
    pub(crate) fn main_kernel(&self) -> Option<(&CompiledLu, u64)> {
        self.compiled.as_ref().filter(|_| self.compiled_valid).map(|k| (k, self.generation))
    }

    /// Whether that kernel runs in the level order rather than faer's.
    pub(crate) fn kernel_in_level_order(&self) -> bool {
        self.uses_compiled_kernel() && self.compiled_levels
    }
}
