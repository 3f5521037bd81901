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

/// Rows of `x` that [`affine_few`] takes at a time.
const FEW_ROWS: usize = 4;

/// `y (s x out) = x (s x inp) W^T + b` with `W (out x inp)` and `y` row-major: every row
/// of `W` is read once per [`FEW_ROWS`] rows of `x`, in place, where [`matmul`] would
/// first pack all of `W` (1.2 MB for Fc1, more than the product itself costs for a few
/// samples). Each output is the same sum whichever rows share its pass.
///
/// Panics if a slice is shorter than the shapes say (an internal bug check).
pub(crate) fn affine_few(
    y: &mut [f32],
    x: &[f32],
    w: &[f32],
    b: &[f32],
    s: usize,
    inp: usize,
    out: usize,
) {
    assert!(
        y.len() >= s * out && x.len() >= s * inp && w.len() >= out * inp && b.len() >= out,
        "operand too small"
    );
    #[cfg(target_arch = "x86_64")]
    if !super::simd::portable_kernels()
        && std::is_x86_feature_detected!("avx2")
        && std::is_x86_feature_detected!("fma")
    {
        // SAFETY: the features are present; the assert above bounds every access.
        unsafe { avx2::affine(y, x, w, b, s, inp, out) };
        return;
    }
    few_portable(y, x, w, b, s, inp, out);
}

/// [`affine_few`] without intrinsics, on `s` rows.
fn few_portable(y: &mut [f32], x: &[f32], w: &[f32], b: &[f32], s: usize, inp: usize, out: usize) {
    for r in 0..s {
        let xr = &x[r * inp..(r + 1) * inp];
        for (o, yv) in y[r * out..(r + 1) * out].iter_mut().enumerate() {
            let wr = &w[o * inp..(o + 1) * inp];
            let mut acc = [0f32; 8];
            let (xc, wc) = (xr.chunks_exact(8), wr.chunks_exact(8));
            let tail: f32 = xc
                .remainder()
                .iter()
                .zip(wc.remainder())
                .map(|(a, c)| a * c)
                .sum();
            for (a, c) in xc.zip(wc) {
                for l in 0..8 {
                    acc[l] += a[l] * c[l];
                }
            }
            *yv = acc.iter().sum::<f32>() + tail + b[o];
        }
    }
}

#[cfg(target_arch = "x86_64")]
mod avx2 {
    //! [`super::affine_few`] in 8-lane registers: two rows of `W` against `NS` rows of `x`
    //! per pass (2 NS accumulators).
    use std::arch::x86_64::*;

    #[target_feature(enable = "avx2,fma")]
    #[inline]
    unsafe fn hsum(v: __m256) -> f32 {
        let mut l = [0f32; 8];
        // SAFETY: `l` holds 8 values.
        unsafe { _mm256_storeu_ps(l.as_mut_ptr(), v) };
        l.iter().sum()
    }

    /// Outputs `o..o + NO` for the `NS` rows.
    #[target_feature(enable = "avx2,fma")]
    #[allow(clippy::too_many_arguments, clippy::needless_range_loop)]
    unsafe fn block<const NS: usize, const NO: usize>(
        y: &mut [f32],
        x: &[f32],
        w: &[f32],
        b: &[f32],
        inp: usize,
        out: usize,
        o: usize,
    ) {
        let n8 = inp / 8 * 8;
        let mut acc = [[_mm256_setzero_ps(); NO]; NS];
        for i in (0..n8).step_by(8) {
            // SAFETY (this function): the caller bounds rows `o..o + NO` of `w` and the
            // `NS` rows of `x`, `y`; `i + 8 <= inp`.
            let wv: [__m256; NO] = std::array::from_fn(|j| unsafe {
                _mm256_loadu_ps(w.as_ptr().add((o + j) * inp + i))
            });
            for k in 0..NS {
                let xv = unsafe { _mm256_loadu_ps(x.as_ptr().add(k * inp + i)) };
                for j in 0..NO {
                    acc[k][j] = _mm256_fmadd_ps(xv, wv[j], acc[k][j]);
                }
            }
        }
        for k in 0..NS {
            for j in 0..NO {
                let mut t = unsafe { hsum(acc[k][j]) };
                for i in n8..inp {
                    t = x[k * inp + i].mul_add(w[(o + j) * inp + i], t);
                }
                y[k * out + o + j] = t + b[o + j];
            }
        }
    }

    /// [`super::affine_few`], [`super::FEW_ROWS`] rows of `x` at a time.
    #[target_feature(enable = "avx2,fma")]
    pub(super) unsafe fn affine(
        y: &mut [f32],
        x: &[f32],
        w: &[f32],
        b: &[f32],
        s: usize,
        inp: usize,
        out: usize,
    ) {
        for r0 in (0..s).step_by(super::FEW_ROWS) {
            let n = (s - r0).min(super::FEW_ROWS);
            let (y, x) = (&mut y[r0 * out..], &x[r0 * inp..]);
            // SAFETY: features as for this function; the caller bounds the `s` rows.
            unsafe {
                match n {
                    4 => few::<4>(y, x, w, b, inp, out),
                    3 => few::<3>(y, x, w, b, inp, out),
                    2 => few::<2>(y, x, w, b, inp, out),
                    _ => few::<1>(y, x, w, b, inp, out),
                }
            }
        }
    }

    /// All `out` outputs for `NS` rows of `x`.
    #[target_feature(enable = "avx2,fma")]
    unsafe fn few<const NS: usize>(
        y: &mut [f32],
        x: &[f32],
        w: &[f32],
        b: &[f32],
        inp: usize,
        out: usize,
    ) {
        let mut o = 0;
        while o + 2 <= out {
            // SAFETY: features as for this function; rows o, o + 1 exist.
            unsafe { block::<NS, 2>(y, x, w, b, inp, out, o) };
            o += 2;
        }
        if o < out {
            // SAFETY: as above, row o exists.
            unsafe { block::<NS, 1>(y, x, w, b, inp, out, o) };
        }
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
    fn affine_few_matches_naive_on_both_paths_for_every_row_count() {
        let (inp, out) = (21, 5);
        let w: Vec<f32> = (0..inp * out).map(|i| (i as f32 * 0.23).sin()).collect();
        let bias: Vec<f32> = (0..out).map(|i| i as f32 * 0.1 - 0.2).collect();
        for s in 1..=9 {
            let x: Vec<f32> = (0..s * inp).map(|i| (i as f32 * 0.71).cos()).collect();
            let want = naive(Mat::new(&x, s, inp), Mat::new(&w, out, inp).t());
            // Both paths, called directly: the process-wide switch would reach tests
            // running beside this one.
            type Few = fn(&mut [f32], &[f32], &[f32], &[f32], usize, usize, usize);
            let mut paths: Vec<(&str, Few)> = vec![("portable", few_portable)];
            #[cfg(target_arch = "x86_64")]
            if std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma") {
                paths.push(("avx2", |y, x, w, b, s, inp, out| {
                    // SAFETY: the features are present; the sizes are the test's.
                    unsafe { avx2::affine(y, x, w, b, s, inp, out) }
                }));
            }
            for (name, few) in paths {
                let mut y = vec![f32::NAN; s * out];
                few(&mut y, &x, &w, &bias, s, inp, out);
                for r in 0..s {
                    let mut one = [f32::NAN; 5];
                    few(&mut one, &x[r * inp..(r + 1) * inp], &w, &bias, 1, inp, out);
                    for o in 0..out {
                        let got = y[r * out + o];
                        let want = want[r * out + o] + bias[o];
                        assert!((got - want).abs() < 1e-5, "{name}: {s} rows, ({r}, {o})");
                        // The same sum whatever rows share the pass.
                        assert_eq!(one[o].to_bits(), got.to_bits(), "{name}");
                    }
                }
            }
        }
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
