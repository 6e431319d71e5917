//! The fast path's small dense kernels: the k×k capacitance solve, the
//! row products of the delta-form steps, and Z' laid out for x = y − Z'·u.

/// The place of row r, column j of a matrix with k columns stored as
/// [`for_row_dots`] reads it: in blocks of four rows, column-major within a
/// block (row 4b + l, column j at (b·k + j)·4 + l), rows past the end zero.
pub(super) fn block_index(r: usize, j: usize, k: usize) -> usize {
    ((r / 4) * k + j) * 4 + r % 4
}

/// The length of that storage for `rows` rows.
pub(super) fn blocks_len(rows: usize, k: usize) -> usize {
    rows.div_ceil(4) * 4 * k
}

/// f(r, Σ_j m_rj·v[j]) for every row r < `rows` of m (k = |v| columns, in
/// blocks of four rows, see [`block_index`]), each sum accumulated from −0.0
/// in j order as `Iterator::sum` does, so the values are those of one `sum`
/// per row to the bit. A block's four rows are independent chains that run
/// side by side in vector registers, each column one load of four values.
/// The common port counts get a body of fixed width (unrolled, no bounds
/// checks); the arithmetic is the same whatever the width.
#[inline(always)]
pub(super) fn for_row_dots(m: &[f64], rows: usize, v: &[f64], f: impl FnMut(usize, f64)) {
    match v.len() {
        2 => row_dots_fixed::<2>(m, rows, v, f),
        3 => row_dots_fixed::<3>(m, rows, v, f),
        4 => row_dots_fixed::<4>(m, rows, v, f),
        5 => row_dots_fixed::<5>(m, rows, v, f),
        6 => row_dots_fixed::<6>(m, rows, v, f),
        7 => row_dots_fixed::<7>(m, rows, v, f),
        8 => row_dots_fixed::<8>(m, rows, v, f),
        _ => row_dots_any(m, rows, v, f),
    }
}

#[inline(always)]
fn row_dots_fixed<const K: usize>(m: &[f64], rows: usize, v: &[f64], f: impl FnMut(usize, f64)) {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU supports AVX2, checked just above.
        return unsafe { row_dots_fixed_avx2::<K>(m, rows, v, f) };
    }
    row_dots_fixed_body::<K>(m, rows, v, f)
}

/// The body below with a block's four sums in one AVX register: each lane
/// runs the same operations in the same order as the scalar chain (separate
/// multiply and add, no fused multiply-add), so the sums are identical to the bit.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn row_dots_fixed_avx2<const K: usize>(m: &[f64], rows: usize, v: &[f64], mut f: impl FnMut(usize, f64)) {
    use std::arch::x86_64::{_mm256_add_pd, _mm256_loadu_pd, _mm256_mul_pd, _mm256_set1_pd, _mm256_storeu_pd};
    let v: &[f64; K] = v.try_into().expect("K columns");
    for (b, block) in m.chunks_exact(4 * K).enumerate() {
        let mut acc = _mm256_set1_pd(-0.0);
        for (j, &vj) in v.iter().enumerate() {
            // SAFETY: the block holds 4·K values, so 4j..4j + 4 is inside it.
            let col = _mm256_loadu_pd(block.as_ptr().add(4 * j));
            acc = _mm256_add_pd(acc, _mm256_mul_pd(col, _mm256_set1_pd(vj)));
        }
        let mut sums = [0.0f64; 4];
        // SAFETY: `sums` holds four values.
        _mm256_storeu_pd(sums.as_mut_ptr(), acc);
        for (l, &a) in sums.iter().enumerate() {
            if 4 * b + l < rows {
                f(4 * b + l, a);
            }
        }
    }
}

#[inline(always)]
fn row_dots_fixed_body<const K: usize>(m: &[f64], rows: usize, v: &[f64], mut f: impl FnMut(usize, f64)) {
    let v: &[f64; K] = v.try_into().expect("K columns");
    for (b, block) in m.chunks_exact(4 * K).enumerate() {
        let mut acc = [-0.0f64; 4];
        for j in 0..K {
            let col: &[f64; 4] = block[4 * j..4 * j + 4].try_into().expect("four rows");
            for (a, &z) in acc.iter_mut().zip(col) {
                *a += z * v[j];
            }
        }
        for (l, &a) in acc.iter().enumerate() {
            if 4 * b + l < rows {
                f(4 * b + l, a);
            }
        }
    }
}

#[inline(always)]
fn row_dots_any(m: &[f64], rows: usize, v: &[f64], mut f: impl FnMut(usize, f64)) {
    if v.is_empty() {
        (0..rows).for_each(|r| f(r, -0.0));
        return;
    }
    for (b, block) in m.chunks_exact(4 * v.len()).enumerate() {
        let mut acc = [-0.0f64; 4];
        for (col, &vj) in block.chunks_exact(4).zip(v) {
            let col: &[f64; 4] = col.try_into().expect("four rows");
            for (a, &z) in acc.iter_mut().zip(col) {
                *a += z * vj;
            }
        }
        for (l, &a) in acc.iter().enumerate() {
            if 4 * b + l < rows {
                f(4 * b + l, a);
            }
        }
    }
}

/// Copies Z' (column-major n × k) into blocks of eight rows: row 8b + l,
/// column j at (b·k + j)·8 + l, rows past n zero. The pass x = y − Z'·u then
/// reads each block's k·8 values in order, with no index arithmetic per column.
pub(super) fn z_in_blocks(blocks: &mut [f64], z: &[f64], n: usize, k: usize) {
    blocks.iter_mut().for_each(|v| *v = 0.0);
    for j in 0..k {
        for (i, &v) in z[j * n..(j + 1) * n].iter().enumerate() {
            blocks[((i / 8) * k + j) * 8 + i % 8] = v;
        }
    }
}

/// Solves the dense k×k system `m·s = w` (row-major m) in place by Gaussian
/// elimination with partial pivoting; false when a pivot vanishes.
#[inline(always)]
pub(super) fn dense_solve(m: &mut [f64], w: &mut [f64], k: usize) -> bool {
    let scale = m.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    for col in 0..k {
        let mut best = col;
        for r in col + 1..k {
            if m[r * k + col].abs() > m[best * k + col].abs() {
                best = r;
            }
        }
        if !(m[best * k + col].abs() > 1e-14 * scale) {
            return false;
        }
        if best != col {
            for j in 0..k {
                m.swap(col * k + j, best * k + j);
            }
            w.swap(col, best);
        }
        let d = m[col * k + col];
        for r in col + 1..k {
            let f = m[r * k + col] / d;
            if f != 0.0 {
                for j in col..k {
                    m[r * k + j] -= f * m[col * k + j];
                }
                w[r] -= f * w[col];
            }
        }
    }
    for col in (0..k).rev() {
        let mut v = w[col];
        for j in col + 1..k {
            v -= m[col * k + j] * w[j];
        }
        w[col] = v / m[col * k + col];
    }
    true
}


/// [`dense_solve`] for a fixed k, on an array: the same operations in the
/// same order (the row swap moves whole rows, as the element swaps do).
#[inline(always)]
pub(super) fn dense_solve_fixed<const K: usize>(m: &mut [[f64; K]; K], w: &mut [f64; K]) -> bool {
    let scale = m.iter().flatten().fold(0.0f64, |a, v| a.max(v.abs()));
    for col in 0..K {
        let mut best = col;
        for r in col + 1..K {
            if m[r][col].abs() > m[best][col].abs() {
                best = r;
            }
        }
        if !(m[best][col].abs() > 1e-14 * scale) {
            return false;
        }
        if best != col {
            m.swap(col, best);
            w.swap(col, best);
        }
        let pivot = m[col];
        let d = pivot[col];
        for r in col + 1..K {
            let f = m[r][col] / d;
            if f != 0.0 {
                for (mrj, &mcj) in m[r][col..].iter_mut().zip(&pivot[col..]) {
                    *mrj -= f * mcj;
                }
                w[r] -= f * w[col];
            }
        }
    }
    for col in (0..K).rev() {
        let mut v = w[col];
        for j in col + 1..K {
            v -= m[col][j] * w[j];
        }
        w[col] = v / m[col][col];
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Values of every magnitude and sign, and zeros of both signs.
    fn values(len: usize, seed: u64) -> Vec<f64> {
        let mut s = seed;
        (0..len)
            .map(|i| {
                s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                let mantissa = (s >> 11) as f64 / (1u64 << 53) as f64 - 0.5;
                match i % 7 {
                    0 => 0.0,
                    3 => -0.0,
                    _ => mantissa * 10f64.powi((s % 40) as i32 - 20),
                }
            })
            .collect()
    }

    fn check_row_dots<const K: usize>(rows: usize) {
        let dense = values(rows * K, 7 + rows as u64);
        let v = values(K, 11 * K as u64);
        let mut blocks = vec![0.0; blocks_len(rows, K)];
        for r in 0..rows {
            for j in 0..K {
                blocks[block_index(r, j, K)] = dense[r * K + j];
            }
        }
        let expected: Vec<u64> = (0..rows).map(|r| dense[r * K..(r + 1) * K].iter().zip(&v).map(|(a, b)| a * b).sum::<f64>().to_bits()).collect();
        let run = |f: &dyn Fn(&mut Vec<u64>)| {
            let mut got = vec![u64::MAX; rows];
            f(&mut got);
            assert_eq!(got, expected, "K = {K}, {rows} rows");
        };
        run(&|got| for_row_dots(&blocks, rows, &v, |r, s| got[r] = s.to_bits()));
        run(&|got| row_dots_fixed_body::<K>(&blocks, rows, &v, |r, s| got[r] = s.to_bits()));
        run(&|got| row_dots_any(&blocks, rows, &v, |r, s| got[r] = s.to_bits()));
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU supports AVX2, checked just above.
            run(&|got| unsafe { row_dots_fixed_avx2::<K>(&blocks, rows, &v, |r, s| got[r] = s.to_bits()) });
        }
    }

    #[test]
    fn when_rows_are_blocked_expect_each_dot_equal_to_its_sum_to_the_bit() {
        // Every body (fixed width scalar and AVX2, any width) against one
        // `Iterator::sum` per row, for row counts that fill a block and not.
        for rows in [1, 3, 4, 7, 10, 13] {
            check_row_dots::<2>(rows);
            check_row_dots::<3>(rows);
            check_row_dots::<5>(rows);
            check_row_dots::<7>(rows);
            check_row_dots::<8>(rows);
        }
    }
}
