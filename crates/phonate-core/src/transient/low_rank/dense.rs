//! The fast path's small dense kernels: the k×k capacitance solve, the
//! row products of the delta-form steps, and Z' laid out for x = y − Z'·u.

/// f(r, Σ_j m[r·k + j]·v[j]) for every row r of the row-major m (k = |v|
/// columns), each sum accumulated from −0.0 in j order as `Iterator::sum`
/// does, so the values are those of one `sum` per row to the bit; four rows
/// at a time, so their chains of dependent additions overlap. The common
/// port counts get a body of fixed width (unrolled, no bounds checks); the
/// arithmetic is the same whatever the width.
#[inline(always)]
pub(super) fn for_row_dots(m: &[f64], v: &[f64], f: impl FnMut(usize, f64)) {
    match v.len() {
        2 => row_dots_fixed::<2>(m, v, f),
        3 => row_dots_fixed::<3>(m, v, f),
        4 => row_dots_fixed::<4>(m, v, f),
        5 => row_dots_fixed::<5>(m, v, f),
        6 => row_dots_fixed::<6>(m, v, f),
        7 => row_dots_fixed::<7>(m, v, f),
        8 => row_dots_fixed::<8>(m, v, f),
        _ => row_dots_any(m, v, f),
    }
}

#[inline(always)]
fn row_dots_fixed<const K: usize>(m: &[f64], v: &[f64], mut f: impl FnMut(usize, f64)) {
    let v: &[f64; K] = v.try_into().expect("K columns");
    let mut blocks = m.chunks_exact(4 * K);
    let mut r = 0;
    for block in &mut blocks {
        let mut acc = [-0.0f64; 4];
        for (j, &vj) in v.iter().enumerate() {
            for (l, a) in acc.iter_mut().enumerate() {
                *a += block[l * K + j] * vj;
            }
        }
        for (l, &a) in acc.iter().enumerate() {
            f(r + l, a);
        }
        r += 4;
    }
    for row in blocks.remainder().chunks_exact(K) {
        let mut a = -0.0f64;
        for (&mj, &vj) in row.iter().zip(v) {
            a += mj * vj;
        }
        f(r, a);
        r += 1;
    }
}

#[inline(always)]
fn row_dots_any(m: &[f64], v: &[f64], mut f: impl FnMut(usize, f64)) {
    let k = v.len();
    let rows = m.len().checked_div(k).unwrap_or(0);
    let mut r = 0;
    while r + 4 <= rows {
        let mut acc = [-0.0f64; 4];
        for (j, &vj) in v.iter().enumerate() {
            for (l, a) in acc.iter_mut().enumerate() {
                *a += m[(r + l) * k + j] * vj;
            }
        }
        for (l, &a) in acc.iter().enumerate() {
            f(r + l, a);
        }
        r += 4;
    }
    for r in r..rows {
        f(r, m[r * k..(r + 1) * k].iter().zip(v).map(|(a, b)| a * b).sum::<f64>());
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
