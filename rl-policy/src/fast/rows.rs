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

fn check(src: &[f32], offs: &[usize], reg: &Region) {
    let top = offs.iter().copied().max().unwrap_or(0);
    assert!(
        offs.is_empty() || top + reg.src_end <= src.len(),
        "window runs past its buffer"
    );
}

/// `out[i * ldo + s] = [out +] [bias[i] +] sum_r w[i * ldw + r] * src[offs[r] + s']` over
/// the region's segments (`s` compact, `s'` in `src`), for `i < m`.
#[allow(clippy::too_many_arguments)]
pub(crate) fn fwd(
    out: &mut [f32],
    ldo: usize,
    w: &[f32],
    ldw: usize,
    m: usize,
    src: &[f32],
    offs: &[usize],
    reg: &Region,
    bias: Option<&[f32]>,
    accumulate: bool,
) {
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
        unsafe { avx512::fwd(out, ldo, w, ldw, m, src, offs, &reg.segs, bias, accumulate) };
        return;
    }
    #[cfg(target_arch = "x86_64")]
    if !super::simd::portable_kernels()
        && std::is_x86_feature_detected!("avx2")
        && std::is_x86_feature_detected!("fma")
    {
        // SAFETY: the features are present; the asserts above bound every access.
        unsafe { avx2::fwd(out, ldo, w, ldw, m, src, offs, &reg.segs, bias, accumulate) };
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
#[allow(clippy::too_many_arguments)]
pub(crate) fn fwd_t(
    out: &mut [f32],
    ldo: usize,
    wt: &[f32],
    m: usize,
    src: &[f32],
    offs: &[usize],
    reg: &Region,
    bias: &[f32],
) -> bool {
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
        unsafe { avx2::fwd_t(out, ldo, wt, m, src, offs, &reg.segs, bias) };
        return true;
    }
    let _ = (out, ldo, wt, m, src, offs, reg, bias);
    false
}

/// `dst[i * ldd + r] = [dst +] scale * sum_s a[i * lda + s] * src[offs[r] + s']`.
#[allow(clippy::too_many_arguments)]
pub(crate) fn dot(
    dst: &mut [f32],
    ldd: usize,
    a: &[f32],
    lda: usize,
    m: usize,
    src: &[f32],
    offs: &[usize],
    reg: &Region,
    scale: f32,
    accumulate: bool,
) {
    check(src, offs, reg);
    let nr = offs.len();
    assert!(
        m == 0 || ((m - 1) * ldd + nr <= dst.len() && (m - 1) * lda + reg.end <= a.len()),
        "operand too small"
    );
    #[cfg(target_arch = "x86_64")]
    if !super::simd::portable_kernels() && std::is_x86_feature_detected!("avx512f") {
        // SAFETY: the feature is present; the asserts above bound every access.
        unsafe { avx512::dot(dst, ldd, a, lda, m, src, offs, &reg.segs, scale, accumulate) };
        return;
    }
    #[cfg(target_arch = "x86_64")]
    if !super::simd::portable_kernels()
        && std::is_x86_feature_detected!("avx2")
        && std::is_x86_feature_detected!("fma")
    {
        // SAFETY: the features are present; the asserts above bound every access.
        unsafe { avx2::dot(dst, ldd, a, lda, m, src, offs, &reg.segs, scale, accumulate) };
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
#[allow(clippy::too_many_arguments)]
pub(crate) fn dot_t(
    dst: &mut [f32],
    ldd: usize,
    at: &[f32],
    m: usize,
    src: &[f32],
    offs: &[usize],
    reg: &Region,
    scale: f32,
    accumulate: bool,
) -> bool {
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
        unsafe { avx2::dot_t(dst, ldd, at, m, src, offs, &reg.segs, scale, accumulate) };
        return true;
    }
    let _ = (dst, ldd, at, m, src, offs, reg, scale, accumulate);
    false
}

#[cfg(target_arch = "x86_64")]
// Register blocks are indexed by their row and column counters.
#[allow(clippy::needless_range_loop)]
mod avx512 {
    use std::arch::x86_64::*;

    use super::Seg;

    #[inline(always)]
    fn mask(len: usize) -> __mmask16 {
        if len >= 16 {
            0xffff
        } else {
            ((1u32 << len) - 1) as __mmask16
        }
    }

    #[target_feature(enable = "avx512f")]
    #[allow(clippy::too_many_arguments)]
    unsafe fn fwd_block<const MR: usize>(
        out: *mut f32,
        ldo: usize,
        w: *const f32,
        ldw: usize,
        src: *const f32,
        offs: &[usize],
        segs: &[Seg],
        bias: [f32; 4],
        accumulate: bool,
    ) {
        let nv = segs.len();
        let mk: [__mmask16; 4] =
            std::array::from_fn(|v| if v < nv { mask(segs[v].len) } else { 0 });
        let so: [usize; 4] = std::array::from_fn(|v| if v < nv { segs[v].src } else { 0 });
        let mut acc: [[__m512; 4]; MR] = std::array::from_fn(|i| [_mm512_set1_ps(bias[i]); 4]);
        for (r, &off) in offs.iter().enumerate() {
            // SAFETY (this function): masked-off lanes are not touched; the caller bounds
            // every segment of every tap within `src`, and rows `i < MR` within `w`, `out`.
            let b: [__m512; 4] = std::array::from_fn(|v| unsafe {
                _mm512_maskz_loadu_ps(mk[v], src.add(off + so[v]))
            });
            for i in 0..MR {
                let a = _mm512_set1_ps(unsafe { *w.add(i * ldw + r) });
                for v in 0..4 {
                    acc[i][v] = _mm512_fmadd_ps(a, b[v], acc[i][v]);
                }
            }
        }
        for i in 0..MR {
            for v in 0..nv {
                let p = unsafe { out.add(i * ldo + segs[v].at) };
                let x = if accumulate {
                    _mm512_add_ps(unsafe { _mm512_maskz_loadu_ps(mk[v], p) }, acc[i][v])
                } else {
                    acc[i][v]
                };
                unsafe { _mm512_mask_storeu_ps(p, mk[v], x) };
            }
        }
    }

    #[target_feature(enable = "avx512f")]
    #[allow(clippy::too_many_arguments)]
    pub(super) unsafe fn fwd(
        out: &mut [f32],
        ldo: usize,
        w: &[f32],
        ldw: usize,
        m: usize,
        src: &[f32],
        offs: &[usize],
        segs: &[Seg],
        bias: Option<&[f32]>,
        accumulate: bool,
    ) {
        let mut i = 0;
        while i < m {
            let mr = (m - i).min(4);
            let bias: [f32; 4] = std::array::from_fn(|r| {
                if r < mr {
                    bias.map_or(0.0, |b| b[i + r])
                } else {
                    0.0
                }
            });
            for block in segs.chunks(4) {
                // SAFETY: rows i..i + mr exist in `w` and `out` (checked by the caller).
                unsafe {
                    let o = out.as_mut_ptr().add(i * ldo);
                    let wp = w.as_ptr().add(i * ldw);
                    let s = src.as_ptr();
                    match mr {
                        4 => fwd_block::<4>(o, ldo, wp, ldw, s, offs, block, bias, accumulate),
                        3 => fwd_block::<3>(o, ldo, wp, ldw, s, offs, block, bias, accumulate),
                        2 => fwd_block::<2>(o, ldo, wp, ldw, s, offs, block, bias, accumulate),
                        _ => fwd_block::<1>(o, ldo, wp, ldw, s, offs, block, bias, accumulate),
                    }
                }
            }
            i += mr;
        }
    }

    #[target_feature(enable = "avx512f")]
    #[allow(clippy::too_many_arguments)]
    unsafe fn dot_block<const MR: usize, const NB: usize>(
        dst: *mut f32,
        ldd: usize,
        a: *const f32,
        lda: usize,
        src: *const f32,
        offs: &[usize],
        segs: &[Seg],
        scale: f32,
        accumulate: bool,
    ) {
        let mut acc = [[_mm512_setzero_ps(); NB]; MR];
        for sg in segs {
            let mk = mask(sg.len);
            // SAFETY: masked lanes only; rows and offsets bounded by the caller.
            let av: [__m512; MR] = std::array::from_fn(|i| unsafe {
                _mm512_maskz_loadu_ps(mk, a.add(i * lda + sg.at))
            });
            for s in 0..NB {
                let b = unsafe { _mm512_maskz_loadu_ps(mk, src.add(offs[s] + sg.src)) };
                for i in 0..MR {
                    acc[i][s] = _mm512_fmadd_ps(av[i], b, acc[i][s]);
                }
            }
        }
        for i in 0..MR {
            for s in 0..NB {
                let v = scale * _mm512_reduce_add_ps(acc[i][s]);
                let d = unsafe { &mut *dst.add(i * ldd + s) };
                *d = if accumulate { *d + v } else { v };
            }
        }
    }

    #[target_feature(enable = "avx512f")]
    #[allow(clippy::too_many_arguments)]
    pub(super) unsafe fn dot(
        dst: &mut [f32],
        ldd: usize,
        a: &[f32],
        lda: usize,
        m: usize,
        src: &[f32],
        offs: &[usize],
        segs: &[Seg],
        scale: f32,
        accumulate: bool,
    ) {
        let nr = offs.len();
        let mut i = 0;
        while i < m {
            let mr = (m - i).min(4);
            let mut r = 0;
            while r < nr {
                let nb = (nr - r).min(4);
                // SAFETY: rows i..i + mr of `a` and `dst`, columns r..r + nb of `dst`,
                // checked by the caller.
                unsafe {
                    let d = dst.as_mut_ptr().add(i * ldd + r);
                    let ap = a.as_ptr().add(i * lda);
                    let o = &offs[r..r + nb];
                    let s = src.as_ptr();
                    macro_rules! go {
                        ($mr:literal) => {
                            match nb {
                                4 => dot_block::<$mr, 4>(
                                    d, ldd, ap, lda, s, o, segs, scale, accumulate,
                                ),
                                3 => dot_block::<$mr, 3>(
                                    d, ldd, ap, lda, s, o, segs, scale, accumulate,
                                ),
                                2 => dot_block::<$mr, 2>(
                                    d, ldd, ap, lda, s, o, segs, scale, accumulate,
                                ),
                                _ => dot_block::<$mr, 1>(
                                    d, ldd, ap, lda, s, o, segs, scale, accumulate,
                                ),
                            }
                        };
                    }
                    match mr {
                        4 => go!(4),
                        3 => go!(3),
                        2 => go!(2),
                        _ => go!(1),
                    }
                }
                r += nb;
            }
            i += mr;
        }
    }
}

#[cfg(target_arch = "x86_64")]
// Register blocks are indexed by their row and column counters.
#[allow(clippy::needless_range_loop)]
mod avx2 {
    //! The same blocked sums with 8-lane registers: a segment of up to 16 values is two
    //! halves, each loaded under a lane mask (masked-off lanes are never read).
    use std::arch::x86_64::*;

    use super::Seg;

    /// Lane masks of the two halves of a segment of `len` values.
    #[inline(always)]
    fn masks(len: usize) -> [__m256i; 2] {
        let lane = |k: usize| -> __m256i {
            let n = len.saturating_sub(8 * k).min(8) as i32;
            // SAFETY: plain register arithmetic (AVX2 is enabled in every caller).
            unsafe {
                let idx = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
                _mm256_cmpgt_epi32(_mm256_set1_epi32(n), idx)
            }
        };
        [lane(0), lane(1)]
    }

    /// One block of `MR` output rows on one segment; `FULL`: the segment is 16 long, so
    /// both halves load without masks.
    #[target_feature(enable = "avx2,fma")]
    #[allow(clippy::too_many_arguments)]
    unsafe fn fwd_block<const MR: usize, const FULL: bool>(
        out: *mut f32,
        ldo: usize,
        w: *const f32,
        ldw: usize,
        src: *const f32,
        offs: &[usize],
        sg: Seg,
        bias: [f32; 6],
        accumulate: bool,
    ) {
        let mk = masks(sg.len);
        let mut acc: [[__m256; 2]; MR] = std::array::from_fn(|i| [_mm256_set1_ps(bias[i]); 2]);
        for (r, &off) in offs.iter().enumerate() {
            // SAFETY (this function): masked-off lanes are not touched (a full segment has
            // none); the caller bounds the segment of every tap within `src`, and rows
            // `i < MR` within `w`, `out`.
            let b: [__m256; 2] = std::array::from_fn(|h| unsafe {
                let p = src.add(off + sg.src + 8 * h);
                if FULL {
                    _mm256_loadu_ps(p)
                } else {
                    _mm256_maskload_ps(p, mk[h])
                }
            });
            for i in 0..MR {
                let a = _mm256_set1_ps(unsafe { *w.add(i * ldw + r) });
                for h in 0..2 {
                    acc[i][h] = _mm256_fmadd_ps(a, b[h], acc[i][h]);
                }
            }
        }
        for i in 0..MR {
            for h in 0..2 {
                let p = unsafe { out.add(i * ldo + sg.at + 8 * h) };
                if FULL {
                    let x = if accumulate {
                        _mm256_add_ps(unsafe { _mm256_loadu_ps(p) }, acc[i][h])
                    } else {
                        acc[i][h]
                    };
                    unsafe { _mm256_storeu_ps(p, x) };
                } else {
                    let x = if accumulate {
                        _mm256_add_ps(unsafe { _mm256_maskload_ps(p, mk[h]) }, acc[i][h])
                    } else {
                        acc[i][h]
                    };
                    unsafe { _mm256_maskstore_ps(p, mk[h], x) };
                }
            }
        }
    }

    /// Blocks of up to 6 rows (12 accumulators: enough independent FMA chains to cover
    /// the FMA latency on two ports).
    #[target_feature(enable = "avx2,fma")]
    #[allow(clippy::too_many_arguments)]
    pub(super) unsafe fn fwd(
        out: &mut [f32],
        ldo: usize,
        w: &[f32],
        ldw: usize,
        m: usize,
        src: &[f32],
        offs: &[usize],
        segs: &[Seg],
        bias: Option<&[f32]>,
        accumulate: bool,
    ) {
        // Full segments take blocks of 6 rows; partial ones (masked loads, e.g. Conv4b's
        // 12-wide rows) measured faster in blocks of 4.
        let rows = if segs.iter().all(|s| s.len == 16) {
            6
        } else {
            4
        };
        // Each segment's taps in L1 for every block of rows: the row blocks run inside.
        for &sg in segs {
            for i in (0..m).step_by(rows) {
                let mr = (m - i).min(rows);
                let bias: [f32; 6] = std::array::from_fn(|r| {
                    if r < mr {
                        bias.map_or(0.0, |b| b[i + r])
                    } else {
                        0.0
                    }
                });
                // SAFETY: rows i..i + mr exist in `w` and `out` (checked by the caller).
                unsafe {
                    let o = out.as_mut_ptr().add(i * ldo);
                    let wp = w.as_ptr().add(i * ldw);
                    let s = src.as_ptr();
                    macro_rules! go {
                        ($mr:literal) => {
                            if sg.len == 16 {
                                fwd_block::<$mr, true>(
                                    o, ldo, wp, ldw, s, offs, sg, bias, accumulate,
                                )
                            } else {
                                fwd_block::<$mr, false>(
                                    o, ldo, wp, ldw, s, offs, sg, bias, accumulate,
                                )
                            }
                        };
                    }
                    match mr {
                        6 => go!(6),
                        5 => go!(5),
                        4 => go!(4),
                        3 => go!(3),
                        2 => go!(2),
                        _ => go!(1),
                    }
                }
            }
        }
    }

    /// `NP` consecutive output positions (compact `at..`, source `src..`) x 16 output rows
    /// (12 accumulators): per tap, two vectors of weights and one broadcast source value
    /// per position.
    #[target_feature(enable = "avx2,fma")]
    #[allow(clippy::too_many_arguments)]
    unsafe fn fwd_t_block<const NP: usize>(
        out: *mut f32,
        ldo: usize,
        wt: *const f32,
        m: usize,
        src: *const f32,
        offs: &[usize],
        at: usize,
        bias: [__m256; 2],
    ) {
        let mut acc = [bias; NP];
        for (r, &off) in offs.iter().enumerate() {
            // SAFETY (this function): the caller bounds tap `r`'s 16 weights within `wt`,
            // every position's source within `src` and its outputs within `out`.
            let w0 = unsafe { _mm256_loadu_ps(wt.add(r * m)) };
            let w1 = unsafe { _mm256_loadu_ps(wt.add(r * m + 8)) };
            for j in 0..NP {
                let x = _mm256_set1_ps(unsafe { *src.add(off + j) });
                acc[j][0] = _mm256_fmadd_ps(w0, x, acc[j][0]);
                acc[j][1] = _mm256_fmadd_ps(w1, x, acc[j][1]);
            }
        }
        for j in 0..NP {
            let mut v = [0f32; 16];
            unsafe {
                _mm256_storeu_ps(v.as_mut_ptr(), acc[j][0]);
                _mm256_storeu_ps(v.as_mut_ptr().add(8), acc[j][1]);
            }
            for (i, &x) in v.iter().enumerate() {
                unsafe { *out.add(i * ldo + at + j) = x };
            }
        }
    }

    #[target_feature(enable = "avx2,fma")]
    #[allow(clippy::too_many_arguments)]
    pub(super) unsafe fn fwd_t(
        out: &mut [f32],
        ldo: usize,
        wt: &[f32],
        m: usize,
        src: &[f32],
        offs: &[usize],
        segs: &[Seg],
        bias: &[f32],
    ) {
        for g in (0..m).step_by(16) {
            // SAFETY: rows g..g + 16 exist in `out`, `wt` and `bias`, and every segment's
            // positions in `out` and (after each tap's offset) `src` (checked by the caller).
            unsafe {
                let b = [
                    _mm256_loadu_ps(bias.as_ptr().add(g)),
                    _mm256_loadu_ps(bias.as_ptr().add(g + 8)),
                ];
                let o = out.as_mut_ptr().add(g * ldo);
                let w = wt.as_ptr().add(g);
                for sg in segs {
                    for lo in (0..sg.len).step_by(6) {
                        let (at, s) = (sg.at + lo, src.as_ptr().add(sg.src + lo));
                        match (sg.len - lo).min(6) {
                            6 => fwd_t_block::<6>(o, ldo, w, m, s, offs, at, b),
                            5 => fwd_t_block::<5>(o, ldo, w, m, s, offs, at, b),
                            4 => fwd_t_block::<4>(o, ldo, w, m, s, offs, at, b),
                            3 => fwd_t_block::<3>(o, ldo, w, m, s, offs, at, b),
                            2 => fwd_t_block::<2>(o, ldo, w, m, s, offs, at, b),
                            _ => fwd_t_block::<1>(o, ldo, w, m, s, offs, at, b),
                        }
                    }
                }
            }
        }
    }

    /// `NT` taps against 16 rows over every position of `segs`: two registers of rows per
    /// tap, the taps' source values broadcast; the sums go to `tmp[t * 16 + i]`.
    #[target_feature(enable = "avx2,fma")]
    unsafe fn dot_t_block<const NT: usize>(
        tmp: &mut [f32],
        at: *const f32,
        m: usize,
        src: *const f32,
        offs: &[usize],
        segs: &[Seg],
    ) {
        let mut acc = [[_mm256_setzero_ps(); 2]; NT];
        let o: [usize; NT] = std::array::from_fn(|t| offs[t]);
        for sg in segs {
            for j in 0..sg.len {
                // SAFETY (this function): the caller bounds every position's 16 rows within
                // `at` and every tap's source within `src`.
                let (a0, a1) = unsafe {
                    let p = at.add((sg.at + j) * m);
                    (_mm256_loadu_ps(p), _mm256_loadu_ps(p.add(8)))
                };
                for t in 0..NT {
                    let x = _mm256_set1_ps(unsafe { *src.add(o[t] + sg.src + j) });
                    acc[t][0] = _mm256_fmadd_ps(a0, x, acc[t][0]);
                    acc[t][1] = _mm256_fmadd_ps(a1, x, acc[t][1]);
                }
            }
        }
        for (t, a) in acc.iter().enumerate() {
            let v = &mut tmp[t * 16..t * 16 + 16];
            // SAFETY: 16 values in bounds.
            unsafe {
                _mm256_storeu_ps(v.as_mut_ptr(), a[0]);
                _mm256_storeu_ps(v.as_mut_ptr().add(8), a[1]);
            }
        }
    }

    /// Taps per chunk of [`dot_t`]: their sums are gathered tap-major in a small buffer and
    /// then added to `dst` row by row (16 rows a large power of two apart would otherwise
    /// be written a value at a time, and alias in the cache).
    const DOT_T_CHUNK: usize = 96;

    #[target_feature(enable = "avx2,fma")]
    #[allow(clippy::too_many_arguments)]
    pub(super) unsafe fn dot_t(
        dst: &mut [f32],
        ldd: usize,
        at: &[f32],
        m: usize,
        src: &[f32],
        offs: &[usize],
        segs: &[Seg],
        scale: f32,
        accumulate: bool,
    ) {
        let nr = offs.len();
        let mut tmp = [0f32; DOT_T_CHUNK * 16];
        for g in (0..m).step_by(16) {
            for r0 in (0..nr).step_by(DOT_T_CHUNK) {
                let nc = (nr - r0).min(DOT_T_CHUNK);
                let mut r = r0;
                while r < r0 + nc {
                    let nt = (r0 + nc - r).min(6);
                    let tm = &mut tmp[(r - r0) * 16..];
                    // SAFETY: rows g..g + 16 of `at`, taps r..r + nt, checked by the caller.
                    unsafe {
                        let a = at.as_ptr().add(g);
                        let (o, s) = (&offs[r..r + nt], src.as_ptr());
                        match nt {
                            6 => dot_t_block::<6>(tm, a, m, s, o, segs),
                            5 => dot_t_block::<5>(tm, a, m, s, o, segs),
                            4 => dot_t_block::<4>(tm, a, m, s, o, segs),
                            3 => dot_t_block::<3>(tm, a, m, s, o, segs),
                            2 => dot_t_block::<2>(tm, a, m, s, o, segs),
                            _ => dot_t_block::<1>(tm, a, m, s, o, segs),
                        }
                    }
                    r += nt;
                }
                for i in 0..16 {
                    let row = &mut dst[(g + i) * ldd + r0..(g + i) * ldd + r0 + nc];
                    for (t, d) in row.iter_mut().enumerate() {
                        let v = scale * tmp[t * 16 + i];
                        *d = if accumulate { *d + v } else { v };
                    }
                }
            }
        }
    }

    /// Sum of the eight lanes.
    #[target_feature(enable = "avx2,fma")]
    fn hsum(v: __m256) -> f32 {
        let lo = _mm256_castps256_ps128(v);
        let hi = _mm256_extractf128_ps(v, 1);
        let s = _mm_add_ps(lo, hi);
        let s = _mm_add_ps(s, _mm_movehl_ps(s, s));
        let s = _mm_add_ss(s, _mm_shuffle_ps(s, s, 1));
        _mm_cvtss_f32(s)
    }

    /// `MR` rows x `NB` taps of [`dot`]; `FULL`: every segment is 16 long, so no lane
    /// masks. The taps' windows are loaded before the rows, so that the `MR x NB`
    /// accumulators, `NB` windows and one row fit the 16 registers (no spills).
    #[target_feature(enable = "avx2,fma")]
    #[allow(clippy::too_many_arguments)]
    unsafe fn dot_block<const MR: usize, const NB: usize, const FULL: bool>(
        dst: *mut f32,
        ldd: usize,
        a: *const f32,
        lda: usize,
        src: *const f32,
        offs: &[usize],
        segs: &[Seg],
        scale: f32,
        accumulate: bool,
    ) {
        let mut acc = [[_mm256_setzero_ps(); NB]; MR];
        let o: [usize; NB] = std::array::from_fn(|s| offs[s]);
        for sg in segs {
            let mk = masks(sg.len);
            for h in 0..2 {
                if !FULL && sg.len <= 8 * h {
                    break;
                }
                // A full half loads without its mask (a masked load costs more).
                let full = FULL || sg.len >= 8 * (h + 1);
                // SAFETY: masked lanes only (a full half has none masked); rows and offsets
                // bounded by the caller.
                let ld = |p: *const f32| unsafe {
                    if full {
                        _mm256_loadu_ps(p)
                    } else {
                        _mm256_maskload_ps(p, mk[h])
                    }
                };
                // The taps' windows first, then one row at a time (fewer live registers).
                let b: [__m256; NB] =
                    std::array::from_fn(|s| ld(unsafe { src.add(o[s] + sg.src + 8 * h) }));
                for i in 0..MR {
                    let av = ld(unsafe { a.add(i * lda + sg.at + 8 * h) });
                    for s in 0..NB {
                        acc[i][s] = _mm256_fmadd_ps(av, b[s], acc[i][s]);
                    }
                }
            }
        }
        for i in 0..MR {
            for s in 0..NB {
                let v = scale * hsum(acc[i][s]);
                let d = unsafe { &mut *dst.add(i * ldd + s) };
                *d = if accumulate { *d + v } else { v };
            }
        }
    }

    #[target_feature(enable = "avx2,fma")]
    #[allow(clippy::too_many_arguments)]
    pub(super) unsafe fn dot(
        dst: &mut [f32],
        ldd: usize,
        a: &[f32],
        lda: usize,
        m: usize,
        src: &[f32],
        offs: &[usize],
        segs: &[Seg],
        scale: f32,
        accumulate: bool,
    ) {
        let nr = offs.len();
        let full = segs.iter().all(|sg| sg.len == 16);
        let mut i = 0;
        while i < m {
            let mr = (m - i).min(4);
            let mut r = 0;
            while r < nr {
                let nb = (nr - r).min(3);
                // SAFETY: rows i..i + mr of `a` and `dst`, columns r..r + nb of `dst`,
                // checked by the caller.
                unsafe {
                    let d = dst.as_mut_ptr().add(i * ldd + r);
                    let ap = a.as_ptr().add(i * lda);
                    let o = &offs[r..r + nb];
                    let s = src.as_ptr();
                    macro_rules! go {
                        ($mr:literal) => {
                            match nb {
                                3 if full => dot_block::<$mr, 3, true>(
                                    d, ldd, ap, lda, s, o, segs, scale, accumulate,
                                ),
                                3 => dot_block::<$mr, 3, false>(
                                    d, ldd, ap, lda, s, o, segs, scale, accumulate,
                                ),
                                2 => dot_block::<$mr, 2, false>(
                                    d, ldd, ap, lda, s, o, segs, scale, accumulate,
                                ),
                                _ => dot_block::<$mr, 1, false>(
                                    d, ldd, ap, lda, s, o, segs, scale, accumulate,
                                ),
                            }
                        };
                    }
                    match mr {
                        4 => go!(4),
                        3 => go!(3),
                        2 => go!(2),
                        _ => go!(1),
                    }
                }
                r += nb;
            }
            i += mr;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn both_kernels_match_plain_loops_on_ragged_windows() {
        for &(m, kk, rows, cols) in &[
            (1usize, 1usize, 1usize, 1usize),
            (5, 7, 3, 70),
            (4, 9, 2, 64),
            (16, 33, 12, 12),
            (3, 2, 5, 17),
            // Full 16-wide segments in blocks of 6 rows, and 5-, 1-row tails.
            (11, 9, 2, 64),
            (7, 4, 3, 32),
            // Conv4b's shape, in small: 16 and 32 rows on 12-wide rows.
            (16, 40, 12, 12),
            (32, 9, 5, 7),
            // Wide regions (36 segments of 16) with a partial tap block.
            (6, 7, 9, 64),
        ] {
            for accumulate in [true, false] {
                let src_rs = cols + 3;
                let src: Vec<f32> = (0..kk * 3 + rows * src_rs + 5)
                    .map(|i| ((i * 7 % 13) as f32 - 6.0) * 0.1)
                    .collect();
                let offs: Vec<usize> = (0..kk).map(|r| r * 3 + r % 2).collect();
                let reg = Region::new(rows, cols, cols, src_rs);
                let n = rows * cols;
                let w: Vec<f32> = (0..m * kk)
                    .map(|i| ((i * 5 % 11) as f32 - 5.0) * 0.1)
                    .collect();
                let mut out = vec![1f32; m * n];
                let bias: Vec<f32> = (0..m).map(|i| 0.25 * i as f32).collect();
                fwd(
                    &mut out,
                    n,
                    &w,
                    kk,
                    m,
                    &src,
                    &offs,
                    &reg,
                    Some(&bias),
                    accumulate,
                );
                let base = if accumulate { 1.0 } else { 0.0 };
                if !accumulate {
                    // The transposed kernel, where it runs, gives fwd's result bit for bit.
                    let wt: Vec<f32> = (0..kk * m).map(|j| w[(j % m) * kk + j / m]).collect();
                    let mut out_t = vec![f32::NAN; m * n];
                    if fwd_t(&mut out_t, n, &wt, m, &src, &offs, &reg, &bias) {
                        assert_eq!(out_t, out, "fwd_t {m} {kk} {rows}x{cols}");
                    }
                }
                let at = |y: usize, x: usize| y * src_rs + x;
                for i in 0..m {
                    for y in 0..rows {
                        for x in 0..cols {
                            let want: f32 = base
                                + 0.25 * i as f32
                                + (0..kk)
                                    .map(|r| w[i * kk + r] * src[offs[r] + at(y, x)])
                                    .sum::<f32>();
                            assert!(
                                (out[i * n + y * cols + x] - want).abs() < 1e-4,
                                "fwd {m} {kk} {rows}x{cols}"
                            );
                        }
                    }
                }
                let a: Vec<f32> = (0..m * n)
                    .map(|i| ((i * 3 % 7) as f32 - 3.0) * 0.2)
                    .collect();
                let mut d = vec![0.5f32; m * kk];
                dot(&mut d, kk, &a, n, m, &src, &offs, &reg, 2.0, accumulate);
                // The transposed kernel, where it runs, against the same sums.
                let a_t: Vec<f32> = (0..n * m).map(|j| a[(j % m) * n + j / m]).collect();
                let mut d_t = vec![0.5f32; m * kk];
                let ran = dot_t(&mut d_t, kk, &a_t, m, &src, &offs, &reg, 2.0, accumulate);
                if !ran {
                    d_t.copy_from_slice(&d);
                }
                for i in 0..m {
                    for r in 0..kk {
                        let mut want = 0f32;
                        for y in 0..rows {
                            for x in 0..cols {
                                want += a[i * n + y * cols + x] * src[offs[r] + at(y, x)];
                            }
                        }
                        let want = 0.5 * base + 2.0 * want;
                        assert!(
                            (d[i * kk + r] - want).abs() < 1e-3,
                            "dot {m} {kk} {rows}x{cols}"
                        );
                        assert!(
                            (d_t[i * kk + r] - want).abs() < 1e-3,
                            "dot_t {m} {kk} {rows}x{cols}"
                        );
                    }
                }
            }
        }
    }
}
