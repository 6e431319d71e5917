//! A compiled triangular-solve kernel for constant matrices: the
//! structure-exploiting solver for ladder and tree networks (tube sections,
//! side branches, a glottis between two tracts), chosen from the pattern.
//!
//! The elimination order comes from [`level_order`]: rounds of independent
//! unknowns of least degree, which on a chain of tube sections is cyclic
//! reduction (every other unknown per round) and on a tree reduces the
//! branches the same way, so a substitution is about log₂ m dependent steps
//! instead of m. Where that order's diagonal pivots fail the check below,
//! faer's own orders (COLAMD with partial pivoting) are used. In either order
//! the structure of the factors of P·A·Q is analysed once per order (which
//! entries of L and U exist, by structure, not by value), and the values are
//! recomputed on that structure by a sparse row-by-row elimination whose cost
//! is the elimination's flops, with no allocation ([`CompiledLu::refactor`];
//! the factors equal a dense elimination's bit for bit). The transient builds
//! once per α for a linear graph, and for a nonlinear one at every new
//! reference matrix A0 of its fast path: the first step, a new α, and every
//! refresh after a failed Newton attempt (`transient/low_rank/`). The factors are
//! stored by rows as flat arrays of their nonzeros, with both permutations
//! folded into the row and column indices; rows fall into runs of equal length,
//! each run one loop specialised to its length. A solve is then one pass over
//! L and one over U with no dispatch, no permutation passes and no
//! bounds-checked indirection beyond the index arrays. A solve is checked
//! against faer's at every build; a mismatch disables the kernel, and faer's
//! solve is used instead.

mod elimination;
mod interleave;
pub mod lanes;

use elimination::{Elimination, Structure};

/// L (unit lower) and U = D·Ũ (Ũ unit upper) of P·A·Q, stored by rows in
/// the order the substitutions visit them (L top-down, Ũ bottom-up), each
/// row's columns ordered oldest first. Each unknown is then one dot product
/// accumulated in a register and stored once: the dependency chain runs
/// through one multiply-add per link, not through a read-modify-write of
/// memory per update (which costs a store-to-load forwarding each time).
/// Both permutations are folded into the indices: pivot row i reads the
/// right-hand side at `src[i]` and its unknown lives at `dst[i]` of the
/// solution, and the stored columns name solution positions, so a solve
/// works in the caller's numbering with no permutation passes.
pub struct CompiledLu {
    m: usize,
    /// Pivot row i reads b[src[i]] (the row order) and solves x[dst[i]]
    /// (the column order).
    src: Vec<u32>,
    dst: Vec<u32>,
    l_ptr: Vec<u32>,
    l_col: Vec<u32>,
    l_val: Vec<f64>,
    u_ptr: Vec<u32>,
    u_col: Vec<u32>,
    u_val: Vec<f64>,
    /// Maximal runs of consecutive visited rows with equal lengths: each run
    /// is one loop specialised to its length, with no per-row pointers.
    l_runs: Vec<Run>,
    u_runs: Vec<Run>,
    /// 1/D by solution position (x[dst[i]] is scaled by 1/D_i).
    inv_diag: Vec<f64>,
    row_inv: Vec<usize>,
    /// The structure of the factors in pivot numbering, fixed by the
    /// pattern and the orders (`analyse`): row i of L has the pivot columns
    /// `sym_l[sym_l_ptr[i]..]` (ascending, as `l_col` stores them), row i of U
    /// the columns `sym_u[sym_u_ptr[i]..]` right of the diagonal (ascending).
    sym_l_ptr: Vec<u32>,
    sym_l: Vec<u32>,
    sym_u_ptr: Vec<u32>,
    sym_u: Vec<u32>,
    /// The numeric refactor, compiled for this structure.
    elimination: Elimination,
    /// Row i of P·A·Q as (index into the CSC values, pivot column).
    a_row_ptr: Vec<u32>,
    a_row: Vec<(u32, u32)>,
    /// The analysis's marks and counts.
    mark: Vec<bool>,
    count: Vec<u32>,
    /// The CSC pattern the structure was analysed for (a rebuild with the
    /// same orders only recomputes values).
    analysed_nnz: usize,
}

/// Visited rows `start..end` (in visiting order), each with `len` entries,
/// the first at `first`.
#[derive(Clone, Copy, Debug)]
struct Run {
    start: u32,
    end: u32,
    len: u32,
    first: u32,
}

fn runs_of(ptr: &[u32], runs: &mut Vec<Run>) {
    runs.clear();
    for r in 0..ptr.len() - 1 {
        let len = ptr[r + 1] - ptr[r];
        match runs.last_mut() {
            Some(run) if run.len == len => run.end += 1,
            _ => runs.push(Run { start: r as u32, end: r as u32 + 1, len, first: ptr[r] }),
        }
    }
}

/// One substitution sweep. Forward, visited row r is pivot r: x[dst[r]] =
/// b[src[r]] − Σ val·x[col] (`b` is the right-hand side). Backward, visited
/// row r is pivot m − 1 − r, in place: x[dst] −= Σ val·x[col] (`b` unused).
///
/// # Safety
/// Every run, pointer and index must lie within `x`, `b`, `col`, `val`,
/// `src` and `dst`.
#[inline(always)]
unsafe fn sweep<const BACKWARD: bool>(b: &[f64], x: &mut [f64], runs: &[Run], col: &[u32], val: &[f64], src: &[u32], dst: &[u32]) {
    let m = dst.len();
    unsafe {
        let v = |e: usize| *val.get_unchecked(e);
        let target = |r: usize| *dst.get_unchecked(if BACKWARD { m - 1 - r } else { r }) as usize;
        macro_rules! xc {
            ($e:expr) => {
                *x.get_unchecked(*col.get_unchecked($e) as usize)
            };
        }
        macro_rules! start {
            ($r:expr, $t:expr) => {
                if BACKWARD {
                    *x.get_unchecked($t)
                } else {
                    *b.get_unchecked(*src.get_unchecked($r) as usize)
                }
            };
        }
        for run in runs {
            let mut e = run.first as usize;
            let (start, end) = (run.start as usize, run.end as usize);
            match run.len {
                0 => {
                    if !BACKWARD {
                        for r in start..end {
                            let t = target(r);
                            *x.get_unchecked_mut(t) = start!(r, t);
                        }
                    }
                }
                1 => {
                    for r in start..end {
                        let t = target(r);
                        *x.get_unchecked_mut(t) = start!(r, t) - v(e) * xc!(e);
                        e += 1;
                    }
                }
                2 => {
                    for r in start..end {
                        let t = target(r);
                        *x.get_unchecked_mut(t) = start!(r, t) - v(e) * xc!(e) - v(e + 1) * xc!(e + 1);
                        e += 2;
                    }
                }
                3 => {
                    for r in start..end {
                        let t = target(r);
                        *x.get_unchecked_mut(t) = start!(r, t) - v(e) * xc!(e) - v(e + 1) * xc!(e + 1) - v(e + 2) * xc!(e + 2);
                        e += 3;
                    }
                }
                len => {
                    for r in start..end {
                        let t = target(r);
                        let mut acc = start!(r, t);
                        for k in e..e + len as usize {
                            acc -= v(k) * xc!(k);
                        }
                        *x.get_unchecked_mut(t) = acc;
                        e += len as usize;
                    }
                }
            }
        }
    }
}

/// An elimination order by levels for the m × m pattern (CSC): each round
/// eliminates an independent set of the unknowns of least degree in the graph
/// of A + Aᵀ (at most 2, or the least there is), so the unknowns of one round
/// do not depend on each other. On a chain this is cyclic reduction: every
/// other unknown goes, the rest is again a chain, and the dependency chain of
/// a substitution is about log₂ m long instead of m, for about twice the
/// multiply-adds; trees (tracts with side branches) reduce the same way.
/// Diagonal pivots: an unknown whose diagonal is zero (`diag_nonzero`; a
/// junction with no shunt element) waits until a neighbour's elimination
/// fills it. The unknowns marked `last` (the rows of nonlinear elements)
/// are eliminated after all others: their pivots change with the state (a
/// closing glottis makes them small), and as the last separator they divide
/// nothing else; the chains on both sides of a glottis then reduce in
/// parallel. Two adjacent unknowns with zero diagonals that no fill reaches
/// (a pressure source's flow and its junction, whose rows read p = P_s and
/// the KCL) swap rows first, which gives both a nonzero pivot.
///
/// Returns (row order, column order) for [`CompiledLu::new`]. The kernel's
/// check against faer rejects them when the pivots are not good enough, and
/// faer's orders are used instead; `None` when no order was found.
pub fn level_order(m: usize, col_ptr: &[usize], row_idx: &[usize], diag_nonzero: &[bool], last: &[bool]) -> Option<(Vec<usize>, Vec<usize>)> {
    // The row of A at position i is row swap[i] (B = P·A). `cols_of[i]` are
    // the columns of row i; column j's rows are row_idx[col_ptr[j]..].
    let mut cols_of: Vec<Vec<usize>> = vec![Vec::new(); m];
    for j in 0..m {
        for &i in &row_idx[col_ptr[j]..col_ptr[j + 1]] {
            cols_of[i].push(j);
        }
    }
    let has = |i: usize, j: usize| row_idx[col_ptr[j]..col_ptr[j + 1]].contains(&i);
    let neighbours = |i: usize| cols_of[i].iter().copied().chain(row_idx[col_ptr[i]..col_ptr[i + 1]].iter().copied()).filter(move |&q| q != i);
    let mut swap: Vec<usize> = (0..m).collect();
    let mut diag_ok = diag_nonzero.to_vec();
    for i in 0..m {
        if diag_ok[i] || swap[i] != i {
            continue;
        }
        // A partner j: zero diagonal too, both couplings present, and no
        // neighbour of j with a pivot whose elimination would fill j's diagonal.
        let partner = neighbours(i).find(|&j| !diag_ok[j] && swap[j] == j && has(i, j) && has(j, i) && !neighbours(j).any(|q| q != i && diag_ok[q]));
        if let Some(j) = partner {
            swap.swap(i, j);
            diag_ok[i] = true;
            diag_ok[j] = true;
        }
    }
    let mut pos_of_row = vec![0usize; m];
    for (i, &r) in swap.iter().enumerate() {
        pos_of_row[r] = i;
    }
    let mut adj: Vec<Vec<usize>> = vec![Vec::new(); m];
    for j in 0..m {
        for &r in &row_idx[col_ptr[j]..col_ptr[j + 1]] {
            let i = pos_of_row[r];
            if i != j {
                adj[i].push(j);
                adj[j].push(i);
            }
        }
    }
    for a in adj.iter_mut() {
        a.sort_unstable();
        a.dedup();
    }
    let mut alive = vec![true; m];
    let mut blocked = vec![false; m];
    let mut order = Vec::with_capacity(m);
    let mut round = Vec::new();
    while order.len() < m {
        let rest = order.len() + (0..m).filter(|&i| alive[i] && last[i]).count() < m;
        let eligible = |i: usize| alive[i] && diag_ok[i] && !(rest && last[i]);
        let least = (0..m).filter(|&i| eligible(i)).map(|i| adj[i].len()).min()?;
        let cap = least.max(2);
        let mut candidates: Vec<usize> = (0..m).filter(|&i| eligible(i) && adj[i].len() <= cap).collect();
        candidates.sort_by_key(|&i| (adj[i].len(), i));
        blocked.iter_mut().for_each(|b| *b = false);
        round.clear();
        for p in candidates {
            if !blocked[p] {
                round.push(p);
                blocked[p] = true;
                for &q in &adj[p] {
                    blocked[q] = true;
                }
            }
        }
        for &p in &round {
            alive[p] = false;
            let nb = std::mem::take(&mut adj[p]);
            for &q in &nb {
                adj[q].retain(|&r| r != p);
                diag_ok[q] = true;
            }
            // The neighbours of an eliminated unknown become a clique (fill).
            for (a, &q) in nb.iter().enumerate() {
                for &r in &nb[a + 1..] {
                    if let Err(at) = adj[q].binary_search(&r) {
                        adj[q].insert(at, r);
                    }
                    if let Err(at) = adj[r].binary_search(&q) {
                        adj[r].insert(at, q);
                    }
                }
            }
        }
        order.extend_from_slice(&round);
    }
    let rows = order.iter().map(|&i| swap[i]).collect();
    Some((rows, order))
}

/// Largest matrix the kernel accepts: the symbolic analysis walks a dense
/// row of marks per row, O(m²).
pub const MAX_DIM: usize = 2800;

impl CompiledLu {
    /// `rows_fwd[i]` and `cols_fwd[j]` are faer's forward row and column
    /// permutations; `col_ptr`, `row_idx`, `vals` the CSC matrix (m × m).
    pub fn new(m: usize, col_ptr: &[usize], row_idx: &[usize], vals: &[f64], rows_fwd: &[usize], cols_fwd: &[usize]) -> Option<CompiledLu> {
        if m == 0 || m > MAX_DIM {
            return None;
        }
        let mut c = CompiledLu {
            m,
            src: vec![0; m],
            dst: vec![0; m],
            l_ptr: vec![0; m + 1],
            l_col: Vec::new(),
            l_val: Vec::new(),
            u_ptr: vec![0; m + 1],
            u_col: Vec::new(),
            u_val: Vec::new(),
            l_runs: Vec::new(),
            u_runs: Vec::new(),
            inv_diag: vec![0.0; m],
            row_inv: vec![0; m],
            sym_l_ptr: vec![0; m + 1],
            sym_l: Vec::new(),
            sym_u_ptr: vec![0; m + 1],
            sym_u: Vec::new(),
            elimination: Elimination::default(),
            a_row_ptr: vec![0; m + 1],
            a_row: Vec::new(),
            mark: vec![false; m],
            count: vec![0; m + 1],
            analysed_nnz: usize::MAX,
        };
        if !c.rebuild(col_ptr, row_idx, vals, rows_fwd, cols_fwd) {
            return None;
        }
        // Room for refactorizations with other pivot orders, so a rebuild inside
        // the step loop does not allocate.
        let (nl, nu) = (c.l_val.len(), c.u_val.len());
        for v in [&mut c.l_col, &mut c.u_col, &mut c.sym_l, &mut c.sym_u] {
            v.reserve(4 * (nl + nu) + m);
        }
        c.l_val.reserve(4 * (nl + nu) + m);
        c.elimination.reserve(m, 4 * (nl + nu) + m, 16 * (nl + nu) + m);
        c.l_runs.reserve(m);
        c.u_runs.reserve(m);
        c.u_val.reserve(4 * (nl + nu) + m);
        Some(c)
    }

    /// Recomputes the factors for new values (and orders) of a matrix of the
    /// same dimension, reusing every buffer; false when a pivot vanishes.
    /// With the orders and pattern of the last build only the values are
    /// recomputed ([`CompiledLu::refactor`]); new orders analyse the structure again.
    pub fn rebuild(&mut self, col_ptr: &[usize], row_idx: &[usize], vals: &[f64], rows_fwd: &[usize], cols_fwd: &[usize]) -> bool {
        let same = self.analysed_nnz == row_idx.len()
            && rows_fwd.iter().zip(&self.src).all(|(&r, &s)| r as u32 == s)
            && cols_fwd.iter().zip(&self.dst).all(|(&c, &d)| c as u32 == d);
        if !same {
            self.analyse(col_ptr, row_idx, rows_fwd, cols_fwd);
        }
        self.refactor(vals)
    }

    /// The structure of L and U of P·A·Q for this pattern and these orders:
    /// row i of L+U is row i of B = P·A·Q plus, for each k < i in it (in
    /// ascending order), row k of U (the fill of eliminating k). Entries are
    /// kept by structure, not by value, so values may change (a contour, a
    /// new α) without changing what is stored. O(m² + fill).
    fn analyse(&mut self, col_ptr: &[usize], row_idx: &[usize], rows_fwd: &[usize], cols_fwd: &[usize]) {
        let m = self.m;
        for (i, &r) in rows_fwd.iter().enumerate() {
            self.row_inv[r] = i;
            self.src[i] = r as u32;
        }
        for (j, &c) in cols_fwd.iter().enumerate() {
            self.dst[j] = c as u32;
        }
        // Row i of B as (CSC index, pivot column).
        let count = &mut self.count;
        count.iter_mut().for_each(|c| *c = 0);
        for &r in &row_idx[..col_ptr[m]] {
            count[self.row_inv[r] + 1] += 1;
        }
        for i in 0..m {
            count[i + 1] += count[i];
        }
        self.a_row_ptr.copy_from_slice(count);
        self.a_row.clear();
        self.a_row.resize(row_idx.len(), (0, 0));
        for (j, &c) in cols_fwd.iter().enumerate() {
            for (k, &r) in row_idx.iter().enumerate().take(col_ptr[c + 1]).skip(col_ptr[c]) {
                let i = self.row_inv[r];
                self.a_row[count[i] as usize] = (k as u32, j as u32);
                count[i] += 1;
            }
        }
        let mark = &mut self.mark;
        self.sym_l.clear();
        self.sym_u.clear();
        for i in 0..m {
            for &(_, j) in &self.a_row[self.a_row_ptr[i] as usize..self.a_row_ptr[i + 1] as usize] {
                mark[j as usize] = true;
            }
            self.sym_l_ptr[i] = self.sym_l.len() as u32;
            for k in 0..i {
                if mark[k] {
                    self.sym_l.push(k as u32);
                    for &j in &self.sym_u[self.sym_u_ptr[k] as usize..self.sym_u_ptr[k + 1] as usize] {
                        mark[j as usize] = true;
                    }
                }
            }
            self.sym_u_ptr[i] = self.sym_u.len() as u32;
            for (j, mk) in mark.iter_mut().enumerate() {
                if j > i && *mk {
                    self.sym_u.push(j as u32);
                }
                *mk = false;
            }
            self.sym_u_ptr[i + 1] = self.sym_u.len() as u32;
        }
        self.sym_l_ptr[m] = self.sym_l.len() as u32;
        // The solve's arrays: L top-down with columns ascending; Ũ bottom-up
        // with columns descending (the order `sweep` visits).
        self.l_col.clear();
        self.l_col.extend(self.sym_l.iter().map(|&k| self.dst[k as usize]));
        self.l_ptr.copy_from_slice(&self.sym_l_ptr);
        self.u_col.clear();
        for r in 0..m {
            let i = m - 1 - r;
            self.u_ptr[r] = self.u_col.len() as u32;
            let row = &self.sym_u[self.sym_u_ptr[i] as usize..self.sym_u_ptr[i + 1] as usize];
            self.u_col.extend(row.iter().rev().map(|&j| self.dst[j as usize]));
        }
        self.u_ptr[m] = self.u_col.len() as u32;
        self.l_val.clear();
        self.l_val.resize(self.l_col.len(), 0.0);
        self.u_val.clear();
        self.u_val.resize(self.u_col.len(), 0.0);
        runs_of(&self.l_ptr, &mut self.l_runs);
        runs_of(&self.u_ptr, &mut self.u_runs);
        self.elimination.compile(&Structure {
            m,
            a_row_ptr: &self.a_row_ptr,
            a_row: &self.a_row,
            sym_l_ptr: &self.sym_l_ptr,
            sym_l: &self.sym_l,
            sym_u_ptr: &self.sym_u_ptr,
            sym_u: &self.sym_u,
            u_ptr: &self.u_ptr,
        });
        self.analysed_nnz = row_idx.len();
    }

    /// Recomputes the factors' values for new values of the analysed matrix
    /// (same pattern, same orders) by the compiled elimination program
    /// ([`Elimination::run`]): O(flops), no allocation; false when a pivot
    /// vanishes. A fresh build runs the same
    /// program, so a refactor equals a fresh build bit for bit.
    pub fn refactor(&mut self, vals: &[f64]) -> bool {
        assert!(vals.len() >= self.analysed_nnz, "values for the analysed pattern");
        self.elimination.run(vals, &self.dst, &mut self.l_val, &mut self.u_val, &mut self.inv_diag)
    }

    /// Nonzeros of L plus U (diagonal included).
    pub fn nnz(&self) -> usize {
        self.l_val.len() + self.u_val.len() + self.m
    }

    /// Solves A·x = v in place; `v` holds the m unknowns, `work` has length ≥ m.
    pub fn solve(&self, v: &mut [f64], work: &mut [f64]) {
        let m = self.m;
        work[..m].copy_from_slice(&v[..m]);
        self.solve_into(&work[..m], v);
    }

    /// Solves A·x = b into `x` (m unknowns each), reading b once per row and
    /// writing each unknown of x where the caller numbers it.
    pub fn solve_into(&self, b: &[f64], x: &mut [f64]) {
        let m = self.m;
        assert!(b.len() >= m && x.len() >= m);
        let x = &mut x[..m];
        // SAFETY: `src`, `dst` and every run, pointer and column index were
        // built below m (and within the value arrays) in `rebuild`; b and x
        // have length ≥ m (asserted).
        unsafe { sweep::<false>(b, x, &self.l_runs, &self.l_col, &self.l_val, &self.src, &self.dst) };
        for (xi, d) in x.iter_mut().zip(&self.inv_diag) {
            *xi *= d;
        }
        unsafe { sweep::<true>(b, x, &self.u_runs, &self.u_col, &self.u_val, &self.src, &self.dst) };
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A tridiagonal m × m pattern and values (diagonally dominant, unsymmetric).
    fn chain(m: usize) -> (Vec<usize>, Vec<usize>, Vec<f64>) {
        let (mut col_ptr, mut row_idx, mut vals) = (vec![0], Vec::new(), Vec::new());
        for j in 0..m {
            for i in j.saturating_sub(1)..(j + 2).min(m) {
                row_idx.push(i);
                vals.push(if i == j { 4.0 + j as f64 * 0.01 } else if i < j { -1.0 } else { -1.5 });
            }
            col_ptr.push(row_idx.len());
        }
        (col_ptr, row_idx, vals)
    }

    #[test]
    fn when_chain_is_ordered_by_levels_expect_cyclic_reduction_and_the_thomas_solution() {
        let m = 63;
        let (col_ptr, row_idx, vals) = chain(m);
        let (rows, cols) = level_order(m, &col_ptr, &row_idx, &vec![true; m], &vec![false; m]).expect("an order");
        // Cyclic reduction's first round is every other unknown: 0, 2, …, 62.
        let mut first: Vec<usize> = cols[..32].to_vec();
        first.sort_unstable();
        assert_eq!(first, (0..m).step_by(2).collect::<Vec<_>>());
        assert_eq!(rows, cols, "no zero diagonal, so no row swaps");
        let k = CompiledLu::new(m, &col_ptr, &row_idx, &vals, &rows, &cols).expect("diagonal pivots");
        // Reference: the Thomas algorithm on the same tridiagonal system.
        let (a, b, c) = (vec![-1.5; m], (0..m).map(|j| 4.0 + j as f64 * 0.01).collect::<Vec<_>>(), vec![-1.0; m]);
        let d: Vec<f64> = (0..m).map(|i| ((i * 7) % 11) as f64 - 5.0).collect();
        let (mut cp, mut dp) = (vec![0.0; m], vec![0.0; m]);
        for i in 0..m {
            let den = b[i] - if i > 0 { a[i] * cp[i - 1] } else { 0.0 };
            cp[i] = c[i] / den;
            dp[i] = (d[i] - if i > 0 { a[i] * dp[i - 1] } else { 0.0 }) / den;
        }
        let mut x = vec![0.0; m];
        for i in (0..m).rev() {
            x[i] = dp[i] - if i + 1 < m { cp[i] * x[i + 1] } else { 0.0 };
        }
        let (mut v, mut work) = (d.clone(), vec![0.0; m]);
        k.solve(&mut v, &mut work);
        // Both are backward stable on a diagonally dominant system: 1e-13 is
        // a few hundred roundings of an O(1) solution.
        let worst = v.iter().zip(&x).map(|(p, q)| (p - q).abs()).fold(0.0, f64::max);
        assert!(worst < 1e-13, "level-order kernel vs Thomas: {worst:e}");
    }

    #[test]
    fn when_source_and_junction_have_zero_diagonals_expect_their_rows_swapped() {
        // p (unknown 0) with no shunt element, a source row u_s = "p = P_s"
        // (unknown 1) and a branch u (unknown 2) with its own diagonal: neither
        // p nor u_s has a diagonal, and only a row swap gives both a pivot.
        // Pattern: p's KCL reads u_s and u; u_s's row reads p; u's row reads p and u.
        let col_ptr = vec![0, 2, 3, 5];
        let row_idx = vec![1, 2, 0, 0, 2];
        let (rows, cols) = level_order(3, &col_ptr, &row_idx, &[false, false, true], &[false; 3]).expect("an order");
        for (r, c) in rows.iter().zip(&cols) {
            let has = row_idx[col_ptr[*c]..col_ptr[*c + 1]].contains(r);
            assert!(has, "pivot ({r}, {c}) is structurally zero");
        }
        assert_ne!(rows, cols, "rows 0 and 1 are swapped");
    }

    /// A random sparse pattern on m unknowns: a tree (each unknown coupled to
    /// an earlier one, as tube sections and side branches are) plus a few
    /// extra couplings, diagonally dominant values from `rng`.
    pub(super) fn tree(m: usize, rng: &mut phonate_rng::Xoshiro256) -> (Vec<usize>, Vec<usize>, Vec<f64>) {
        let mut coupled = vec![Vec::new(); m];
        for j in 1..m {
            let parent = (rng.next_f64() * j as f64) as usize;
            coupled[j].push(parent);
            coupled[parent].push(j);
        }
        for _ in 0..m / 8 {
            let (a, b) = ((rng.next_f64() * m as f64) as usize, (rng.next_f64() * m as f64) as usize);
            if a != b && !coupled[a].contains(&b) {
                coupled[a].push(b);
                coupled[b].push(a);
            }
        }
        let (mut col_ptr, mut row_idx, mut vals) = (vec![0], Vec::new(), Vec::new());
        for (j, rows) in coupled.iter_mut().enumerate() {
            rows.push(j);
            rows.sort_unstable();
            for &i in rows.iter() {
                row_idx.push(i);
                vals.push(if i == j { 4.0 + 4.0 * rng.next_f64() } else { rng.symmetric() });
            }
            col_ptr.push(row_idx.len());
        }
        (col_ptr, row_idx, vals)
    }

    #[test]
    fn when_values_change_expect_the_numeric_refactor_to_equal_a_fresh_build_and_solve_the_system() {
        // The refactor keeps the order and the structure and recomputes the
        // values: the factors must equal a fresh build's bit for bit (same
        // operations in the same order), and the solve must satisfy A·x = b to
        // rounding: |A·x − b| ≤ 1e-13·(|A|·|x| + |b|), a few hundred roundings.
        let mut rng = phonate_rng::Xoshiro256::seed_from_u64(2026);
        for (m, trial) in [(63, 0), (150, 1), (400, 2)] {
            let (col_ptr, row_idx, vals) = if trial == 0 { chain(m) } else { tree(m, &mut rng) };
            let (rows, cols) = level_order(m, &col_ptr, &row_idx, &vec![true; m], &vec![false; m]).expect("an order");
            let mut k = CompiledLu::new(m, &col_ptr, &row_idx, &vals, &rows, &cols).expect("diagonal pivots");
            for _ in 0..10 {
                let v2: Vec<f64> = vals.iter().map(|v| v * (1.0 + 0.3 * rng.symmetric())).collect();
                assert!(k.rebuild(&col_ptr, &row_idx, &v2, &rows, &cols), "pivots survive a 30% change");
                let fresh = CompiledLu::new(m, &col_ptr, &row_idx, &v2, &rows, &cols).expect("fresh");
                assert!(k.l_val == fresh.l_val && k.u_val == fresh.u_val && k.inv_diag == fresh.inv_diag, "m = {m}: refactor differs from a fresh build");
                let b: Vec<f64> = (0..m).map(|_| rng.symmetric()).collect();
                let (mut x, mut work) = (b.clone(), vec![0.0; m]);
                k.solve(&mut x, &mut work);
                let mut r = b.iter().map(|v| -v).collect::<Vec<_>>();
                let mut scale = vec![0.0; m];
                for j in 0..m {
                    for e in col_ptr[j]..col_ptr[j + 1] {
                        r[row_idx[e]] += v2[e] * x[j];
                        scale[row_idx[e]] += (v2[e] * x[j]).abs();
                    }
                }
                for i in 0..m {
                    assert!(r[i].abs() <= 1e-13 * (scale[i] + b[i].abs()), "m = {m}, row {i}: residual {}", r[i]);
                }
            }
        }
    }
}

