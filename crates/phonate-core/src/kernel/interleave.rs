//! Moves between W separate vectors and their interleaved form (`[f64; W]`
//! per unknown), which a lane solve reads and writes (`lanes.rs`). These are
//! copies: no value changes. With AVX2 and W a multiple of four they run as
//! 4 × 4 transposes in registers, four loads, eight shuffles and four stores
//! per sixteen values, instead of one bounds-checked scalar move each (a
//! batch of eight two_mass_a voices spent 6% of its step on these moves).

/// How many of m unknowns the register transposes move: whole blocks of
/// four, when AVX2 runs and the lanes come in groups of four; else none.
// `is_multiple_of` is newer than the workspace's MSRV (1.86).
#[allow(clippy::manual_is_multiple_of)]
fn in_registers<const W: usize>(m: usize, avx2: bool) -> usize {
    if cfg!(target_arch = "x86_64") && avx2 && W % 4 == 0 {
        m - m % 4
    } else {
        0
    }
}

/// `dst[j][l] = rows[l][j]` for j < dst.len() (every row that long).
pub(super) fn interleave<const W: usize>(dst: &mut [[f64; W]], rows: &[&[f64]; W], avx2: bool) {
    let m = dst.len();
    assert!(rows.iter().all(|r| r.len() >= m), "every lane holds m values");
    let done = in_registers::<W>(m, avx2);
    #[cfg(target_arch = "x86_64")]
    if done > 0 {
        // SAFETY: AVX2 is present (the caller detected it) and every index
        // below is within `dst` (m × W) or a row (≥ m), as asserted.
        unsafe { interleave_avx2(dst, rows) };
    }
    for (j, d) in dst.iter_mut().enumerate().skip(done) {
        *d = std::array::from_fn(|l| rows[l][j]);
    }
}

/// `rows[l][j] = src[j][l]` for j < src.len() (every row that long).
pub(super) fn deinterleave<const W: usize>(rows: &mut [&mut [f64]; W], src: &[[f64; W]], avx2: bool) {
    let m = src.len();
    assert!(rows.iter().all(|r| r.len() >= m), "every lane holds m values");
    let done = in_registers::<W>(m, avx2);
    #[cfg(target_arch = "x86_64")]
    if done > 0 {
        // SAFETY: as in `interleave`.
        unsafe { deinterleave_avx2(rows, src) };
    }
    for (j, s) in src.iter().enumerate().skip(done) {
        for l in 0..W {
            rows[l][j] = s[l];
        }
    }
}

#[cfg(target_arch = "x86_64")]
use std::arch::x86_64::{__m256d, _mm256_permute2f128_pd, _mm256_unpackhi_pd, _mm256_unpacklo_pd};

/// The 4 × 4 transpose of rows r0..r3 (each four f64).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
unsafe fn transpose4(r: [__m256d; 4]) -> [__m256d; 4] {
    let (t0, t1) = (_mm256_unpacklo_pd(r[0], r[1]), _mm256_unpackhi_pd(r[0], r[1]));
    let (t2, t3) = (_mm256_unpacklo_pd(r[2], r[3]), _mm256_unpackhi_pd(r[2], r[3]));
    [
        _mm256_permute2f128_pd::<0x20>(t0, t2),
        _mm256_permute2f128_pd::<0x20>(t1, t3),
        _mm256_permute2f128_pd::<0x31>(t0, t2),
        _mm256_permute2f128_pd::<0x31>(t1, t3),
    ]
}

/// Blocks of four unknowns by groups of four lanes; the caller moves the
/// last m mod 4 unknowns.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn interleave_avx2<const W: usize>(dst: &mut [[f64; W]], rows: &[&[f64]; W]) {
    use std::arch::x86_64::{_mm256_loadu_pd, _mm256_storeu_pd};
    let flat = dst.as_flattened_mut().as_mut_ptr();
    let src: [*const f64; W] = std::array::from_fn(|l| rows[l].as_ptr());
    for g in (0..W).step_by(4) {
        let (s0, s1, s2, s3) = (src[g], src[g + 1], src[g + 2], src[g + 3]);
        let mut out = flat.add(g);
        for j in (0..dst.len() - dst.len() % 4).step_by(4) {
            let r = [_mm256_loadu_pd(s0.add(j)), _mm256_loadu_pd(s1.add(j)), _mm256_loadu_pd(s2.add(j)), _mm256_loadu_pd(s3.add(j))];
            let [a, b, c, d] = transpose4(r);
            _mm256_storeu_pd(out, a);
            _mm256_storeu_pd(out.add(W), b);
            _mm256_storeu_pd(out.add(2 * W), c);
            _mm256_storeu_pd(out.add(3 * W), d);
            out = out.add(4 * W);
        }
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn deinterleave_avx2<const W: usize>(rows: &mut [&mut [f64]; W], src: &[[f64; W]]) {
    use std::arch::x86_64::{_mm256_loadu_pd, _mm256_storeu_pd};
    let flat = src.as_flattened().as_ptr();
    let dst: [*mut f64; W] = std::array::from_fn(|l| rows[l].as_mut_ptr());
    for g in (0..W).step_by(4) {
        let (d0, d1, d2, d3) = (dst[g], dst[g + 1], dst[g + 2], dst[g + 3]);
        let mut inp = flat.add(g);
        for j in (0..src.len() - src.len() % 4).step_by(4) {
            let r = [_mm256_loadu_pd(inp), _mm256_loadu_pd(inp.add(W)), _mm256_loadu_pd(inp.add(2 * W)), _mm256_loadu_pd(inp.add(3 * W))];
            let [a, b, c, d] = transpose4(r);
            _mm256_storeu_pd(d0.add(j), a);
            _mm256_storeu_pd(d1.add(j), b);
            _mm256_storeu_pd(d2.add(j), c);
            _mm256_storeu_pd(d3.add(j), d);
            inp = inp.add(4 * W);
        }
    }
}

#[cfg(test)]
#[allow(clippy::needless_range_loop)] // lanes and unknowns are indexed together
mod tests {
    use super::*;

    fn check<const W: usize>(m: usize, avx2: bool) {
        // Distinct values with every bit pattern kind a solve may hold,
        // NaN payloads and signed zeros included: a move keeps each bit.
        let value = |l: usize, j: usize| match (l * 31 + j) % 5 {
            0 => -0.0,
            1 => f64::from_bits(0x7ff8_0000_dead_0000 | (l * 1000 + j) as u64),
            _ => (l as f64 + 1.0) * 1e-3 + j as f64 * 7.25,
        };
        let rows: Vec<Vec<f64>> = (0..W).map(|l| (0..m + 3).map(|j| value(l, j)).collect()).collect();
        let refs: [&[f64]; W] = std::array::from_fn(|l| &rows[l][..]);
        let mut inter = vec![[0.0; W]; m];
        interleave(&mut inter, &refs, avx2);
        for (j, d) in inter.iter().enumerate() {
            for l in 0..W {
                assert_eq!(d[l].to_bits(), value(l, j).to_bits(), "interleave W {W} m {m} lane {l} unknown {j}");
            }
        }
        let mut back: Vec<Vec<f64>> = (0..W).map(|_| vec![1.5; m + 3]).collect();
        let mut outs: [&mut [f64]; W] = std::array::from_fn(|_| <&mut [f64]>::default());
        for (o, b) in outs.iter_mut().zip(back.iter_mut()) {
            *o = &mut b[..];
        }
        deinterleave(&mut outs, &inter, avx2);
        for l in 0..W {
            for j in 0..m + 3 {
                let want = if j < m { value(l, j) } else { 1.5 };
                assert_eq!(back[l][j].to_bits(), want.to_bits(), "deinterleave W {W} m {m} lane {l} unknown {j}");
            }
        }
    }

    #[test]
    fn when_lanes_are_interleaved_and_back_expect_every_bit_in_its_place() {
        #[cfg(target_arch = "x86_64")]
        let avx2 = std::arch::is_x86_feature_detected!("avx2");
        #[cfg(not(target_arch = "x86_64"))]
        let avx2 = false;
        // Lengths with every remainder mod 4, and widths with and without the register path.
        for m in [0, 1, 3, 4, 5, 8, 11, 190] {
            for simd in [false, avx2] {
                check::<1>(m, simd);
                check::<2>(m, simd);
                check::<4>(m, simd);
                check::<8>(m, simd);
            }
        }
    }
}
