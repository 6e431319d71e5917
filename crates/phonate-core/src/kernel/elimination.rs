//! The compiled kernel's numeric refactor as a flat program: the sparse
//! row-by-row elimination of P·A·Q on the structure `analyse` found, with
//! every index resolved once per structure, so a refactor is straight loops
//! over flat lists (no dense work row, no per-row scatter and gather). A
//! tract that moves at every step refactors at every step, and the loops'
//! bookkeeping, not the flops, was most of that cost.
//!
//! The values of row i live in one block of `f`: its L entries (pivot
//! columns ascending), its pivot D_i, its U entries (columns ascending).
//! Each entry receives its operations in the order of a row-by-row
//! (Doolittle) elimination: its value in A (or zero, for fill), then one
//! multiply-subtract per earlier row k that eliminates into it, k ascending.

/// One step of the program, in elimination order.
#[derive(Clone, Copy, Debug)]
enum Op {
    /// The multiplier of L entry `slot` (its pivot D_k at slot `pivot`),
    /// stored as the next L value, and its `n` updates: `f[upd_dst[upd + t]] −= l · f[src + t]`,
    /// where `src..src + n` are pivot row k's U entries.
    Mult { slot: u32, pivot: u32, upd: u32, src: u32, n: u32 },
    /// Row `row` is eliminated: 1/D (for the solve) from its pivot at `slot`.
    Pivot { row: u32, slot: u32 },
}

/// The program and its value storage (buffers reused across structures).
#[derive(Default)]
pub(super) struct Elimination {
    f: Vec<f64>,
    /// Slots that no entry of A reaches (fill), zeroed first.
    fill: Vec<u32>,
    /// (position in the CSC values, slot).
    scatter: Vec<(u32, u32)>,
    ops: Vec<Op>,
    upd_dst: Vec<u32>,
    /// For each stored Ũ value, in the solve's order: (its slot, its row's pivot slot).
    u_out: Vec<(u32, u32)>,
    /// 1/D by pivot row.
    inv_pivot: Vec<f64>,
    /// Scratch of `compile`: the slot of each pivot column in the row being
    /// compiled, and the first U slot of each compiled row.
    slot_of: Vec<u32>,
    u_first: Vec<u32>,
}

/// The structure `CompiledLu::analyse` found, in pivot numbering.
pub(super) struct Structure<'a> {
    pub m: usize,
    /// Row i of B = P·A·Q as (CSC position, pivot column).
    pub a_row_ptr: &'a [u32],
    pub a_row: &'a [(u32, u32)],
    /// Row i of L: pivot columns `sym_l[sym_l_ptr[i]..]`, ascending; of U
    /// (right of the diagonal): `sym_u[sym_u_ptr[i]..]`, ascending.
    pub sym_l_ptr: &'a [u32],
    pub sym_l: &'a [u32],
    pub sym_u_ptr: &'a [u32],
    pub sym_u: &'a [u32],
    /// Where Ũ row i starts in the solve's U values (visiting row m − 1 − i,
    /// columns descending).
    pub u_ptr: &'a [u32],
}

impl Elimination {
    /// Room for `entries` stored values and `updates` updates, so a later
    /// compile of another structure of that size allocates nothing.
    pub(super) fn reserve(&mut self, m: usize, entries: usize, updates: usize) {
        self.f.reserve(entries);
        self.fill.reserve(entries);
        self.scatter.reserve(entries);
        self.ops.reserve(entries + m);
        self.upd_dst.reserve(updates);
        self.u_out.reserve(entries);
    }

    /// Resolves every index of the elimination on structure `s`. Allocates
    /// nothing when the buffers have room (`reserve`).
    pub(super) fn compile(&mut self, s: &Structure) {
        let m = s.m;
        let n_l = |i: usize| (s.sym_l_ptr[i + 1] - s.sym_l_ptr[i]) as usize;
        let n_u = |i: usize| (s.sym_u_ptr[i + 1] - s.sym_u_ptr[i]) as usize;
        let f_len = (0..m).map(|i| n_l(i) + 1 + n_u(i)).sum();
        for (v, len) in [(&mut self.slot_of, m), (&mut self.u_first, m)] {
            v.clear();
            v.resize(len, 0);
        }
        self.inv_pivot.clear();
        self.inv_pivot.resize(m, 0.0);
        self.f.clear();
        self.f.resize(f_len, 0.0);
        self.u_out.clear();
        self.u_out.resize(s.sym_u.len(), (0, 0));
        self.fill.clear();
        self.scatter.clear();
        self.ops.clear();
        self.upd_dst.clear();
        let mut start = 0u32;
        for i in 0..m {
            let (l0, l1) = (s.sym_l_ptr[i] as usize, s.sym_l_ptr[i + 1] as usize);
            let (u0, u1) = (s.sym_u_ptr[i] as usize, s.sym_u_ptr[i + 1] as usize);
            let diag = start + n_l(i) as u32;
            let end = diag + 1 + n_u(i) as u32;
            for (t, &k) in s.sym_l[l0..l1].iter().enumerate() {
                self.slot_of[k as usize] = start + t as u32;
            }
            self.slot_of[i] = diag;
            for (t, &j) in s.sym_u[u0..u1].iter().enumerate() {
                self.slot_of[j as usize] = diag + 1 + t as u32;
            }
            // The slots A reaches are marked with a 1 in f (all zero here;
            // every refactor rewrites f), the others are fill.
            for &(pos, j) in &s.a_row[s.a_row_ptr[i] as usize..s.a_row_ptr[i + 1] as usize] {
                let slot = self.slot_of[j as usize];
                self.scatter.push((pos, slot));
                self.f[slot as usize] = 1.0;
            }
            self.fill.extend((start..end).filter(|&slot| self.f[slot as usize] == 0.0));
            for (t, &k) in s.sym_l[l0..l1].iter().enumerate() {
                let (k0, k1) = (s.sym_u_ptr[k as usize] as usize, s.sym_u_ptr[k as usize + 1] as usize);
                let upd = self.upd_dst.len() as u32;
                // Row k's U columns are in row i's structure (that is the fill rule).
                self.upd_dst.extend(s.sym_u[k0..k1].iter().map(|&j| self.slot_of[j as usize]));
                self.ops.push(Op::Mult { slot: start + t as u32, pivot: self.u_first[k as usize] - 1, upd, src: self.u_first[k as usize], n: (k1 - k0) as u32 });
            }
            self.ops.push(Op::Pivot { row: i as u32, slot: diag });
            self.u_first[i] = diag + 1;
            // Ũ row i is stored at visiting row m − 1 − i, columns descending.
            let at = s.u_ptr[m - 1 - i] as usize + (u1 - u0);
            for t in 0..u1 - u0 {
                self.u_out[at - 1 - t] = (diag + 1 + t as u32, diag);
            }
            start = end;
        }
        self.f.iter_mut().for_each(|v| *v = 0.0);
    }

    /// Runs the program on new values `vals` of A (the analysed pattern):
    /// L's multipliers into `l_val` (in `sym_l` order), Ũ = U/D into
    /// `u_val` (the solve's order), 1/D into `inv_diag` at each pivot's
    /// solution position `dst[i]`. The multipliers and Ũ divide by D, as a
    /// dense elimination does, so the factors are its factors bit for bit
    /// (multiplying by 1/D instead rounds differently, and the body-cover
    /// graph amplifies that past the fast path's 1e-9 agreement test). False when a pivot vanishes (D zero or not
    /// finite): its 1/D is then infinite, zero or NaN, and what that spoils
    /// in later rows is never used, so one check at the end replaces a
    /// branch per row. Allocates nothing.
    pub(super) fn run(&mut self, vals: &[f64], dst: &[u32], l_val: &mut [f64], u_val: &mut [f64], inv_diag: &mut [f64]) -> bool {
        let (f, inv_pivot, upd_dst) = (&mut self.f[..], &mut self.inv_pivot[..], &self.upd_dst[..]);
        // One scatter per CSC entry: positions 0..nnz, each once.
        assert!(vals.len() >= self.scatter.len());
        assert!(l_val.len() >= self.ops.len() - inv_pivot.len() && u_val.len() >= self.u_out.len() && inv_diag.len() >= dst.len() && dst.len() == inv_pivot.len());
        // SAFETY: `compile` built every slot below f.len(), every pivot row
        // below m = inv_pivot.len(), every update range within `upd_dst`,
        // and as many Mult ops as L entries (l_val's length, asserted) and
        // U outputs as U entries (u_val's, asserted); CSC positions are below
        // the analysed nnz, which the caller's `vals` covers (asserted).
        unsafe {
            for &slot in &self.fill {
                *f.get_unchecked_mut(slot as usize) = 0.0;
            }
            for &(pos, slot) in &self.scatter {
                *f.get_unchecked_mut(slot as usize) = *vals.get_unchecked(pos as usize);
            }
            let mut e = 0;
            for op in &self.ops {
                match *op {
                    Op::Mult { slot, pivot, upd, src, n } => {
                        let l = *f.get_unchecked(slot as usize) / *f.get_unchecked(pivot as usize);
                        *l_val.get_unchecked_mut(e) = l;
                        e += 1;
                        let (upd, src) = (upd as usize, src as usize);
                        for t in 0..n as usize {
                            let d = *upd_dst.get_unchecked(upd + t) as usize;
                            *f.get_unchecked_mut(d) -= l * *f.get_unchecked(src + t);
                        }
                    }
                    Op::Pivot { row, slot } => *inv_pivot.get_unchecked_mut(row as usize) = 1.0 / *f.get_unchecked(slot as usize),
                }
            }
            for (u, &(slot, d)) in u_val.iter_mut().zip(&self.u_out) {
                *u = *f.get_unchecked(slot as usize) / *f.get_unchecked(d as usize);
            }
        }
        for (&d, &v) in dst.iter().zip(inv_pivot.iter()) {
            inv_diag[d as usize] = v;
        }
        // Without short-circuit, so the check vectorizes.
        inv_pivot.iter().fold(true, |ok, v| ok & (v.abs() < f64::INFINITY) & (*v != 0.0))
    }
}
