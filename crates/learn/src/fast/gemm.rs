//! Row-major single-precision GEMM on `matrixmultiply`, with transposes expressed as strides.

/// `c[m, n] = alpha * op(a) * op(b) + beta * c`, all row-major.
///
/// `a` is `[m, k]`, or `[k, m]` read transposed when `a_t`; `b` is `[k, n]`, or `[n, k]` read
/// transposed when `b_t`. Panics if a slice is too short (a programming error, never user input).
#[allow(clippy::too_many_arguments)]
#[inline]
pub(crate) fn gemm(
    m: usize,
    k: usize,
    n: usize,
    alpha: f32,
    a: &[f32],
    a_t: bool,
    b: &[f32],
    b_t: bool,
    beta: f32,
    c: &mut [f32],
) {
    assert!(a.len() >= m * k, "gemm: a has {} values, needs {}", a.len(), m * k);
    assert!(b.len() >= k * n, "gemm: b has {} values, needs {}", b.len(), k * n);
    assert!(c.len() >= m * n, "gemm: c has {} values, needs {}", c.len(), m * n);
    // The critic's 1-wide output layer: matrixmultiply runs these at a few GFLOP/s (packing a
    // whole operand for one column), so they get plain vectorisable loops.
    if n == 1 && !b_t {
        if a_t {
            gemv_t(m, k, alpha, a, b, beta, c);
        } else {
            gemv(m, k, alpha, a, b, beta, c);
        }
        return;
    }
    if k == 1 {
        outer(m, n, alpha, a, b, beta, c);
        return;
    }
    let (rsa, csa) = if a_t { (1, m as isize) } else { (k as isize, 1) };
    let (rsb, csb) = if b_t { (1, k as isize) } else { (n as isize, 1) };
    // SAFETY: the asserts above guarantee every index the strides reach is inside the slices;
    // `c` is a unique borrow, so it does not alias `a` or `b`.
    unsafe {
        matrixmultiply::sgemm(
            m,
            k,
            n,
            alpha,
            a.as_ptr(),
            rsa,
            csa,
            b.as_ptr(),
            rsb,
            csb,
            beta,
            c.as_mut_ptr(),
            n as isize,
            1,
        );
    }
}

/// `c[i] = alpha * dot(a[i, :], x) + beta * c[i]`, `a: [m, k]`.
fn gemv(m: usize, k: usize, alpha: f32, a: &[f32], x: &[f32], beta: f32, c: &mut [f32]) {
    for (ci, row) in c[..m].iter_mut().zip(a.chunks_exact(k)) {
        let d = dot(row, &x[..k]);
        *ci = if beta == 0.0 { alpha * d } else { alpha * d + beta * *ci };
    }
}

/// `c[p] = alpha * sum_r a[r, p] x[r] + beta * c[p]`, `a: [k, m]` read transposed.
fn gemv_t(m: usize, k: usize, alpha: f32, a: &[f32], x: &[f32], beta: f32, c: &mut [f32]) {
    let c = &mut c[..m];
    if beta == 0.0 {
        c.fill(0.0);
    } else {
        c.iter_mut().for_each(|v| *v *= beta);
    }
    for (row, &xr) in a.chunks_exact(m).take(k).zip(x) {
        let s = alpha * xr;
        c.iter_mut().zip(row).for_each(|(v, &a)| *v += s * a);
    }
}

/// `c[i, j] = alpha * a[i] b[j] + beta * c[i, j]` (a rank-one product, `k = 1`).
fn outer(m: usize, n: usize, alpha: f32, a: &[f32], b: &[f32], beta: f32, c: &mut [f32]) {
    for (row, &ai) in c.chunks_exact_mut(n).take(m).zip(a) {
        let s = alpha * ai;
        if beta == 0.0 {
            row.iter_mut().zip(&b[..n]).for_each(|(v, &bj)| *v = s * bj);
        } else {
            row.iter_mut().zip(&b[..n]).for_each(|(v, &bj)| *v = s * bj + beta * *v);
        }
    }
}

/// A dot product with 16 independent partial sums, so that it vectorises without reordering
/// rules being broken (the order is fixed, hence deterministic).
#[inline]
fn dot(a: &[f32], b: &[f32]) -> f32 {
    let mut acc = [0.0f32; 16];
    let (ca, cb) = (a.chunks_exact(16), b.chunks_exact(16));
    let (ra, rb) = (ca.remainder(), cb.remainder());
    for (x, y) in ca.zip(cb) {
        for l in 0..16 {
            acc[l] += x[l] * y[l];
        }
    }
    let mut tail = 0.0;
    for (x, y) in ra.iter().zip(rb) {
        tail += x * y;
    }
    acc.iter().sum::<f32>() + tail
}

#[cfg(test)]
mod tests {
    use super::gemm;

    /// Naive reference.
    fn reference(m: usize, k: usize, n: usize, a: &[f32], a_t: bool, b: &[f32], b_t: bool) -> Vec<f32> {
        let mut c = vec![0.0f32; m * n];
        for i in 0..m {
            for j in 0..n {
                let mut s = 0.0f64;
                for p in 0..k {
                    let av = if a_t { a[p * m + i] } else { a[i * k + p] };
                    let bv = if b_t { b[j * k + p] } else { b[p * n + j] };
                    s += (av * bv) as f64;
                }
                c[i * n + j] = s as f32;
            }
        }
        c
    }

    #[test]
    fn all_paths_match_the_naive_product() {
        for &(m, k, n) in &[(7, 5, 3), (33, 40, 1), (40, 33, 1), (9, 1, 17), (1, 50, 1), (5, 1, 1)] {
            for &(a_t, b_t) in &[(false, false), (true, false), (false, true), (true, true)] {
                let a: Vec<f32> = (0..m * k).map(|i| ((i * 7919) % 13) as f32 / 13.0 - 0.5).collect();
                let b: Vec<f32> = (0..k * n).map(|i| ((i * 104729) % 11) as f32 / 11.0 - 0.5).collect();
                let want = reference(m, k, n, &a, a_t, &b, b_t);
                let mut c = vec![1.0f32; m * n];
                gemm(m, k, n, 2.0, &a, a_t, &b, b_t, 0.5, &mut c);
                for (got, w) in c.iter().zip(&want) {
                    assert!(
                        (got - (2.0 * w + 0.5)).abs() < 1e-4,
                        "{m}x{k}x{n} a_t={a_t} b_t={b_t}: {got} vs {}",
                        2.0 * w + 0.5
                    );
                }
            }
        }
    }
}
