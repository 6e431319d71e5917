//! W factorizations of one structure solved together, one voice per SIMD
//! lane: the batch of a sweep (`transient/batch.rs`). Every lane's L, D and
//! Ũ share the structure of one [`CompiledLu`] (its orders, its pattern,
//! its rows' columns) and hold their own values, interleaved by entry
//! (`[f64; W]` per stored entry), so a substitution walks the pattern once
//! for W right-hand sides: one column index and one row pointer load serve W
//! values. Each lane runs the scalar solve's operations in the scalar
//! solve's order (the same subtractions left to right, the same 1/D
//! products; Rust never contracts them into fused multiply-adds), so a lane's
//! solution is bit-identical to [`CompiledLu::solve_into`] with that lane's
//! factors, whatever W and whatever instruction set runs it: AVX-512 for
//! eight lanes, AVX2 for four, the portable body elsewhere.

use super::interleave::{deinterleave, interleave};
use super::CompiledLu;

/// The instruction set a lane solve runs on, detected once.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Isa {
    Avx512,
    Avx2,
    Portable,
}

impl Isa {
    fn detect() -> Isa {
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx512f") {
                return Isa::Avx512;
            }
            if std::arch::is_x86_feature_detected!("avx2") {
                return Isa::Avx2;
            }
        }
        Isa::Portable
    }
}

/// The lanes this CPU's widest vector register holds: 8 with AVX-512, 4
/// with AVX2, else 1 (the portable body).
pub fn native_width() -> usize {
    match Isa::detect() {
        Isa::Avx512 => 8,
        Isa::Avx2 => 4,
        Isa::Portable => 1,
    }
}

/// W lanes of factors on one structure, with their right-hand sides and
/// solutions (pivot-independent numbering: unknown − 1, as the kernel's).
pub struct LaneLu<const W: usize> {
    src: Vec<u32>,
    dst: Vec<u32>,
    l_ptr: Vec<u32>,
    l_col: Vec<u32>,
    u_ptr: Vec<u32>,
    u_col: Vec<u32>,
    l_val: Vec<[f64; W]>,
    u_val: Vec<[f64; W]>,
    inv_diag: Vec<[f64; W]>,
    /// The factors of the first kernel, by entry: the lanes' common values
    /// when every lane holds them (a sweep that varies only sources), read
    /// once per entry for all W lanes instead of W times.
    shared_l: Vec<f64>,
    shared_u: Vec<f64>,
    shared_d: Vec<f64>,
    /// Whether lane i holds exactly the shared factors.
    is_shared: [bool; W],
    b: Vec<[f64; W]>,
    x: Vec<[f64; W]>,
    isa: Isa,
}

impl<const W: usize> LaneLu<W> {
    /// Lanes on the structure of `k`, every lane holding `k`'s values.
    pub fn new(k: &CompiledLu) -> LaneLu<W> {
        let mut lanes = LaneLu {
            src: k.src.clone(),
            dst: k.dst.clone(),
            l_ptr: k.l_ptr.clone(),
            l_col: k.l_col.clone(),
            u_ptr: k.u_ptr.clone(),
            u_col: k.u_col.clone(),
            l_val: vec![[0.0; W]; k.l_val.len()],
            u_val: vec![[0.0; W]; k.u_val.len()],
            inv_diag: vec![[0.0; W]; k.m],
            shared_l: k.l_val.clone(),
            shared_u: k.u_val.clone(),
            shared_d: k.inv_diag.clone(),
            is_shared: [true; W],
            b: vec![[0.0; W]; k.m],
            x: vec![[0.0; W]; k.m],
            isa: Isa::detect(),
        };
        for lane in 0..W {
            lanes.set_lane(lane, k);
        }
        lanes
    }

    /// Whether `k` has this structure: the same orders and the same stored
    /// columns row by row, so its values fit a lane.
    pub fn same_structure(&self, k: &CompiledLu) -> bool {
        self.src == k.src && self.dst == k.dst && self.l_ptr == k.l_ptr && self.l_col == k.l_col && self.u_ptr == k.u_ptr && self.u_col == k.u_col
    }

    /// Copies `k`'s factors into `lane` (`k` of this structure). Allocates nothing.
    pub fn set_lane(&mut self, lane: usize, k: &CompiledLu) {
        debug_assert!(self.same_structure(k));
        for (d, s) in self.l_val.iter_mut().zip(&k.l_val) {
            d[lane] = *s;
        }
        for (d, s) in self.u_val.iter_mut().zip(&k.u_val) {
            d[lane] = *s;
        }
        for (d, s) in self.inv_diag.iter_mut().zip(&k.inv_diag) {
            d[lane] = *s;
        }
        // Bitwise, so a shared solve is the lane's own to the bit.
        let same = |a: &[f64], b: &[f64]| a.iter().zip(b).all(|(p, q)| p.to_bits() == q.to_bits());
        self.is_shared[lane] = same(&k.l_val, &self.shared_l) && same(&k.u_val, &self.shared_u) && same(&k.inv_diag, &self.shared_d);
    }

    /// Whether every lane holds the shared factors (then a solve reads one
    /// value per entry for all lanes).
    pub fn all_shared(&self) -> bool {
        self.is_shared.iter().all(|s| *s)
    }

    /// The right-hand side of `lane` (m unknowns).
    pub fn set_rhs(&mut self, lane: usize, b: &[f64]) {
        for (d, s) in self.b.iter_mut().zip(b) {
            d[lane] = *s;
        }
    }

    /// The solution of `lane` into `x` (m unknowns).
    pub fn solution(&self, lane: usize, x: &mut [f64]) {
        for (d, s) in x.iter_mut().zip(&self.x) {
            *d = s[lane];
        }
    }

    /// The right-hand sides of the lanes given (m unknowns each), in one
    /// pass over the unknowns when all W are: each interleaved entry is
    /// then written whole, instead of once per lane.
    pub fn set_rhs_lanes(&mut self, rhs: &[Option<&[f64]>; W]) {
        let m = self.b.len();
        if rhs.iter().all(|r| r.is_some_and(|r| r.len() >= m)) {
            let rows: [&[f64]; W] = std::array::from_fn(|l| &rhs[l].expect("checked")[..m]);
            interleave(&mut self.b, &rows, self.isa != Isa::Portable);
        } else {
            for (lane, r) in rhs.iter().enumerate() {
                if let Some(r) = r {
                    self.set_rhs(lane, r);
                }
            }
        }
    }

    /// The solutions of the lanes given, as `set_rhs_lanes` reads them.
    pub fn solutions_into(&self, x: &mut [Option<&mut [f64]>; W]) {
        let m = self.x.len();
        if x.iter().all(|r| r.as_ref().is_some_and(|r| r.len() >= m)) {
            let mut rows: [&mut [f64]; W] = std::array::from_fn(|_| <&mut [f64]>::default());
            for (d, s) in rows.iter_mut().zip(x.iter_mut()) {
                *d = &mut s.as_mut().expect("checked")[..m];
            }
            deinterleave(&mut rows, &self.x, self.isa != Isa::Portable);
        } else {
            for (lane, r) in x.iter_mut().enumerate() {
                if let Some(r) = r {
                    self.solution(lane, r);
                }
            }
        }
    }

    /// The unknowns each lane solves for (m).
    pub fn rhs_len(&self) -> usize {
        self.b.len()
    }

    /// The interleaved right-hand sides (written) and the solutions of the
    /// last solve (read), unknowns 1..n: a batch's history pass runs on them.
    pub fn rhs_and_solution(&mut self) -> (&mut [[f64; W]], &[[f64; W]]) {
        (&mut self.b, &self.x)
    }

    /// Solves every lane: x = A_lane⁻¹·b_lane.
    pub fn solve(&mut self) {
        let shared = self.all_shared();
        match (self.isa, shared) {
            // SAFETY: the CPU has the instruction set, detected in `new`.
            #[cfg(target_arch = "x86_64")]
            (Isa::Avx512, false) => unsafe { self.solve_avx512::<false>() },
            #[cfg(target_arch = "x86_64")]
            (Isa::Avx512, true) => unsafe { self.solve_avx512::<true>() },
            #[cfg(target_arch = "x86_64")]
            (Isa::Avx2, false) => unsafe { self.solve_avx2::<false>() },
            #[cfg(target_arch = "x86_64")]
            (Isa::Avx2, true) => unsafe { self.solve_avx2::<true>() },
            (_, false) => self.solve_body::<false>(),
            (_, true) => self.solve_body::<true>(),
        }
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f")]
    unsafe fn solve_avx512<const SHARED: bool>(&mut self) {
        self.solve_body::<SHARED>()
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn solve_avx2<const SHARED: bool>(&mut self) {
        self.solve_body::<SHARED>()
    }

    /// The substitutions of [`CompiledLu::solve_into`], W lanes at a time,
    /// with each lane's factors (or, `SHARED`, the one set all lanes hold).
    /// The scaling by 1/D opens each backward row instead of taking a pass
    /// of its own: a backward row reads only unknowns already visited, so
    /// every value it reads and the order of its operations are the scalar
    /// solve's.
    #[inline(always)]
    fn solve_body<const SHARED: bool>(&mut self) {
        let m = self.dst.len();
        let (x, b) = (&mut self.x[..], &self.b[..]);
        let (src, dst) = (&self.src[..], &self.dst[..]);
        let (l_ptr, l_col, u_ptr, u_col) = (&self.l_ptr[..], &self.l_col[..], &self.u_ptr[..], &self.u_col[..]);
        let (l_val, u_val, inv_diag) = (&self.l_val[..], &self.u_val[..], &self.inv_diag[..]);
        let (l_one, u_one, d_one) = (&self.shared_l[..], &self.shared_u[..], &self.shared_d[..]);
        assert!(x.len() == m && b.len() == m && inv_diag.len() == m && d_one.len() == m && src.len() == m && l_ptr.len() == m + 1 && u_ptr.len() == m + 1);
        assert!(l_val.len() == l_one.len() && u_val.len() == u_one.len());
        // SAFETY: the structure was copied from a `CompiledLu`, whose
        // `rebuild` keeps every row pointer within its value and column
        // arrays (of equal lengths here, asserted) and every index (src,
        // dst, columns) below m; the per-row arrays' lengths are asserted above.
        unsafe {
            // Entry e's factor in lane l.
            macro_rules! val {
                ($lanes:expr, $one:expr, $e:expr, $l:expr) => {
                    if SHARED {
                        *$one.get_unchecked($e)
                    } else {
                        $lanes.get_unchecked($e)[$l]
                    }
                };
            }
            // Forward, visited row r is pivot r: x[dst] = b[src] − Σ l·x[col].
            for r in 0..m {
                let mut acc = *b.get_unchecked(*src.get_unchecked(r) as usize);
                for e in *l_ptr.get_unchecked(r) as usize..*l_ptr.get_unchecked(r + 1) as usize {
                    let xc = *x.get_unchecked(*l_col.get_unchecked(e) as usize);
                    for l in 0..W {
                        acc[l] -= val!(l_val, l_one, e, l) * xc[l];
                    }
                }
                *x.get_unchecked_mut(*dst.get_unchecked(r) as usize) = acc;
            }
            // Backward, visited row r is pivot m − 1 − r: x[t] = x[t]/D − Σ ũ·x[col].
            for r in 0..m {
                let t = *dst.get_unchecked(m - 1 - r) as usize;
                let mut acc = *x.get_unchecked(t);
                for (l, a) in acc.iter_mut().enumerate() {
                    *a *= val!(inv_diag, d_one, t, l);
                }
                for e in *u_ptr.get_unchecked(r) as usize..*u_ptr.get_unchecked(r + 1) as usize {
                    let xc = *x.get_unchecked(*u_col.get_unchecked(e) as usize);
                    for l in 0..W {
                        acc[l] -= val!(u_val, u_one, e, l) * xc[l];
                    }
                }
                *x.get_unchecked_mut(t) = acc;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A random tree's factors in two lanes of four, each lane with its own
    /// values, against the scalar kernel of each: equal to the bit (the
    /// lanes run the scalar operations in the scalar order).
    #[test]
    fn when_lanes_hold_different_values_expect_each_lane_to_equal_its_scalar_solve_bit_for_bit() {
        let mut rng = phonate_rng::Xoshiro256::seed_from_u64(7);
        let m = 150;
        let (col_ptr, row_idx, vals) = super::super::tests::tree(m, &mut rng);
        let (rows, cols) = super::super::level_order(m, &col_ptr, &row_idx, &vec![true; m], &vec![false; m]).expect("an order");
        let base = CompiledLu::new(m, &col_ptr, &row_idx, &vals, &rows, &cols).expect("tree factors");
        let mut lanes = LaneLu::<4>::new(&base);
        let mut scalar = Vec::new();
        for lane in 0..4 {
            let v: Vec<f64> = vals.iter().map(|v| v * (1.0 + 0.1 * lane as f64) + if lane == 2 { 0.01 } else { 0.0 }).collect();
            let k = CompiledLu::new(m, &col_ptr, &row_idx, &v, &rows, &cols).expect("tree factors");
            assert!(lanes.same_structure(&k));
            lanes.set_lane(lane, &k);
            let b: Vec<f64> = (0..m).map(|_| rng.symmetric()).collect();
            lanes.set_rhs(lane, &b);
            let mut x = vec![0.0; m];
            k.solve_into(&b, &mut x);
            scalar.push(x);
        }
        lanes.solve();
        for (lane, want) in scalar.iter().enumerate() {
            let mut got = vec![0.0; m];
            lanes.solution(lane, &mut got);
            assert!(got.iter().zip(want).all(|(a, b)| a.to_bits() == b.to_bits()), "lane {lane}");
        }
        // The portable body gives the same bits as the detected instruction set.
        let detected: Vec<[f64; 4]> = lanes.x.clone();
        lanes.isa = Isa::Portable;
        lanes.solve();
        assert!(lanes.x.iter().flatten().zip(detected.iter().flatten()).all(|(a, b)| a.to_bits() == b.to_bits()));
        assert!(!lanes.all_shared(), "lanes 1–3 hold other values");
    }

    /// Lanes that all hold one set of factors (a sweep of sources only)
    /// solve from the shared values, each lane still its scalar solve to the
    /// bit, on the detected instruction set and the portable body; a lane
    /// given other factors ends the sharing, and its own values are used.
    #[test]
    fn when_lanes_share_their_factors_expect_the_shared_solve_to_equal_each_scalar_solve_bit_for_bit() {
        let mut rng = phonate_rng::Xoshiro256::seed_from_u64(11);
        let m = 120;
        let (col_ptr, row_idx, vals) = super::super::tests::tree(m, &mut rng);
        let (rows, cols) = super::super::level_order(m, &col_ptr, &row_idx, &vec![true; m], &vec![false; m]).expect("an order");
        let base = CompiledLu::new(m, &col_ptr, &row_idx, &vals, &rows, &cols).expect("tree factors");
        let mut lanes = LaneLu::<8>::new(&base);
        let rhs: Vec<Vec<f64>> = (0..8).map(|_| (0..m).map(|_| rng.symmetric()).collect()).collect();
        for (lane, b) in rhs.iter().enumerate() {
            lanes.set_lane(lane, &base);
            lanes.set_rhs(lane, b);
        }
        assert!(lanes.all_shared());
        let check = |lanes: &LaneLu<8>, k: &[&CompiledLu]| {
            for (lane, b) in rhs.iter().enumerate() {
                let (mut got, mut want) = (vec![0.0; m], vec![0.0; m]);
                lanes.solution(lane, &mut got);
                k[lane].solve_into(b, &mut want);
                assert!(got.iter().zip(&want).all(|(a, b)| a.to_bits() == b.to_bits()), "lane {lane}");
            }
        };
        for isa in [Isa::detect(), Isa::Portable] {
            lanes.isa = isa;
            lanes.solve();
            check(&lanes, &[&base; 8]);
        }
        let v: Vec<f64> = vals.iter().map(|v| v * 1.25).collect();
        let other = CompiledLu::new(m, &col_ptr, &row_idx, &v, &rows, &cols).expect("tree factors");
        lanes.set_lane(5, &other);
        assert!(!lanes.all_shared());
        lanes.isa = Isa::detect();
        lanes.solve();
        let mut ks = [&base; 8];
        ks[5] = &other;
        check(&lanes, &ks);
    }
}
