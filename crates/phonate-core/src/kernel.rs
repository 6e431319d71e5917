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
//! the factors of P·A·Q are recomputed here densely, O(m³) flops at every
//! build (milliseconds for the few hundred unknowns of an acoustic graph; a
//! rebuild reuses the buffers). The transient builds
//! once per α for a linear graph, and for a nonlinear one at every new
//! reference matrix A0 of its fast path: the first step, a new α, and every
//! refresh after a failed Newton attempt (`transient/low_rank.rs`). The factors are
//! stored by rows as flat arrays of their nonzeros, with both permutations
//! folded into the row and column indices; rows fall into runs of equal length,
//! each run one loop specialised to its length. A solve is then one pass over
//! L and one over U with no dispatch, no permutation passes and no
//! bounds-checked indirection beyond the index arrays. A solve is checked
//! against faer's at every build; a mismatch disables the kernel, and faer's
//! solve is used instead.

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
    /// Work space of the dense recomputation (kept for rebuilds).
    dense: Vec<f64>,
    row_inv: Vec<usize>,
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

/// Largest matrix the dense recomputation accepts (64 MB of doubles).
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
            dense: vec![0.0; m * m],
            row_inv: vec![0; m],
        };
        if !c.rebuild(col_ptr, row_idx, vals, rows_fwd, cols_fwd) {
            return None;
        }
        // Room for refactorizations with other pivot orders, so a rebuild inside
        // the step loop does not allocate.
        let (nl, nu) = (c.l_val.len(), c.u_val.len());
        for v in [&mut c.l_col, &mut c.u_col] {
            v.reserve(4 * (nl + nu) + m);
        }
        c.l_val.reserve(4 * (nl + nu) + m);
        c.l_runs.reserve(m);
        c.u_runs.reserve(m);
        c.u_val.reserve(4 * (nl + nu) + m);
        Some(c)
    }

    /// Recomputes the factors for new values (and orders) of a matrix of the
    /// same dimension, reusing every buffer; false when a pivot vanishes.
    pub fn rebuild(&mut self, col_ptr: &[usize], row_idx: &[usize], vals: &[f64], rows_fwd: &[usize], cols_fwd: &[usize]) -> bool {
        let m = self.m;
        for (i, &r) in rows_fwd.iter().enumerate() {
            self.row_inv[r] = i;
            self.src[i] = r as u32;
        }
        for (j, &c) in cols_fwd.iter().enumerate() {
            self.dst[j] = c as u32;
        }
        // B[i][j] = A[rows_fwd[i]][cols_fwd[j]], row-major dense.
        let b = &mut self.dense;
        b.iter_mut().for_each(|v| *v = 0.0);
        for (j, &c) in cols_fwd.iter().enumerate() {
            for k in col_ptr[c]..col_ptr[c + 1] {
                b[self.row_inv[row_idx[k]] * m + j] = vals[k];
            }
        }
        // faer chose the pivots; only a vanished one stops the kernel (the
        // caller then checks a solve against faer's before using it).
        for k in 0..m {
            let piv = b[k * m + k];
            if !(piv != 0.0 && piv.is_finite()) {
                return false;
            }
            for i in k + 1..m {
                let f = b[i * m + k];
                if f == 0.0 {
                    continue;
                }
                let f = f / piv;
                b[i * m + k] = f;
                let (top, bottom) = b.split_at_mut(i * m);
                let rk = &top[k * m + k + 1..k * m + m];
                let ri = &mut bottom[k + 1..m];
                for (x, y) in ri.iter_mut().zip(rk) {
                    *x -= f * y;
                }
            }
        }
        self.l_col.clear();
        self.u_col.clear();
        self.l_val.clear();
        self.u_val.clear();
        for j in 0..m {
            self.inv_diag[self.dst[j] as usize] = 1.0 / b[j * m + j];
        }
        // Forward: rows top-down, columns ascending.
        for i in 0..m {
            self.l_ptr[i] = self.l_val.len() as u32;
            for j in 0..i {
                let v = b[i * m + j];
                if v != 0.0 {
                    self.l_col.push(self.dst[j]);
                    self.l_val.push(v);
                }
            }
        }
        self.l_ptr[m] = self.l_val.len() as u32;
        // Backward on Ũ = D⁻¹U: rows bottom-up, columns descending.
        for r in 0..m {
            let i = m - 1 - r;
            self.u_ptr[r] = self.u_val.len() as u32;
            for j in (i + 1..m).rev() {
                let v = b[i * m + j];
                if v != 0.0 {
                    self.u_col.push(self.dst[j]);
                    self.u_val.push(v / b[i * m + i]);
                }
            }
        }
        self.u_ptr[m] = self.u_val.len() as u32;
        runs_of(&self.l_ptr, &mut self.l_runs);
        runs_of(&self.u_ptr, &mut self.u_runs);
        true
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
}
