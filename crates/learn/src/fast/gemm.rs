//! Row-major single-precision GEMM, with transposes expressed as strides.
//!
//! `C = op(A) op(B)` (alpha 1, beta 0, every call of the fast path) runs on its own AVX-512
//! kernel where the CPU has AVX-512 ([`avx512`]), and on `matrixmultiply` otherwise. The kernel
//! gives `matrixmultiply`'s AVX-512 results to the bit: each element is one sequential FMA chain
//! over `k` within blocks of 256 (`matrixmultiply`'s `kc`), the blocks' sums added in order. It
//! reads the operands in place instead of packing them (the packing was a quarter of stage 1's
//! time: the conv layers' products have a short side of 17-32 and long operands read across their
//! rows). Its vector lanes run along one side of the result: along `n` (`C = A B`), or along
//! `m` (`C^T = B^T A^T`, transposed back), whichever a count of FMA vectors and copied values
//! finds cheaper; the narrow products (the actor's 7 outputs, a conv layer's 17-32 channels) get
//! their lanes along the long side.

/// `c[m, n] = alpha * op(a) * op(b) + beta * c`, all row-major.
///
/// `a` is `[m, k]`, or `[k, m]` read transposed when `a_t`; `b` is `[k, n]`, or `[n, k]` read
/// transposed when `b_t`. Panics if a slice is too short (a programming error, never user input).
#[allow(clippy::too_many_arguments)]
#[inline]
pub fn gemm(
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
    check(m, k, n, a, b, c);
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
    #[cfg(target_arch = "x86_64")]
    if alpha == 1.0 && beta == 0.0 && m > 0 && n > 0 && k > 0 && avx512::available() {
        // SAFETY: AVX-512F is present; `check` bounds every index the kernel reads or
        // writes inside the slices, and `c` does not alias `a` or `b`.
        unsafe { avx512::product(m, k, n, a, a_t, b, b_t, c) };
        return;
    }
    matrixmultiply_gemm(m, k, n, alpha, a, a_t, b, b_t, beta, c);
}

/// [`gemm`] on `matrixmultiply` alone, whatever the CPU: the path without AVX-512, and the
/// reference the kernel's bits are tested and timed against (`gemm_shapes`). Panics as [`gemm`].
#[allow(clippy::too_many_arguments)]
pub fn matrixmultiply_gemm(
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
    check(m, k, n, a, b, c);
    let (rsa, csa) = if a_t { (1, m as isize) } else { (k as isize, 1) };
    let (rsb, csb) = if b_t { (1, k as isize) } else { (n as isize, 1) };
    // SAFETY: `check` guarantees every index the strides reach is inside the slices; `c` is a
    // unique borrow, so it does not alias `a` or `b`.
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

/// The operands' lengths against the shape (a programming error when short, never user input).
fn check(m: usize, k: usize, n: usize, a: &[f32], b: &[f32], c: &[f32]) {
    assert!(a.len() >= m * k, "gemm: a has {} values, needs {}", a.len(), m * k);
    assert!(b.len() >= k * n, "gemm: b has {} values, needs {}", b.len(), k * n);
    assert!(c.len() >= m * n, "gemm: c has {} values, needs {}", c.len(), m * n);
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

/// `C = op(A) op(B)` on AVX-512 without packing, bit for bit `matrixmultiply`'s AVX-512 kernel
/// at alpha 1 and beta 0 (see the module's header).
#[cfg(target_arch = "x86_64")]
mod avx512 {
    use std::arch::x86_64::*;
    use std::cell::RefCell;

    /// `matrixmultiply`'s `kc` for `f32` (its `S_KC`): the length of each FMA chain.
    pub(super) const KC: usize = 256;

    /// What one copied value costs against one FMA vector, in [`product`]'s choice.
    const COPY: usize = 2;

    thread_local! {
        /// Scratch for a transposed operand and a transposed result (grown, never shrunk).
        static SCRATCH: RefCell<(Vec<f32>, Vec<f32>)> = const { RefCell::new((Vec::new(), Vec::new())) };
    }

    pub(super) fn available() -> bool {
        std::arch::is_x86_feature_detected!("avx512f")
    }

    /// `c[m, n] = op(a) op(b)`, the operands as in [`super::gemm`].
    ///
    /// # Safety
    /// AVX-512F must be available; `a`, `b` and `c` must hold `m k`, `k n` and `m n` values.
    #[allow(clippy::too_many_arguments)]
    pub(super) unsafe fn product(
        m: usize,
        k: usize,
        n: usize,
        a: &[f32],
        a_t: bool,
        b: &[f32],
        b_t: bool,
        c: &mut [f32],
    ) {
        // The kernel's vector lanes run along the columns of its result, whose right operand it
        // reads along its rows. Lanes along j (c = A B) need B read along j: b itself, or b
        // transposed when b_t. Lanes along i (c^T = B^T A^T, then transposed into c) need A read
        // along i: a itself when a_t, else a transposed. Each costs its FMA vectors (idle lanes
        // of a last partial vector included) and its copies: the cheaper one runs.
        let vectors = |x: usize| x.div_ceil(16);
        let cost_j = m * k * vectors(n) + if b_t { COPY * k * n } else { 0 };
        let cost_i = n * k * vectors(m) + COPY * (if a_t { 0 } else { m * k } + m * n);
        let (rsa, csa) = if a_t { (1, m) } else { (k, 1) };
        let (rsb, csb) = if b_t { (1, k) } else { (n, 1) };
        SCRATCH.with_borrow_mut(|(t, ct)| {
            if cost_j <= cost_i {
                let right: &[f32] = if b_t {
                    transpose(b, n, k, t);
                    t
                } else {
                    b
                };
                // SAFETY: right is [k, n] row-major, c [m, n]
                unsafe {
                    let o = Operands {
                        a: a.as_ptr(),
                        rsa,
                        csa,
                        b: right.as_ptr(),
                        ldb: n,
                        c: c.as_mut_ptr(),
                        ldc: n,
                    };
                    nn(m, k, n, o)
                };
            } else {
                let right: &[f32] = if a_t {
                    a
                } else {
                    transpose(a, m, k, t);
                    t
                };
                ct.resize(n * m, 0.0);
                // SAFETY: B^T[j, p] is b at j rsb + p csb, right is [k, m] row-major, ct [n, m]
                unsafe {
                    let o = Operands {
                        a: b.as_ptr(),
                        rsa: csb,
                        csa: rsb,
                        b: right.as_ptr(),
                        ldb: m,
                        c: ct.as_mut_ptr(),
                        ldc: m,
                    };
                    nn(n, k, m, o)
                };
                for (i, row) in c.chunks_exact_mut(n).take(m).enumerate() {
                    for (j, v) in row.iter_mut().enumerate() {
                        *v = ct[j * m + i];
                    }
                }
            }
        });
    }

    /// `dst[c, r] = src[r, c]` for a row-major `[rows, cols]` source.
    fn transpose(src: &[f32], rows: usize, cols: usize, dst: &mut Vec<f32>) {
        dst.resize(rows * cols, 0.0);
        const B: usize = 16;
        for r0 in (0..rows).step_by(B) {
            for c0 in (0..cols).step_by(B) {
                for r in r0..(r0 + B).min(rows) {
                    for c in c0..(c0 + B).min(cols) {
                        dst[c * rows + r] = src[r * cols + c];
                    }
                }
            }
        }
    }

    /// Lanes `j0 + 16 v ..` below `n` of each of `V` vectors.
    #[inline(always)]
    fn masks<const V: usize>(j0: usize, n: usize) -> [__mmask16; V] {
        std::array::from_fn(|v| {
            let left = n.saturating_sub(j0 + 16 * v).min(16);
            ((1u32 << left) - 1) as __mmask16
        })
    }

    /// The operands of one product `c = A B`: `A[i, p]` at `a[i rsa + p csa]`, `B` row-major
    /// with row stride `ldb`, `c` with row stride `ldc`.
    #[derive(Clone, Copy)]
    struct Operands {
        a: *const f32,
        rsa: usize,
        csa: usize,
        b: *const f32,
        ldb: usize,
        c: *mut f32,
        ldc: usize,
    }

    impl Operands {
        /// The same product from row `i`, depth `p` and column `j` on.
        ///
        /// # Safety
        /// Those offsets inside the operands' allocations.
        unsafe fn at(self, i: usize, p: usize, j: usize) -> Self {
            // SAFETY: as the caller's
            unsafe {
                Operands {
                    a: self.a.add(i * self.rsa + p * self.csa),
                    b: self.b.add(p * self.ldb + j),
                    c: self.c.add(i * self.ldc + j),
                    ..self
                }
            }
        }
    }

    /// `c = A B` for `[m, k]` times `[k, n]`.
    ///
    /// # Safety
    /// AVX-512F; every index of `o` the shape reaches inside its allocation.
    #[target_feature(enable = "avx512f")]
    unsafe fn nn(m: usize, k: usize, n: usize, o: Operands) {
        // SAFETY: as the caller's, for each
        unsafe {
            match n.div_ceil(16) {
                1 => panels::<1, 14>(m, k, n, o),
                2 => panels::<2, 12>(m, k, n, o),
                3 => panels::<3, 8>(m, k, n, o),
                _ => panels::<4, 6>(m, k, n, o),
            }
        }
    }

    /// [`nn`] in column panels of `16 V` (the last one as narrow as its columns allow) and row
    /// groups of `R`, per block of [`KC`] along `k`.
    #[target_feature(enable = "avx512f")]
    unsafe fn panels<const V: usize, const R: usize>(m: usize, k: usize, n: usize, o: Operands) {
        for p0 in (0..k).step_by(KC) {
            let kc = (k - p0).min(KC);
            let first = p0 == 0;
            for j0 in (0..n).step_by(16 * V) {
                // SAFETY: depth p0..p0 + kc and columns j0.. (masked to n) are inside; as the
                // caller's for the rest
                unsafe {
                    let o = o.at(0, p0, j0);
                    match (n - j0).div_ceil(16).min(V) {
                        1 => rows::<R, 1>(m, kc, o, &masks(j0, n), first),
                        2 => rows::<R, 2>(m, kc, o, &masks(j0, n), first),
                        3 => rows::<R, 3>(m, kc, o, &masks(j0, n), first),
                        _ => rows::<R, 4>(m, kc, o, &masks(j0, n), first),
                    }
                }
            }
        }
    }

    /// One column panel of one block of `k` (`o` from its first row, depth and column): its
    /// `m` rows in groups of `R` (then 4, 2, 1), `V` vectors wide, masked by `mk`.
    ///
    /// # Safety
    /// AVX-512F; the panel's rows, its block and its unmasked columns inside their operands.
    #[target_feature(enable = "avx512f")]
    unsafe fn rows<const R: usize, const V: usize>(m: usize, kc: usize, o: Operands, mk: &[__mmask16; V], first: bool) {
        let mut i0 = 0;
        while i0 < m {
            let rows = m - i0;
            // SAFETY: rows i0.. are inside a and c; as the caller's for the rest
            let step = unsafe {
                let o = o.at(i0, 0, 0);
                if rows >= R {
                    tile::<R, V>(kc, o, mk, first);
                    R
                } else if rows >= 4 {
                    tile::<4, V>(kc, o, mk, first);
                    4
                } else if rows >= 2 {
                    tile::<2, V>(kc, o, mk, first);
                    2
                } else {
                    tile::<1, V>(kc, o, mk, first);
                    1
                }
            };
            i0 += step;
        }
    }

    /// One `R x 16 V` tile over `kc` steps of `k`: one FMA chain per element from zero, then
    /// stored (`first` block) or added to `c`.
    #[inline]
    #[target_feature(enable = "avx512f")]
    unsafe fn tile<const R: usize, const V: usize>(kc: usize, o: Operands, mk: &[__mmask16; V], first: bool) {
        let Operands {
            a,
            rsa,
            csa,
            b,
            ldb,
            c,
            ldc,
        } = o;
        let mut acc = [[_mm512_setzero_ps(); V]; R];
        for p in 0..kc {
            // SAFETY: masked-off lanes are not read; the others are inside `b` and `a`
            unsafe {
                let row = b.add(p * ldb);
                let bv: [__m512; V] = std::array::from_fn(|v| _mm512_maskz_loadu_ps(mk[v], row.add(16 * v)));
                for (r, acc_r) in acc.iter_mut().enumerate() {
                    let av = _mm512_set1_ps(*a.add(r * rsa + p * csa));
                    for v in 0..V {
                        acc_r[v] = _mm512_fmadd_ps(av, bv[v], acc_r[v]);
                    }
                }
            }
        }
        for (r, acc_r) in acc.iter().enumerate() {
            for v in 0..V {
                // SAFETY: masked-off lanes are neither read nor written
                unsafe {
                    let cp = c.add(r * ldc + 16 * v);
                    let out = if first {
                        acc_r[v]
                    } else {
                        _mm512_add_ps(_mm512_maskz_loadu_ps(mk[v], cp), acc_r[v])
                    };
                    _mm512_mask_storeu_ps(cp, mk[v], out);
                }
            }
        }
    }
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

    /// `matrixmultiply` itself on the same operands (the path [`gemm`] takes without AVX-512).
    fn matrixmultiply(m: usize, k: usize, n: usize, a: &[f32], a_t: bool, b: &[f32], b_t: bool) -> Vec<f32> {
        let mut c = vec![f32::NAN; m * n];
        super::matrixmultiply_gemm(m, k, n, 1.0, a, a_t, b, b_t, 0.0, &mut c);
        c
    }

    /// The product gives `matrixmultiply`'s bits (on a CPU with AVX-512 this checks the
    /// unpacked kernel against `matrixmultiply`'s AVX-512 one; elsewhere both are
    /// `matrixmultiply`): the shapes of the conv and MLP layers, chains longer than one block of
    /// 256, and seeded random shapes with every transpose.
    #[test]
    fn the_product_has_matrixmultiplys_bits() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let mut shapes = vec![
            (17, 50, 3136),
            (32, 153, 2304),
            (32, 288, 1600),
            (17, 3136, 50),
            (32, 2304, 153),
            (32, 1600, 288),
            (153, 32, 2304),
            (288, 32, 1600),
            (64, 400, 300),
            (400, 64, 300),
            (64, 300, 400),
            (1, 300, 3),
            (3, 513, 17),
            (16, 256, 16),
            (15, 257, 33),
        ];
        for _ in 0..60 {
            shapes.push((
                rng.random_range(1..40),
                rng.random_range(2..700),
                rng.random_range(2..90),
            ));
        }
        for &(m, k, n) in &shapes {
            for &(a_t, b_t) in &[(false, false), (true, false), (false, true), (true, true)] {
                let a: Vec<f32> = (0..m * k).map(|_| rng.random_range(-1.0f32..1.0)).collect();
                let b: Vec<f32> = (0..k * n).map(|_| rng.random_range(-1.0f32..1.0)).collect();
                let want = matrixmultiply(m, k, n, &a, a_t, &b, b_t);
                let mut c = vec![f32::NAN; m * n];
                gemm(m, k, n, 1.0, &a, a_t, &b, b_t, 0.0, &mut c);
                let same = c.iter().zip(&want).all(|(x, y)| x.to_bits() == y.to_bits());
                assert!(same, "{m}x{k}x{n} a_t={a_t} b_t={b_t}: not matrixmultiply's bits");
            }
        }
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
