//! Single-precision matrix products through the `gemm` crate: its AVX-512 kernels where the
//! CPU has them (chosen at run time, with the `x86-v4` feature), AVX2 + FMA or scalar
//! otherwise.

/// A strided matrix view over a slice: element `(i, j)` is `data[i * rs + j * cs]`.
#[derive(Clone, Copy)]
pub(crate) struct Mat<'a> {
    pub data: &'a [f32],
    pub rows: usize,
    pub cols: usize,
    pub rs: usize,
    pub cs: usize,
}

impl<'a> Mat<'a> {
    /// A row-major `rows x cols` matrix at the start of `data`.
    pub fn new(data: &'a [f32], rows: usize, cols: usize) -> Self {
        Self {
            data,
            rows,
            cols,
            rs: cols,
            cs: 1,
        }
    }

    /// The transpose (a view, nothing is copied).
    pub fn t(self) -> Self {
        Self {
            data: self.data,
            rows: self.cols,
            cols: self.rows,
            rs: self.cs,
            cs: self.rs,
        }
    }

    fn last(&self) -> usize {
        if self.rows == 0 || self.cols == 0 {
            0
        } else {
            (self.rows - 1) * self.rs + (self.cols - 1) * self.cs + 1
        }
    }
}

/// `dst = (accumulate ? dst : 0) + scale * a * b`, with `dst` row-major `a.rows x b.cols`
/// with leading dimension `ld`.
///
/// Panics if the shapes disagree or a view runs past its slice: every caller is internal
/// and sizes its buffers from the same configuration, so this is a bug check, not input
/// validation.
pub(crate) fn matmul(
    dst: &mut [f32],
    ld: usize,
    a: Mat<'_>,
    b: Mat<'_>,
    scale: f32,
    accumulate: bool,
) {
    assert_eq!(a.cols, b.rows, "inner dimensions");
    let (m, n, k) = (a.rows, b.cols, a.cols);
    if m == 0 || n == 0 {
        return;
    }
    assert!(
        ld >= n && (m - 1) * ld + n <= dst.len(),
        "destination too small"
    );
    assert!(
        a.last() <= a.data.len() && b.last() <= b.data.len(),
        "operand too small"
    );
    if k == 0 {
        if !accumulate {
            for i in 0..m {
                dst[i * ld..i * ld + n].fill(0.0);
            }
        }
        return;
    }
    // SAFETY: the asserts above keep every index the kernel touches inside the slices;
    // `dst` is exclusively borrowed and cannot alias `a` or `b`.
    unsafe {
        gemm::gemm(
            m,
            n,
            k,
            dst.as_mut_ptr(),
            1,
            ld as isize,
            accumulate,
            a.data.as_ptr(),
            a.cs as isize,
            a.rs as isize,
            b.data.as_ptr(),
            b.cs as isize,
            b.rs as isize,
            1.0,
            scale,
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

    fn naive(a: Mat<'_>, b: Mat<'_>) -> Vec<f32> {
        let mut out = vec![0.0; a.rows * b.cols];
        for i in 0..a.rows {
            for j in 0..b.cols {
                let mut s = 0.0;
                for l in 0..a.cols {
                    s += a.data[i * a.rs + l * a.cs] * b.data[l * b.rs + j * b.cs];
                }
                out[i * b.cols + j] = s;
            }
        }
        out
    }

    #[test]
    fn matches_naive_with_transposes_and_accumulation() {
        let a: Vec<f32> = (0..35).map(|i| (i as f32 * 0.37).sin()).collect();
        let b: Vec<f32> = (0..63).map(|i| (i as f32 * 0.11).cos()).collect();
        let am = Mat::new(&a, 5, 7);
        let bm = Mat::new(&b, 7, 9);
        let mut dst = vec![1.0; 45];
        matmul(&mut dst, 9, am, bm, 2.0, true);
        let want = naive(am, bm);
        for (d, w) in dst.iter().zip(&want) {
            assert!((d - (1.0 + 2.0 * w)).abs() < 1e-5);
        }
        // (b^T a^T) = (a b)^T.
        let mut t = vec![0.0; 45];
        matmul(&mut t, 5, bm.t(), am.t(), 1.0, false);
        for i in 0..5 {
            for j in 0..9 {
                assert!((t[j * 5 + i] - want[i * 9 + j]).abs() < 1e-5);
            }
        }
    }
}
