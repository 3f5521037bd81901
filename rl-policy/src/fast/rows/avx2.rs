//! The same blocked sums with 8-lane registers: a segment of up to 16 values is two
//! halves, each loaded under a lane mask (masked-off lanes are never read).
use std::arch::x86_64::*;

use super::{Mat, MatMut, Seg, Windows};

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
pub(super) unsafe fn fwd(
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
    let (src, offs, segs) = (x.src, x.offs, &x.reg.segs[..]);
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
                            fwd_block::<$mr, true>(o, ldo, wp, ldw, s, offs, sg, bias, accumulate)
                        } else {
                            fwd_block::<$mr, false>(o, ldo, wp, ldw, s, offs, sg, bias, accumulate)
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
pub(super) unsafe fn fwd_t(out: MatMut<'_>, wt: &[f32], m: usize, x: Windows<'_>, bias: &[f32]) {
    let MatMut { data: out, ld: ldo } = out;
    let (src, offs, segs) = (x.src, x.offs, &x.reg.segs[..]);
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
pub(super) unsafe fn dot_t(
    dst: MatMut<'_>,
    at: &[f32],
    m: usize,
    x: Windows<'_>,
    scale: f32,
    accumulate: bool,
) {
    let MatMut { data: dst, ld: ldd } = dst;
    let (src, offs, segs) = (x.src, x.offs, &x.reg.segs[..]);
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
pub(super) unsafe fn dot(
    dst: MatMut<'_>,
    a: Mat<'_>,
    x: Windows<'_>,
    scale: f32,
    accumulate: bool,
) {
    let (
        MatMut { data: dst, ld: ldd },
        Mat {
            data: a,
            ld: lda,
            m,
        },
    ) = (dst, a);
    let (src, offs, segs) = (x.src, x.offs, &x.reg.segs[..]);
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
