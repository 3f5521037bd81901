//! Matrix products whose second operand is a set of shifted 2-D windows of one buffer:
//!
//! - [`fwd`]: `out[i][seg] (+)= sum_r w[i][r] src[offs[r] + seg]`,
//! - [`dot`]: `dst[i][r] (+)= scale * sum_seg a[i][seg] src[offs[r] + seg]`,
//!
//! where the region is a `rows x cols` window ([`Region`]: a list of segments of at most 16
//! values, each with its position in the compact operand and in `src`). A stride-1
//! convolution of a padded input is exactly this, with `offs[r]` the tap `(channel, ky,
//! kx)`'s shift: Conv1a and Conv4b, and their weight gradients, run without an im2col copy
//! (and without the `gemm` crate's packing of one). Plain row-major products are one row,
//! with a tap per row of the second operand (the spatial encoder's `U = G h`).
//!
//! With AVX-512 the kernels are intrinsics over blocks of 4 output rows x 4 segments
//! (16 accumulators, masked tails); with AVX2 and FMA, blocks of 6 rows (4 on partial
//! segments) x 1 segment (two 8-lane halves) for `fwd`, 16 rows x 6 positions for
//! [`fwd_t`] (narrow windows), and 4 rows x 3 taps for `dot`; elsewhere plain loops do the
//! same sums. The two round
//! differently: results agree to float precision across CPUs, exactly on one.

/// One run of at most 16 values: where it starts in the compact operand (`out` of [`fwd`],
/// `a` of [`dot`]) and in the windowed `src`, and how long it is.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Seg {
    pub at: usize,
    pub src: usize,
    pub len: usize,
}

/// A `rows x cols` window: compact row stride `rs`, `src` row stride `src_rs`.
#[derive(Debug, Clone, Default)]
pub(crate) struct Region {
    pub segs: Vec<Seg>,
    /// One past the largest `src` index a segment touches (before the tap offset).
    pub src_end: usize,
    /// One past the largest compact index.
    pub end: usize,
}

impl Region {
    pub fn new(rows: usize, cols: usize, rs: usize, src_rs: usize) -> Self {
        let mut segs = Vec::new();
        for y in 0..rows {
            let mut x = 0;
            while x < cols {
                let len = 16.min(cols - x);
                segs.push(Seg {
                    at: y * rs + x,
                    src: y * src_rs + x,
                    len,
                });
                x += len;
            }
        }
        let src_end = segs.iter().map(|s| s.src + s.len).max().unwrap_or(0);
        let end = segs.iter().map(|s| s.at + s.len).max().unwrap_or(0);
        Self { segs, src_end, end }
    }

    /// Rows `y0..y1` of a `rows x cols` window of row stride `src_rs` in `src`, compact
    /// (row stride `cols`, from 0): one band of a window split between threads.
    pub fn band(y0: usize, y1: usize, cols: usize, src_rs: usize) -> Self {
        let mut r = Self::new(y1 - y0, cols, cols, src_rs);
        for s in &mut r.segs {
            s.src += y0 * src_rs;
        }
        r.src_end += y0 * src_rs;
        r
    }
}

/// `m` rows of a row-major matrix operand, row stride `ld`.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Mat<'a> {
    pub data: &'a [f32],
    pub ld: usize,
    pub m: usize,
}

impl<'a> Mat<'a> {
    pub fn new(data: &'a [f32], ld: usize, m: usize) -> Self {
        Self { data, ld, m }
    }
}

/// A row-major output, row stride `ld`.
#[derive(Debug)]
pub(crate) struct MatMut<'a> {
    pub data: &'a mut [f32],
    pub ld: usize,
}

impl<'a> MatMut<'a> {
    pub fn new(data: &'a mut [f32], ld: usize) -> Self {
        Self { data, ld }
    }
}

/// The windowed operand: tap `r` reads `src[offs[r] + s']` over the region's segments.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Windows<'a> {
    pub src: &'a [f32],
    pub offs: &'a [usize],
    pub reg: &'a Region,
}

impl<'a> Windows<'a> {
    pub fn new(src: &'a [f32], offs: &'a [usize], reg: &'a Region) -> Self {
        Self { src, offs, reg }
    }
}

fn check(src: &[f32], offs: &[usize], reg: &Region) {
    let top = offs.iter().copied().max().unwrap_or(0);
    assert!(
        offs.is_empty() || top + reg.src_end <= src.len(),
        "window runs past its buffer"
    );
}

/// `out[i * ldo + s] = [out +] [bias[i] +] sum_r w[i * ldw + r] * src[offs[r] + s']` over
/// the region's segments (`s` compact, `s'` in `src`), for `i < m`.
pub(crate) fn fwd(
    out: MatMut<'_>,
    w: Mat<'_>,
    x: Windows<'_>,
    bias: Option<&[f32]>,
    accumulate: bool,
) {
    let (
        MatMut { data: out, ld: ldo },
        Mat {
            data: w,
            ld: ldw,
            m,
        },
    ) = (out, w);
    let Windows { src, offs, reg } = x;
    check(src, offs, reg);
    let kk = offs.len();
    assert!(
        m == 0 || ((m - 1) * ldo + reg.end <= out.len() && (m - 1) * ldw + kk <= w.len()),
        "operand too small"
    );
    assert!(bias.is_none_or(|b| b.len() >= m), "bias too short");
    #[cfg(target_arch = "x86_64")]
    if !super::simd::portable_kernels() && std::is_x86_feature_detected!("avx512f") {
        // SAFETY: the feature is present; the asserts above bound every access.
        unsafe {
            avx512::fwd(
                MatMut::new(out, ldo),
                Mat::new(w, ldw, m),
                x,
                bias,
                accumulate,
            )
        };
        return;
    }
    #[cfg(target_arch = "x86_64")]
    if !super::simd::portable_kernels()
        && std::is_x86_feature_detected!("avx2")
        && std::is_x86_feature_detected!("fma")
    {
        // SAFETY: the features are present; the asserts above bound every access.
        unsafe {
            avx2::fwd(
                MatMut::new(out, ldo),
                Mat::new(w, ldw, m),
                x,
                bias,
                accumulate,
            )
        };
        return;
    }
    for i in 0..m {
        let b0 = bias.map_or(0.0, |b| b[i]);
        for sg in &reg.segs {
            let o = &mut out[i * ldo + sg.at..i * ldo + sg.at + sg.len];
            if accumulate {
                o.iter_mut().for_each(|v| *v += b0);
            } else {
                o.fill(b0);
            }
            for (r, &off) in offs.iter().enumerate() {
                let wv = w[i * ldw + r];
                for (x, &s) in o.iter_mut().zip(&src[off + sg.src..off + sg.src + sg.len]) {
                    *x += wv * s;
                }
            }
        }
    }
}

/// The product of [`fwd`] (with a bias, not accumulating) vectorised over the output rows
/// instead of the window's positions, from the weights transposed (`wt[r * m + i] = w[i *
/// ldw + r]`): a narrow window (Conv4b's 12-wide rows, which leave a quarter of `fwd`'s
/// lanes empty) fills every lane. Each output sums its taps in `fwd`'s order with the same
/// fused multiply-adds, so the two agree bit for bit. Runs with AVX2 and FMA (and without
/// AVX-512, whose `fwd` covers 16 lanes at once) for `m` a multiple of 16, and returns
/// whether it did; otherwise it writes nothing and the caller uses [`fwd`].
pub(crate) fn fwd_t(out: MatMut<'_>, wt: &[f32], m: usize, x: Windows<'_>, bias: &[f32]) -> bool {
    let MatMut { data: out, ld: ldo } = out;
    let Windows { src, offs, reg } = x;
    #[cfg(target_arch = "x86_64")]
    if !super::simd::portable_kernels()
        && m.is_multiple_of(16)
        && !std::is_x86_feature_detected!("avx512f")
        && std::is_x86_feature_detected!("avx2")
        && std::is_x86_feature_detected!("fma")
    {
        check(src, offs, reg);
        assert!(
            m == 0 || ((m - 1) * ldo + reg.end <= out.len() && offs.len() * m <= wt.len()),
            "operand too small"
        );
        assert!(bias.len() >= m, "bias too short");
        // SAFETY: the features are present; the asserts above bound every access.
        unsafe { avx2::fwd_t(MatMut::new(out, ldo), wt, m, x, bias) };
        return true;
    }
    let _ = (out, ldo, wt, m, src, offs, reg, bias);
    false
}

/// `dst[i * ldd + r] = [dst +] scale * sum_s a[i * lda + s] * src[offs[r] + s']`.
pub(crate) fn dot(dst: MatMut<'_>, a: Mat<'_>, x: Windows<'_>, scale: f32, accumulate: bool) {
    let (
        MatMut { data: dst, ld: ldd },
        Mat {
            data: a,
            ld: lda,
            m,
        },
    ) = (dst, a);
    let Windows { src, offs, reg } = x;
    check(src, offs, reg);
    let nr = offs.len();
    assert!(
        m == 0 || ((m - 1) * ldd + nr <= dst.len() && (m - 1) * lda + reg.end <= a.len()),
        "operand too small"
    );
    #[cfg(target_arch = "x86_64")]
    if !super::simd::portable_kernels() && std::is_x86_feature_detected!("avx512f") {
        // SAFETY: the feature is present; the asserts above bound every access.
        unsafe {
            avx512::dot(
                MatMut::new(dst, ldd),
                Mat::new(a, lda, m),
                x,
                scale,
                accumulate,
            )
        };
        return;
    }
    #[cfg(target_arch = "x86_64")]
    if !super::simd::portable_kernels()
        && std::is_x86_feature_detected!("avx2")
        && std::is_x86_feature_detected!("fma")
    {
        // SAFETY: the features are present; the asserts above bound every access.
        unsafe {
            avx2::dot(
                MatMut::new(dst, ldd),
                Mat::new(a, lda, m),
                x,
                scale,
                accumulate,
            )
        };
        return;
    }
    for i in 0..m {
        for (r, &off) in offs.iter().enumerate() {
            let mut v = 0f32;
            for sg in &reg.segs {
                let ar = &a[i * lda + sg.at..i * lda + sg.at + sg.len];
                v += ar
                    .iter()
                    .zip(&src[off + sg.src..off + sg.src + sg.len])
                    .map(|(x, y)| x * y)
                    .sum::<f32>();
            }
            let d = &mut dst[i * ldd + r];
            *d = if accumulate {
                *d + scale * v
            } else {
                scale * v
            };
        }
    }
}

/// The product of [`dot`] vectorised over the rows `i` instead of the window's positions,
/// from `a` transposed (`at[s * m + i] = a[i * lda + s]`, compact positions `s`): a narrow
/// window (Conv4b's 12-wide rows, which leave a quarter of `dot`'s lanes empty) fills every
/// lane and needs no lane sums. Each output sums its positions in order, one fused
/// multiply-add each, so it agrees with `dot` to float precision (not bit for bit). Runs
/// with AVX2 and FMA (and without AVX-512) for `m` a multiple of 16, and returns whether it
/// did; otherwise it writes nothing and the caller uses [`dot`].
pub(crate) fn dot_t(
    dst: MatMut<'_>,
    at: &[f32],
    m: usize,
    x: Windows<'_>,
    scale: f32,
    accumulate: bool,
) -> bool {
    let MatMut { data: dst, ld: ldd } = dst;
    let Windows { src, offs, reg } = x;
    #[cfg(target_arch = "x86_64")]
    if !super::simd::portable_kernels()
        && m.is_multiple_of(16)
        && !std::is_x86_feature_detected!("avx512f")
        && std::is_x86_feature_detected!("avx2")
        && std::is_x86_feature_detected!("fma")
    {
        check(src, offs, reg);
        let nr = offs.len();
        assert!(
            m == 0 || ((m - 1) * ldd + nr <= dst.len() && reg.end * m <= at.len()),
            "operand too small"
        );
        // SAFETY: the features are present; the asserts above bound every access.
        unsafe { avx2::dot_t(MatMut::new(dst, ldd), at, m, x, scale, accumulate) };
        return true;
    }
    let _ = (dst, ldd, at, m, src, offs, reg, scale, accumulate);
    false
}

#[cfg(target_arch = "x86_64")]
// Register blocks are indexed by their row and column counters.
#[allow(clippy::needless_range_loop)]
mod avx512;

#[cfg(target_arch = "x86_64")]
// Register blocks are indexed by their row and column counters.
#[allow(clippy::needless_range_loop)]
mod avx2;

#[cfg(test)]
mod tests;
