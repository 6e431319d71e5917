//! The low-rank fast path for nonlinear graphs: Newton in the k-dimensional
//! space of the nonlinear ports, closed by delta-form steps by the Woodbury
//! identity, so a step costs one sparse solve.
//!
//! A0 = G + αC + J_nl(x_ref) is factored at a reference point x_ref, and
//! Z = A0⁻¹P_K precomputed: the responses to the k rows K of the nonlinear
//! elements (the tract seen from the glottis as a source behind an
//! impedance). Each step makes one sparse solve y = A0⁻¹(b − h), then runs
//! Newton in the port space on the few unknowns C the nonlinear elements
//! read (`newton_reduced_with`) to √rtol, or, while A0 is unchanged, starts
//! from port coordinates extrapolated from the last two steps (`newton_fast`),
//! and finishes with delta-form steps J⁻¹R by the Woodbury identity to rtol
//! (`refine_ports_with`). Every iterate is x = y − Z'·u (Z' = A0⁻¹P_K',
//! K' ⊇ K every row the nonlinear elements touch, their linear entries' rows
//! as well), which satisfies every row outside K' up to rounding, so R is
//! computed on K' alone, the iterate is built only on the unknowns those rows
//! read, and a step changes u only. That step is the one the general path
//! would accept (its convergence test is implied by a bound on u's change),
//! and it restores the digits the port-space form loses when J_nl is large
//! (a closing glottis). Linear terms of a nonlinear element (KCL ±U, the
//! kinematics dx/dt = v) are declared as linear entries, so K holds only the
//! truly nonlinear rows (3 for two masses).
//!
//! Why the closing step is on the true residual (issue 22's diagnosis of
//! the 1.4e-3 disagreement of port iterations alone): a reference point in
//! the closed phase has the flow row's J0 = R_v(ε/2) ≈ 8.7e15 dyn·s/cm⁵
//! (orifice.rs, viscous ∝ 1/A³). The port coordinate u_U = g − J0·U then
//! grows as the folds reopen on that A0 (2.4e14 dyn/cm² at U = 0.0275
//! cm³/s, where J = 2.8e5), and x = y − Z'·u satisfies the flow row only
//! to about ulp(u) (0.039 dyn/cm² measured), since A0's row holds J0·U.
//! Port iterations test the change of x on C, which that rounding does not
//! move, so they stop with a flow error of r/J = 1.4e-7 cm³/s, 5e-6 of the
//! flow (the unit roundoff times J0/J = 3.1e10 is 3.5e-6), which the
//! self-oscillation grows past 1e-9 of the peak within a step. A delta-form step computes r from G + αC and the loads alone,
//! with no J0, so it converges to the general path's answer whatever J0 is
//! (`tests/tests/nonlinear.rs` forces such reference points).
//!
//! A0 is refactored, and the compiled kernel's factors recomputed densely
//! (O(m³) flops), at the first step, at every new α (BDF2's second step), and
//! at every refresh of the reference point: when a step's Newton fails (the
//! k×k system is singular or does not converge), `solve_nonlinear` refreshes
//! A0 at the last accepted point and retries once, then falls back to the
//! general path. `Transient::low_rank_refreshes` counts those refreshes.
//! The other direction costs speed, not accuracy: with J ≫ J0 in the flow
//! row (the folds closed on an open A0, J/J0 ≈ 1e13) the Woodbury step's
//! terms are about J/J0 times larger than the step, so it is good to about
//! eps·J/J0 ≈ 1e-3 and Newton converges linearly (each delta-form step
//! gained 3e-4 to 1.4e-3: 5 per step through two_mass_a's closed phase,
//! against 2–3 open).
//! After `SLOW_RUN` such steps in a row the next step takes its reference
//! point at the last accepted state, refactored numerically on the compiled
//! kernel's structure (no faer call; faer if a pivot vanishes).
//! A contour that changes G or C (a moving tract) also makes a new A0 at
//! the next step, refactored on the compiled kernel's structure alone.

mod dense;
mod iterate;

use super::Transient;
use crate::circuit::Circuit;
use dense::{block_index, blocks_len, dense_solve, dense_solve_fixed, z_in_blocks};

/// The precomputed part of the reduced (port-space) fast path.
pub(super) struct LowRank {
    /// Unknowns whose rows hold nonlinear entries (the set K).
    rows: Vec<usize>,
    /// Unknowns the nonlinear entries' columns name (the set C): the ports.
    cols: Vec<usize>,
    /// Each nonlinear value position with its row's index in `rows` and
    /// unknown, and its column's index in `cols` (in the circuit's order).
    entries: Vec<PortEntry>,
    /// Nonlinear Jacobian values at the reference point, per nonlinear position (J0).
    j0: Vec<f64>,
    /// The rows C of Z = A0⁻¹·P_K (the columns K of Z' below), row-major
    /// |C| × k, for the port iterations.
    zc: Vec<f64>,
    /// The rows K' ⊇ K where the closing step computes the residual, each
    /// row of K's index in them, Z' = A0⁻¹·P_K' (n × k'), its rows C
    /// (|C| × k', in blocks of four rows: `dense::block_index`) and the
    /// residual on K'.
    check_rows: Vec<usize>,
    k_in_check: Vec<usize>,
    z_check: Vec<f64>,
    /// Z' again in blocks of eight rows, for x = y − Z'·u (`simd::y_minus_z_times`).
    z_blocks: Vec<f64>,
    zc_check: Vec<f64>,
    r_check: Vec<f64>,
    /// G + αC on the rows K' (their CSR entries, column and value, row after
    /// row, and each row's count), copied at each new A0 from the circuit's
    /// rows so the residual on K' reads one short array.
    check_terms: Vec<(u32, f64)>,
    check_len: Vec<u32>,
    /// The unknowns D the rows K' read, and the rows D of Z' (|D| × k', in
    /// blocks of four rows).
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
    /// The delta-form steps the last accepted step took, how many steps in a
    /// row took `SLOW_STEPS` or more, and whether the next A0 may be
    /// refactored numerically on the compiled kernel's structure.
    last_refine_steps: usize,
    slow_run: usize,
    numeric_refresh: bool,
    /// Whether the nonlinear elements were checked to read only C and write
    /// only K (then iterations touch C alone; else every unknown, every time).
    checked: bool,
    ports_only: bool,
    snap: Vec<f64>,
}

/// A nonlinear value position of the fast path.
#[derive(Clone, Copy, Debug)]
struct PortEntry {
    /// The position in the value arrays.
    pos: usize,
    /// Its row: index in K (`rows`), and the unknown.
    row: usize,
    row_unknown: usize,
    /// Its column's index in C (`cols`).
    ci: usize,
}

impl LowRank {
    /// Largest k for which the dense k×k solve beats a refactorization.
    const MAX_RANK: usize = 64;
    /// A step that needs `SLOW_STEPS` delta-form steps or more converges
    /// linearly (its J is far from J0); `SLOW_RUN` such steps in a row make
    /// the next step take a new reference point.
    const SLOW_STEPS: usize = 5;
    const SLOW_RUN: usize = 4;

    /// The α of the last A0.
    pub(super) fn alpha(&self) -> f64 {
        self.alpha
    }

    /// Where the step's sparse solve y = A0⁻¹·(b − h) goes.
    pub(super) fn main_solution_mut(&mut self) -> &mut [f64] {
        &mut self.y
    }

    /// Whether A0 is factored for this α.
    pub(super) fn is_ready_at(&self, alpha: f64) -> bool {
        self.ready && self.alpha == alpha
    }

    /// Whether the last two steps ran on the current A0, so their port
    /// coordinates can be extrapolated (`newton_fast`).
    pub(super) fn can_warm_start(&self) -> bool {
        self.u_history >= 2
    }

    /// Back to no reference point and no warm start (a reset run is
    /// bit-identical to a fresh one).
    pub(super) fn restart(&mut self) {
        self.ready = false;
        self.u_history = 0;
        self.slow_run = 0;
        self.numeric_refresh = false;
    }

    /// Builds M = I + E·Z and w = E·a (E = J_nl − J0 on the nonlinear
    /// positions, a on C in `a_c`) and solves M·s = w into `w`; false when M
    /// is singular.
    fn solve_capacitance(&mut self, df: &[f64], dq: &[f64], alpha: f64) -> bool {
        // The common k get M and w in fixed-size locals (registers, unrolled
        // loops, no bounds checks); the arithmetic is the same for every k.
        match self.rows.len() {
            1 => self.solve_capacitance_fixed::<1>(df, dq, alpha),
            2 => self.solve_capacitance_fixed::<2>(df, dq, alpha),
            3 => self.solve_capacitance_fixed::<3>(df, dq, alpha),
            4 => self.solve_capacitance_fixed::<4>(df, dq, alpha),
            k => self.solve_capacitance_k(df, dq, alpha, k),
        }
    }

    #[inline(always)]
    fn solve_capacitance_fixed<const K: usize>(&mut self, df: &[f64], dq: &[f64], alpha: f64) -> bool {
        let mut m = [[0.0f64; K]; K];
        for (i, row) in m.iter_mut().enumerate() {
            row[i] = 1.0;
        }
        let mut w = [0.0f64; K];
        let (a_c, zc) = (&self.a_c[..], &self.zc[..]);
        for (&PortEntry { pos: p, row: i, ci, .. }, &j0) in self.entries.iter().zip(&self.j0) {
            let e = df[p] + alpha * dq[p] - j0;
            if e == 0.0 {
                continue;
            }
            w[i] += e * a_c[ci];
            let z: &[f64; K] = zc[ci * K..(ci + 1) * K].try_into().expect("k columns");
            for (mij, z) in m[i].iter_mut().zip(z) {
                *mij += e * z;
            }
        }
        let ok = dense_solve_fixed(&mut m, &mut w);
        self.w[..K].copy_from_slice(&w);
        ok
    }

    fn solve_capacitance_k(&mut self, df: &[f64], dq: &[f64], alpha: f64, k: usize) -> bool {
        // Locals, so the stores below need not reload `self`'s pointers.
        let (m, w, a_c, zc) = (&mut self.m[..k * k], &mut self.w[..k], &self.a_c[..], &self.zc[..]);
        m.iter_mut().for_each(|v| *v = 0.0);
        for i in 0..k {
            m[i * k + i] = 1.0;
        }
        w.iter_mut().for_each(|v| *v = 0.0);
        for (&PortEntry { pos: p, row: i, ci, .. }, &j0) in self.entries.iter().zip(&self.j0) {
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

    /// The fast path's buffers for circuit `c` (n unknowns), or None when it
    /// has no nonlinear entries or too many rows K' for dense k×k solves.
    pub(super) fn new(c: &Circuit, n: usize) -> Option<LowRank> {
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
        let entries = c
            .nonlinear_positions
            .iter()
            .map(|p| {
                let (r, col) = (rc(p).0 as usize, rc(p).1 as usize);
                PortEntry { pos: *p as usize, row: rows.binary_search(&r).unwrap(), row_unknown: r, ci: cols.binary_search(&col).unwrap() }
            })
            .collect();
        Some(LowRank {
            rows,
            cols,
            entries,
            j0: vec![0.0; c.nonlinear_positions.len()],
            zc: vec![0.0; nc * k],
            check_rows,
            k_in_check,
            z_check: vec![0.0; n * kr],
            z_blocks: vec![0.0; n.div_ceil(8) * 8 * kr],
            zc_check: vec![0.0; blocks_len(nc, kr)],
            r_check: vec![0.0; kr],
            check_terms: Vec::with_capacity(c.nnz()),
            check_len: vec![0; kr],
            d_rows,
            zd_check: vec![0.0; blocks_len(nd, kr)],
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
            last_refine_steps: 0,
            slow_run: 0,
            numeric_refresh: false,
            checked: false,
            ports_only: false,
            snap: vec![0.0; 3 * n + 2 * c.nonlinear_positions.len()],
        })
    }
}

impl Transient {
    /// Makes the next step factor a new A0 at the last accepted state, as the
    /// refresh after a failed step does. Tests put the reference point where
    /// the port coordinates are largest: in the closed phase, where the flow
    /// row's J0 is R_v(ε/2) ≈ 9e15 dyn·s/cm⁵ (see the module doc).
    pub fn refresh_fast_path_reference(&mut self) {
        if let Some(lr) = self.low_rank.as_mut() {
            lr.ready = false;
        }
    }

    /// Factors A0 at the current iterate and precomputes Z' = A0⁻¹·P_K' (whose columns K are Z).
    pub(super) fn prepare_low_rank(&mut self, alpha: f64) -> bool {
        let Some(lr) = self.low_rank.as_mut() else { return false };
        for k in 0..self.nnz {
            self.jac[k] = self.jac_lin[k];
        }
        for (i, &p) in self.circuit.nonlinear_positions.iter().enumerate() {
            let p = p as usize;
            lr.j0[i] = self.df_nl[p] + alpha * self.dq_nl[p];
            self.jac[p] += lr.j0[i];
        }
        let same_alpha = lr.alpha == alpha;
        let numeric_only = std::mem::take(&mut lr.numeric_refresh);
        lr.alpha = alpha;
        // After a contour's change of G or C at the same α, the compiled
        // kernel refactors on its structure with no faer call; otherwise
        // faer factors and the kernel is rebuilt and checked against it
        // (a rebuild with the same orders recomputes values only: the flops
        // of the sparse elimination, no allocation).
        let changed = std::mem::take(&mut self.linear_changed);
        let refactored = (changed || numeric_only) && same_alpha && self.solver.refactor_main(&self.jac[..self.nnz]);
        if !refactored {
            if self.solver.factor_main(&self.circuit, &self.jac[..self.nnz]).is_err() {
                return false;
            }
            self.solver.compile_kernel(&self.circuit, &self.jac[..self.nnz]);
        }
        let mut lr = self.low_rank.take().expect("checked above");
        let n = self.n;
        let (k, kr) = (lr.rows.len(), lr.check_rows.len());
        let mut finite = true;
        for j in 0..kr {
            let col = &mut lr.z_check[j * n..(j + 1) * n];
            col.iter_mut().for_each(|v| *v = 0.0);
            col[lr.check_rows[j]] = 1.0;
            self.solver.solve_main(col);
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
                lr.zc_check[block_index(ci, j, kr)] = lr.z_check[j * n + lr.cols[ci]];
            }
        }
        for (di, &d) in lr.d_rows.iter().enumerate() {
            for j in 0..kr {
                lr.zd_check[block_index(di, j, kr)] = lr.z_check[j * n + d];
            }
        }
        z_in_blocks(&mut lr.z_blocks, &lr.z_check, n, kr);
        for j in 0..kr {
            let col = &lr.z_check[j * n..(j + 1) * n];
            lr.zmax[j] = (1..n).fold(0.0f64, |m, i| m.max(col[i].abs() / self.scale[i]));
        }
        // G + αC on K' (a new A0 follows every change of α or of G and C).
        lr.check_terms.clear();
        for (len, &r) in lr.check_len.iter_mut().zip(&lr.check_rows) {
            let (a, b) = (self.csr_ptr[r - 1] as usize, self.csr_ptr[r] as usize);
            lr.check_terms.extend(self.csr_col[a..b].iter().zip(&self.csr_val[a..b]).map(|(&c, &v)| (c, v)));
            *len = (b - a) as u32;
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
}
