//! The step's vector passes that run four lanes wide with AVX2 when the CPU
//! has it: the same operations in the same order as the scalar bodies, so the
//! results are identical to the bit on every machine.

/// Whether every |x_i·inv_scale_i| ≤ 1e12 (NaN fails). AVX2 runs the same
/// operations four lanes wide.
pub(super) fn bounded(x: &[f64], inv_scale: &[f64]) -> bool {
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
/// c·x) + h) and rhs = −h, per unknown (`q_nl` None for a linear graph);
/// with `CHECK`, also the divergence test of `bounded` on x in the same
/// pass (`inv_scale` unread otherwise), true when it passes. AVX2 runs the
/// same operations four lanes wide: identical to the bit.
pub(super) fn trapezoidal_history<const CHECK: bool>(h: &mut [f64], rhs: &mut [f64], x: &[f64], cd: &[f64], q_nl: Option<&[f64]>, a2: f64, inv_scale: &[f64]) -> bool {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU supports AVX2, checked just above.
        return unsafe { trapezoidal_history_avx2::<CHECK>(h, rhs, x, cd, q_nl, a2, inv_scale) };
    }
    trapezoidal_history_body::<CHECK>(h, rhs, x, cd, q_nl, a2, inv_scale)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn trapezoidal_history_avx2<const CHECK: bool>(h: &mut [f64], rhs: &mut [f64], x: &[f64], cd: &[f64], q_nl: Option<&[f64]>, a2: f64, inv_scale: &[f64]) -> bool {
    trapezoidal_history_body::<CHECK>(h, rhs, x, cd, q_nl, a2, inv_scale)
}

#[inline(always)]
fn trapezoidal_history_body<const CHECK: bool>(h: &mut [f64], rhs: &mut [f64], x: &[f64], cd: &[f64], q_nl: Option<&[f64]>, a2: f64, inv_scale: &[f64]) -> bool {
    let n = h.len();
    let (rhs, x, cd) = (&mut rhs[..n], &x[..n], &cd[..n]);
    let inv_scale = if CHECK { &inv_scale[..n] } else { inv_scale };
    let mut ok = true;
    match q_nl {
        None => {
            for i in 0..n {
                h[i] = -(a2 * (cd[i] * x[i]) + h[i]);
                rhs[i] = -h[i];
                if CHECK {
                    ok &= (x[i] * inv_scale[i]).abs() <= 1e12;
                }
            }
        }
        Some(q_nl) => {
            let q_nl = &q_nl[..n];
            for i in 0..n {
                h[i] = -(a2 * (q_nl[i] + cd[i] * x[i]) + h[i]);
                rhs[i] = -h[i];
                if CHECK {
                    ok &= (x[i] * inv_scale[i]).abs() <= 1e12;
                }
            }
        }
    }
    ok
}

/// x = y − Z·s over all n unknowns (Z in blocks of eight rows, as
/// `low_rank::dense::z_in_blocks` lays it out: row 8b + l, column j at
/// (b·k + j)·8 + l, rows past n zero); with `CHECK`, also the divergence test
/// of `finite_and_bounded` on the result (`inv_scale` unread otherwise), true
/// when it passes. With AVX2 the same operations run four lanes wide: the
/// result is identical to the bit.
pub(super) fn y_minus_z_times<const CHECK: bool>(x: &mut [f64], y: &[f64], z: &[f64], s: &[f64], n: usize, inv_scale: &[f64]) -> bool {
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
    match s.len() {
        2 => y_minus_z_times_avx2_fixed::<CHECK, 2>(x, y, z, s, n, inv_scale),
        3 => y_minus_z_times_avx2_fixed::<CHECK, 3>(x, y, z, s, n, inv_scale),
        4 => y_minus_z_times_avx2_fixed::<CHECK, 4>(x, y, z, s, n, inv_scale),
        5 => y_minus_z_times_avx2_fixed::<CHECK, 5>(x, y, z, s, n, inv_scale),
        6 => y_minus_z_times_avx2_fixed::<CHECK, 6>(x, y, z, s, n, inv_scale),
        7 => y_minus_z_times_avx2_fixed::<CHECK, 7>(x, y, z, s, n, inv_scale),
        8 => y_minus_z_times_avx2_fixed::<CHECK, 8>(x, y, z, s, n, inv_scale),
        _ => y_minus_z_times_body::<CHECK>(x, y, z, s, n, inv_scale),
    }
}

/// The body below for the common port counts, written out in AVX registers
/// (the compiler, left to itself, vectorizes across blocks with gathers):
/// a block's eight unknowns in two registers across all K columns, column 0
/// first, a separate multiply and subtract per lane (no fused multiply-add),
/// so each unknown gets the scalar chain's operations in its order. The
/// last n mod 8 unknowns run as a block of their own on a copy of y padded
/// with zeros (Z's rows past n are zero; those lanes are dropped).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
unsafe fn y_minus_z_times_avx2_fixed<const CHECK: bool, const K: usize>(x: &mut [f64], y: &[f64], z: &[f64], s: &[f64], n: usize, inv_scale: &[f64]) -> bool {
    use std::arch::x86_64::{_mm256_loadu_pd, _mm256_mul_pd, _mm256_set1_pd, _mm256_storeu_pd, _mm256_sub_pd};
    let s: &[f64; K] = s.try_into().expect("K columns");
    let (x, y) = (&mut x[..n], &y[..n]);
    let blocks = n.div_ceil(8);
    assert!(z.len() >= blocks * 8 * K, "Z holds every block");
    // Eight values from `src` minus Z_b·s, into `dst`.
    let block = |b: usize, src: *const f64, dst: *mut f64| {
        // SAFETY: `src` and `dst` point at eight values (a block of y and
        // of x, or `tail` twice), and block b of Z holds the 8·K values from
        // 8·K·b (asserted above).
        unsafe {
            let (mut lo, mut hi) = (_mm256_loadu_pd(src), _mm256_loadu_pd(src.add(4)));
            let zb = z.as_ptr().add(8 * K * b);
            for (j, &sj) in s.iter().enumerate() {
                let sj = _mm256_set1_pd(sj);
                lo = _mm256_sub_pd(lo, _mm256_mul_pd(_mm256_loadu_pd(zb.add(8 * j)), sj));
                hi = _mm256_sub_pd(hi, _mm256_mul_pd(_mm256_loadu_pd(zb.add(8 * j + 4)), sj));
            }
            _mm256_storeu_pd(dst, lo);
            _mm256_storeu_pd(dst.add(4), hi);
        }
    };
    let full = n / 8;
    for (b, (xb, yb)) in x.chunks_exact_mut(8).zip(y.chunks_exact(8)).enumerate() {
        block(b, yb.as_ptr(), xb.as_mut_ptr());
    }
    if full < blocks {
        let mut tail = [0.0f64; 8];
        let rest = n - 8 * full;
        tail[..rest].copy_from_slice(&y[8 * full..]);
        let t = tail.as_mut_ptr();
        block(full, t, t);
        x[8 * full..].copy_from_slice(&tail[..rest]);
    }
    let mut ok = true;
    if CHECK {
        for (v, sc) in x.iter().zip(&inv_scale[..n]) {
            ok &= (v * sc).abs() <= 1e12;
        }
    }
    ok
}

/// Each block of eight unknowns is kept in registers across all k columns,
/// subtracting column 0 first, as a scalar loop over the columns would.
#[inline(always)]
fn y_minus_z_times_body<const CHECK: bool>(x: &mut [f64], y: &[f64], z: &[f64], s: &[f64], n: usize, inv_scale: &[f64]) -> bool {
    let k = s.len();
    let (x, y) = (&mut x[..n], &y[..n]);
    let inv_scale = if CHECK { &inv_scale[..n] } else { inv_scale };
    let full = n / 8;
    let mut ok = true;
    for ((block, xb), yb) in z.chunks_exact(8 * k).zip(x.chunks_exact_mut(8)).zip(y.chunks_exact(8)) {
        let mut acc = [0.0f64; 8];
        acc.copy_from_slice(yb);
        for (zj, &sj) in block.chunks_exact(8).zip(s) {
            for l in 0..8 {
                acc[l] -= zj[l] * sj;
            }
        }
        xb.copy_from_slice(&acc);
    }
    if CHECK {
        for (v, sc) in x[..8 * full].iter().zip(&inv_scale[..8 * full]) {
            ok &= (v * sc).abs() <= 1e12;
        }
    }
    // The last n mod 8 unknowns: lane l of block `full`.
    for i in 8 * full..n {
        let mut v = y[i];
        for (j, &sj) in s.iter().enumerate() {
            v -= z[(full * k + j) * 8 + i % 8] * sj;
        }
        x[i] = v;
        if CHECK {
            ok &= (v * inv_scale[i]).abs() <= 1e12;
        }
    }
    ok
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn when_x_is_built_from_blocks_expect_every_body_identical_to_the_bit() {
        // Values of many magnitudes, zeros of both signs; n with and without
        // a partial last block; the divergence test failing and passing.
        let mut seed = 1u64;
        let mut value = |i: usize| {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            let m = (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5;
            [0.0, -0.0, m, m * 1e9, m * 1e-9][i % 5]
        };
        for n in [5, 8, 13, 252] {
            for k in 1..=9 {
                let y: Vec<f64> = (0..n).map(&mut value).collect();
                let s: Vec<f64> = (0..k).map(&mut value).collect();
                let mut z = vec![0.0; n.div_ceil(8) * 8 * k];
                for j in 0..k {
                    for i in 0..n {
                        z[((i / 8) * k + j) * 8 + i % 8] = value(i + j);
                    }
                }
                for inv in [1.0, 1e-3, 1e20] {
                    let inv_scale = vec![inv; n];
                    let (mut a, mut b) = (vec![f64::NAN; n], vec![f64::NAN; n]);
                    let ok_a = y_minus_z_times_body::<true>(&mut a, &y, &z, &s, n, &inv_scale);
                    let ok_b = y_minus_z_times::<true>(&mut b, &y, &z, &s, n, &inv_scale);
                    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                    assert_eq!((bits(&a), ok_a), (bits(&b), ok_b), "n {n}, k {k}");
                    y_minus_z_times::<false>(&mut b, &y, &z, &s, n, &inv_scale);
                    assert_eq!(bits(&a), bits(&b));
                }
            }
        }
    }
}
