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

    /// Solves every lane: x = A_lane⁻¹·b_lane.
    pub fn solve(&mut self) {
        match self.isa {
            // SAFETY: the CPU has the instruction set, detected in `new`.
            #[cfg(target_arch = "x86_64")]
            Isa::Avx512 => unsafe { self.solve_avx512() },
            #[cfg(target_arch = "x86_64")]
            Isa::Avx2 => unsafe { self.solve_avx2() },
            _ => self.solve_body(),
        }
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f")]
    unsafe fn solve_avx512(&mut self) {
        self.solve_body()
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn solve_avx2(&mut self) {
        self.solve_body()
    }

    /// The substitutions of [`CompiledLu::solve_into`], W lanes at a time.
    #[inline(always)]
    fn solve_body(&mut self) {
        let m = self.dst.len();
        let (x, b, inv_diag) = (&mut self.x[..], &self.b[..], &self.inv_diag[..]);
        let (src, dst) = (&self.src[..], &self.dst[..]);
        let (l_ptr, l_col, l_val) = (&self.l_ptr[..], &self.l_col[..], &self.l_val[..]);
        let (u_ptr, u_col, u_val) = (&self.u_ptr[..], &self.u_col[..], &self.u_val[..]);
        assert!(x.len() == m && b.len() == m && inv_diag.len() == m && src.len() == m && l_ptr.len() == m + 1 && u_ptr.len() == m + 1);
        // SAFETY: the structure was copied from a `CompiledLu`, whose
        // `rebuild` keeps every row pointer within its value and column
        // arrays (of equal lengths here) and every index (src, dst, columns)
        // below m; the lengths of the per-row arrays are asserted above.
        unsafe {
            // Forward, visited row r is pivot r: x[dst] = b[src] − Σ l·x[col].
            for r in 0..m {
                let mut acc = *b.get_unchecked(*src.get_unchecked(r) as usize);
                for e in *l_ptr.get_unchecked(r) as usize..*l_ptr.get_unchecked(r + 1) as usize {
                    let (v, xc) = (l_val.get_unchecked(e), x.get_unchecked(*l_col.get_unchecked(e) as usize));
                    for l in 0..W {
                        acc[l] -= v[l] * xc[l];
                    }
                }
                *x.get_unchecked_mut(*dst.get_unchecked(r) as usize) = acc;
            }
            for (xi, d) in x.iter_mut().zip(inv_diag) {
                // In a register: the in-place form does not vectorize.
                let mut v = *xi;
                for l in 0..W {
                    v[l] *= d[l];
                }
                *xi = v;
            }
            // Backward, visited row r is pivot m − 1 − r, in place.
            for r in 0..m {
                let t = *dst.get_unchecked(m - 1 - r) as usize;
                let mut acc = *x.get_unchecked(t);
                for e in *u_ptr.get_unchecked(r) as usize..*u_ptr.get_unchecked(r + 1) as usize {
                    let (v, xc) = (u_val.get_unchecked(e), x.get_unchecked(*u_col.get_unchecked(e) as usize));
                    for l in 0..W {
                        acc[l] -= v[l] * xc[l];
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
    }
}
