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
    y_minus_z_times_body::<CHECK>(x, y, z, s, n, inv_scale)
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
