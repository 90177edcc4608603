//! Safe, bounds-checked matrix products over the `gemm` crate's kernels.

/// A read-only strided matrix view: element `(i, j)` is `data[i·rs + j·cs]`.
#[derive(Debug, Clone, Copy)]
pub struct MatRef<'a> {
    data: &'a [f32],
    rows: usize,
    cols: usize,
    rs: usize,
    cs: usize,
}

impl<'a> MatRef<'a> {
    /// A row-major `rows × cols` matrix over the first `rows·cols` values of `data`.
    ///
    /// # Panics
    /// If `data` is too short (a programming error in the fixed network code).
    pub fn rows(data: &'a [f32], rows: usize, cols: usize) -> Self {
        assert!(data.len() >= rows * cols, "matrix view out of bounds");
        Self {
            data,
            rows,
            cols,
            rs: cols,
            cs: 1,
        }
    }

    /// The transpose (no copy).
    pub fn t(self) -> Self {
        Self {
            data: self.data,
            rows: self.cols,
            cols: self.rows,
            rs: self.cs,
            cs: self.rs,
        }
    }
}

/// `dst = a·b` (or `dst += a·b` when `accumulate`), `dst` row-major `a.rows × b.cols`.
///
/// # Panics
/// On mismatched shapes or a short `dst` (programming errors in the fixed network code).
pub fn matmul(dst: &mut [f32], a: MatRef<'_>, b: MatRef<'_>, accumulate: bool) {
    let (m, k, n) = (a.rows, a.cols, b.cols);
    assert_eq!(k, b.rows, "inner dimensions differ");
    assert!(dst.len() >= m * n, "destination too short");
    if m == 0 || n == 0 {
        return;
    }
    if k == 0 {
        if !accumulate {
            dst[..m * n].fill(0.0);
        }
        return;
    }
    // gemm's f32 kernels work on blocks of 64 rows (AVX-512): a short, wide product (a batch of
    // a few samples through a big layer) runs about twice as fast as its transpose,
    // dstᵀ = bᵀ·aᵀ, written straight into `dst` through swapped strides.
    if m < 64 && n > m {
        raw(n, m, k, dst, 1, n, accumulate, b.t(), a.t());
    } else {
        raw(m, n, k, dst, n, 1, accumulate, a, b);
    }
}

/// `dst[i·rs + j·cs] (+)= Σ_p a(i, p)·b(p, j)` for an `m × n` result.
#[allow(clippy::too_many_arguments)]
fn raw(
    m: usize,
    n: usize,
    k: usize,
    dst: &mut [f32],
    rs: usize,
    cs: usize,
    accumulate: bool,
    a: MatRef<'_>,
    b: MatRef<'_>,
) {
    debug_assert!((m - 1) * rs + (n - 1) * cs < dst.len());
    // SAFETY: every element gemm reads or writes lies inside the borrowed slices: the views'
    // constructors checked `rows·cols <= len` for their row-major layout, transposition only
    // swaps strides, and the callers above pass destination strides (`n, 1` or `1, n` for an
    // `m × n` or `n × m` result) that stay within the `m·n` values `matmul` checked. The
    // destination does not alias the inputs (it is a distinct `&mut`).
    #[allow(unsafe_code)]
    unsafe {
        gemm::gemm(
            m,
            n,
            k,
            dst.as_mut_ptr(),
            cs as isize,
            rs as isize,
            accumulate,
            a.data.as_ptr(),
            a.cs as isize,
            a.rs as isize,
            b.data.as_ptr(),
            b.cs as isize,
            b.rs as isize,
            1.0,
            1.0,
            false,
            false,
            false,
            gemm::Parallelism::None,
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn naive(a: &[f32], b: &[f32], m: usize, k: usize, n: usize) -> Vec<f32> {
        let mut c = vec![0.0; m * n];
        for i in 0..m {
            for j in 0..n {
                for p in 0..k {
                    c[i * n + j] += a[i * k + p] * b[p * n + j];
                }
            }
        }
        c
    }

    #[test]
    fn short_wide_products_match_a_naive_loop() {
        let (m, k, n) = (3, 9, 70);
        let a: Vec<f32> = (0..m * k).map(|i| (i as f32 * 0.21).sin()).collect();
        let b: Vec<f32> = (0..k * n).map(|i| (i as f32 * 0.13).cos()).collect();
        let want = naive(&a, &b, m, k, n);
        let mut c = vec![0.5; m * n];
        matmul(&mut c, MatRef::rows(&a, m, k), MatRef::rows(&b, k, n), true);
        for (x, y) in c.iter().zip(&want) {
            assert!((x - 0.5 - y).abs() < 1e-5);
        }
    }

    #[test]
    fn products_and_transposes_match_a_naive_loop() {
        let (m, k, n) = (5, 7, 3);
        let a: Vec<f32> = (0..m * k).map(|i| (i as f32 * 0.37).sin()).collect();
        let b: Vec<f32> = (0..k * n).map(|i| (i as f32 * 0.11).cos()).collect();
        let want = naive(&a, &b, m, k, n);
        let mut c = vec![0.0; m * n];
        matmul(
            &mut c,
            MatRef::rows(&a, m, k),
            MatRef::rows(&b, k, n),
            false,
        );
        for (x, y) in c.iter().zip(&want) {
            assert!((x - y).abs() < 1e-5);
        }
        // (bᵀ aᵀ)ᵀ = a b, with both operands given transposed.
        let at: Vec<f32> = (0..k * m).map(|i| a[(i % m) * k + i / m]).collect();
        let mut c2 = vec![1.0; m * n];
        matmul(
            &mut c2,
            MatRef::rows(&at, k, m).t(),
            MatRef::rows(&b, k, n),
            true,
        );
        for (x, y) in c2.iter().zip(&want) {
            assert!((x - 1.0 - y).abs() < 1e-5);
        }
    }
}
