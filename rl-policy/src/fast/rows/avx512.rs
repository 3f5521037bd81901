use std::arch::x86_64::*;

use super::{Mat, MatMut, Seg, Windows};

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
    let mk: [__mmask16; 4] = std::array::from_fn(|v| if v < nv { mask(segs[v].len) } else { 0 });
    let so: [usize; 4] = std::array::from_fn(|v| if v < nv { segs[v].src } else { 0 });
    let mut acc: [[__m512; 4]; MR] = std::array::from_fn(|i| [_mm512_set1_ps(bias[i]); 4]);
    for (r, &off) in offs.iter().enumerate() {
        // SAFETY (this function): masked-off lanes are not touched; the caller bounds
        // every segment of every tap within `src`, and rows `i < MR` within `w`, `out`.
        let b: [__m512; 4] =
            std::array::from_fn(|v| unsafe { _mm512_maskz_loadu_ps(mk[v], src.add(off + so[v])) });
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
        let av: [__m512; MR] =
            std::array::from_fn(|i| unsafe { _mm512_maskz_loadu_ps(mk, a.add(i * lda + sg.at)) });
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
                            4 => {
                                dot_block::<$mr, 4>(d, ldd, ap, lda, s, o, segs, scale, accumulate)
                            }
                            3 => {
                                dot_block::<$mr, 3>(d, ldd, ap, lda, s, o, segs, scale, accumulate)
                            }
                            2 => {
                                dot_block::<$mr, 2>(d, ldd, ap, lda, s, o, segs, scale, accumulate)
                            }
                            _ => {
                                dot_block::<$mr, 1>(d, ldd, ap, lda, s, o, segs, scale, accumulate)
                            }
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
