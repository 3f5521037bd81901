//! Conv4b in the frequency domain, for inference: a 2-D discrete Fourier transform of its
//! input (`tc` maps of `n x n`, `n` = Conv4a's output side), a product per frequency with
//! the kernels' transforms, and the inverse transform of the `nw x nw` valid outputs.
//!
//! A valid correlation with a `k x k` kernel reads no input index past `n - 1`, so the
//! circular correlation of period `n` gives it exactly: no padding. Each transform is a
//! matrix product with a table of `cos` / `sin` (`n` = 19 is prime: no FFT to gain), with
//! the channel as the vector lane, so every step is a block of broadcast multiply-adds:
//! 1.27 M multiply-adds per sample at Table A1's sizes against 4.72 M for the direct
//! convolution. The kernels' transform (with the conjugate of the correlation theorem and
//! `1 / n^2` folded in) is computed once per weight change, in `f64`.
//!
//! The sums differ from the direct convolution's by rounding only (tested within 1e-5 of
//! the output's scale). The kernels are AVX2 + FMA intrinsics; on other CPUs, and with
//! the portable kernels forced, the direct convolution runs instead, so evaluation there
//! rounds differently.

// Kernels index several parallel arrays with one counter.
#![allow(clippy::needless_range_loop)]

use super::Dims;

/// Lanes of one vector of channels.
const L: usize = 8;

/// Conv4b's kernels in the frequency domain, and the transforms' tables.
#[derive(Debug, Clone)]
pub(crate) struct Spectrum {
    n: usize,
    /// Frequencies kept along a row (the rest follow by symmetry): `n / 2 + 1`.
    nv: usize,
    nw: usize,
    ci: usize,
    co: usize,
    /// Row transform `(v, x)`: `cos`, `-sin` of `2 pi v x / n`.
    row_c: Vec<f32>,
    row_s: Vec<f32>,
    /// Column transform `(u, y)`: `cos`, `-sin` of `2 pi u y / n`.
    col_c: Vec<f32>,
    col_s: Vec<f32>,
    /// Inverse column transform `(y, u)` for the `nw` valid rows: `cos`, `+sin`.
    icol_c: Vec<f32>,
    icol_s: Vec<f32>,
    /// Inverse row transform `(x, v)` for the `nw` valid columns, with each frequency's
    /// weight in the Hermitian sum: `w cos`, `-w sin`.
    irow_c: Vec<f32>,
    irow_s: Vec<f32>,
    /// `[(u, v)][c][re, im][o]`: `conj(K^(u, v)) / n^2` of each kernel `(o, c)`.
    khat: Vec<f32>,
}

/// Buffers of [`conv`], grown to the largest chunk seen.
#[derive(Debug, Default)]
pub(crate) struct SpectralScratch {
    t: Vec<f32>,
    r: Vec<f32>,
    f: Vec<f32>,
    o: Vec<f32>,
    p: Vec<f32>,
    y: Vec<f32>,
}

fn table(rows: usize, cols: usize, n: usize, f: impl Fn(f64) -> f64) -> Vec<f32> {
    let mut t = Vec::with_capacity(rows * cols);
    for a in 0..rows {
        for b in 0..cols {
            let ang = 2.0 * std::f64::consts::PI * ((a * b) % n) as f64 / n as f64;
            t.push(f(ang) as f32);
        }
    }
    t
}

impl Spectrum {
    /// The transform of Conv4b's weights (`wc x tc x k x k`); `None` where the CPU lacks
    /// AVX2 or FMA, or the channel counts are not whole vectors (the direct convolution
    /// runs there). A `Spectrum` is thus proof that [`conv`] can run.
    pub(crate) fn new(d: &Dims, w4b: &[f32]) -> Option<Self> {
        let (n, k, ci, co) = (d.n4a, d.k, d.tc, d.wc);
        if !cpu_has_kernels()
            || !ci.is_multiple_of(L)
            || !co.is_multiple_of(L)
            || co > 2 * L
            || n < k
        {
            return None;
        }
        let nv = n / 2 + 1;
        let nw = n - k + 1;
        let weight = |v: usize| if v == 0 || 2 * v == n { 1.0 } else { 2.0 };
        let mut irow_c = Vec::with_capacity(nw * nv);
        let mut irow_s = Vec::with_capacity(nw * nv);
        for x in 0..nw {
            for v in 0..nv {
                let ang = 2.0 * std::f64::consts::PI * ((v * x) % n) as f64 / n as f64;
                irow_c.push((weight(v) * ang.cos()) as f32);
                irow_s.push((-weight(v) * ang.sin()) as f32);
            }
        }
        // K^(u, v) = sum_{i,j} w(i, j) e^{+2 pi i (u i + v j) / n} / n^2: the correlation's
        // conjugate, row by row then down the columns.
        let two_pi_n = 2.0 * std::f64::consts::PI / n as f64;
        let nb = n * nv;
        let mut khat = vec![0f32; nb * ci * 2 * co];
        let scale = 1.0 / (n * n) as f64;
        let mut q = vec![(0f64, 0f64); k * nv];
        for o in 0..co {
            for c in 0..ci {
                let w = &w4b[(o * ci + c) * k * k..(o * ci + c + 1) * k * k];
                for i in 0..k {
                    for v in 0..nv {
                        let (mut re, mut im) = (0.0, 0.0);
                        for j in 0..k {
                            let ang = two_pi_n * ((v * j) % n) as f64;
                            re += w[i * k + j] as f64 * ang.cos();
                            im += w[i * k + j] as f64 * ang.sin();
                        }
                        q[i * nv + v] = (re, im);
                    }
                }
                for u in 0..n {
                    for v in 0..nv {
                        let (mut re, mut im) = (0.0, 0.0);
                        for i in 0..k {
                            let ang = two_pi_n * ((u * i) % n) as f64;
                            let (cs, sn) = (ang.cos(), ang.sin());
                            let (qr, qi) = q[i * nv + v];
                            re += qr * cs - qi * sn;
                            im += qr * sn + qi * cs;
                        }
                        let at = ((u * nv + v) * ci + c) * 2 * co;
                        khat[at + o] = (re * scale) as f32;
                        khat[at + co + o] = (im * scale) as f32;
                    }
                }
            }
        }
        Some(Self {
            n,
            nv,
            nw,
            ci,
            co,
            row_c: table(nv, n, n, f64::cos),
            row_s: table(nv, n, n, |a| -a.sin()),
            col_c: table(n, n, n, f64::cos),
            col_s: table(n, n, n, |a| -a.sin()),
            icol_c: table(nw, n, n, f64::cos),
            icol_s: table(nw, n, n, f64::sin),
            irow_c,
            irow_s,
            khat,
        })
    }
}

/// Conv4b on `count` samples: `out (count x co x nw^2) = bias + conv(a (count x ci x
/// n^2))`. The samples share each frequency's pass over the kernels' transform.
pub(crate) fn conv(
    sp: &Spectrum,
    a: &[f32],
    count: usize,
    bias: &[f32],
    out: &mut [f32],
    sc: &mut SpectralScratch,
) {
    let Spectrum {
        n, nv, nw, ci, co, ..
    } = *sp;
    let (per_in, per_out) = (ci * n * n, co * nw * nw);
    assert!(a.len() >= count * per_in && out.len() >= count * per_out && bias.len() >= co);
    #[cfg(target_arch = "x86_64")]
    {
        let nb = n * nv;
        let grow = |v: &mut Vec<f32>, len: usize| {
            if v.len() < len {
                v.resize(len, 0.0);
            }
        };
        grow(&mut sc.t, n * n * ci);
        grow(&mut sc.r, nb * 2 * ci);
        grow(&mut sc.f, count * nb * 2 * ci);
        grow(&mut sc.o, count * nb * 2 * co);
        grow(&mut sc.p, nw * nv * 2 * co);
        grow(&mut sc.y, nw * nw * co);
        let (fs, os) = (nb * 2 * ci, nb * 2 * co);
        // SAFETY (the blocks below): a `Spectrum` exists only where the CPU has AVX2 and
        // FMA, and every buffer has the length its step reads or writes (sized above and
        // in `Spectrum::new`).
        for s in 0..count {
            channels_last(
                &a[s * per_in..(s + 1) * per_in],
                ci,
                &mut sc.t[..n * n * ci],
            );
            let f = &mut sc.f[s * fs..(s + 1) * fs];
            unsafe {
                avx2::rows_forward(sp, &sc.t, &mut sc.r);
                avx2::columns(&sc.r, f, n, n, nv, ci, &sp.col_c, &sp.col_s);
            }
        }
        unsafe { avx2::pointwise(sp, &sc.f[..count * fs], count, &mut sc.o[..count * os]) };
        for s in 0..count {
            let o = &sc.o[s * os..(s + 1) * os];
            unsafe {
                avx2::columns(o, &mut sc.p, n, nw, nv, co, &sp.icol_c, &sp.icol_s);
                avx2::rows_inverse(sp, &sc.p, &mut sc.y);
            }
            let dst = &mut out[s * per_out..(s + 1) * per_out];
            channels_first(&sc.y[..nw * nw * co], co, bias, dst);
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        let _ = (a, bias, out, sc);
        unreachable!("a Spectrum is made only on x86-64 with AVX2 and FMA");
    }
}

/// Whether the CPU has what [`conv`]'s kernels need.
fn cpu_has_kernels() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma")
    }
    #[cfg(not(target_arch = "x86_64"))]
    false
}

/// Whether Conv4b runs in the frequency domain here: the CPU has the kernels and the
/// portable kernels are not forced.
pub(crate) fn available() -> bool {
    !super::simd::portable_kernels() && cpu_has_kernels()
}

/// `t[p][c] = a[c][p]` for `c < ci` (a multiple of `L`), 8 x 8 blocks at a time.
fn channels_last(a: &[f32], ci: usize, t: &mut [f32]) {
    let np = a.len() / ci;
    let whole = np / L * L;
    for cb in (0..ci).step_by(L) {
        for p0 in (0..whole).step_by(L) {
            let mut blk = [[0f32; L]; L];
            for (c, row) in blk.iter_mut().enumerate() {
                row.copy_from_slice(&a[(cb + c) * np + p0..(cb + c) * np + p0 + L]);
            }
            for j in 0..L {
                let dst = &mut t[(p0 + j) * ci + cb..(p0 + j) * ci + cb + L];
                for c in 0..L {
                    dst[c] = blk[c][j];
                }
            }
        }
        for p in whole..np {
            for c in 0..L {
                t[p * ci + cb + c] = a[(cb + c) * np + p];
            }
        }
    }
}

/// `out[o][p] = y[p][o] + bias[o]`.
fn channels_first(y: &[f32], co: usize, bias: &[f32], out: &mut [f32]) {
    let np = y.len() / co;
    for (p, row) in y.chunks_exact(co).enumerate() {
        for (o, &v) in row.iter().enumerate() {
            out[o * np + p] = v + bias[o];
        }
    }
}

/// The four transforms' kernels: blocks of `G` outputs x 8 channels in registers, one
/// broadcast table value against a vector of channels per multiply-add.
#[cfg(target_arch = "x86_64")]
mod avx2 {
    use std::arch::x86_64::*;

    use super::{L, Spectrum};

    /// Calls `$blk::<G>(args)` for blocks of `G` <= 4 of `$total` outputs, `$a0` the
    /// first of each.
    macro_rules! blocks {
        ($total:expr, |$a0:ident| $blk:ident($($arg:expr),*)) => {{
            let mut $a0 = 0;
            while $a0 < $total {
                let g = ($total - $a0).min(4);
                // SAFETY: the caller's bounds and enabled features hold for each block.
                unsafe {
                    match g {
                        4 => $blk::<4>($($arg),*),
                        3 => $blk::<3>($($arg),*),
                        2 => $blk::<2>($($arg),*),
                        _ => $blk::<1>($($arg),*),
                    }
                }
                $a0 += g;
            }
        }};
    }

    /// `r[(y, v)][re, im][c] = sum_x t[(y, x)][c] e^{-2 pi i v x / n}`.
    #[target_feature(enable = "avx2,fma")]
    pub(super) unsafe fn rows_forward(sp: &Spectrum, t: &[f32], r: &mut [f32]) {
        let (n, nv, ci) = (sp.n, sp.nv, sp.ci);
        assert!(t.len() >= n * n * ci && r.len() >= n * nv * 2 * ci);
        for y in 0..n {
            for cb in (0..ci).step_by(L) {
                blocks!(nv, |v0| rows_forward_block(sp, t, r, y, cb, v0));
            }
        }
    }

    #[target_feature(enable = "avx2,fma")]
    unsafe fn rows_forward_block<const G: usize>(
        sp: &Spectrum,
        t: &[f32],
        r: &mut [f32],
        y: usize,
        cb: usize,
        v0: usize,
    ) {
        let (n, nv, ci) = (sp.n, sp.nv, sp.ci);
        let (tc, ts) = (sp.row_c.as_ptr(), sp.row_s.as_ptr());
        let mut re = [_mm256_setzero_ps(); G];
        let mut im = [_mm256_setzero_ps(); G];
        // SAFETY (this function): `t` holds `n * n` rows of `ci`, `r` `n * nv` of `2 ci`,
        // the tables `nv x n` (the caller's assert and `Spectrum::new`).
        for x in 0..n {
            let tv = unsafe { _mm256_loadu_ps(t.as_ptr().add((y * n + x) * ci + cb)) };
            for g in 0..G {
                let i = (v0 + g) * n + x;
                let (c, s) = unsafe { (_mm256_set1_ps(*tc.add(i)), _mm256_set1_ps(*ts.add(i))) };
                re[g] = _mm256_fmadd_ps(c, tv, re[g]);
                im[g] = _mm256_fmadd_ps(s, tv, im[g]);
            }
        }
        for g in 0..G {
            let at = (y * nv + v0 + g) * 2 * ci + cb;
            unsafe {
                _mm256_storeu_ps(r.as_mut_ptr().add(at), re[g]);
                _mm256_storeu_ps(r.as_mut_ptr().add(at + ci), im[g]);
            }
        }
    }

    /// A complex transform down the columns, for every frequency `v < nv` and lane of `nc`:
    /// `dst[(a, v)][re, im] = sum_b src[(b, v)] (tc[a, b] + i ts[a, b])`, `a < na`, `b < nb`.
    #[target_feature(enable = "avx2,fma")]
    #[allow(clippy::too_many_arguments)]
    pub(super) unsafe fn columns(
        src: &[f32],
        dst: &mut [f32],
        nb: usize,
        na: usize,
        nv: usize,
        nc: usize,
        tc: &[f32],
        ts: &[f32],
    ) {
        assert!(src.len() >= nb * nv * 2 * nc && dst.len() >= na * nv * 2 * nc);
        assert!(tc.len() >= na * nb && ts.len() >= na * nb && nc.is_multiple_of(L));
        for v in 0..nv {
            for cb in (0..nc).step_by(L) {
                blocks!(na, |a0| columns_block((
                    src, &mut *dst, nb, nv, nc, tc, ts, v, cb, a0
                )));
            }
        }
    }

    type ColumnArgs<'a> = (
        &'a [f32],
        &'a mut [f32],
        usize,
        usize,
        usize,
        &'a [f32],
        &'a [f32],
        usize,
        usize,
        usize,
    );

    #[target_feature(enable = "avx2,fma")]
    unsafe fn columns_block<const G: usize>(args: ColumnArgs<'_>) {
        let (src, dst, nb, nv, nc, tc, ts, v, cb, a0) = args;
        let mut re = [_mm256_setzero_ps(); G];
        let mut im = [_mm256_setzero_ps(); G];
        // SAFETY (this function): bounded by the caller's asserts.
        for b in 0..nb {
            let at = (b * nv + v) * 2 * nc + cb;
            let (xr, xi) = unsafe {
                (
                    _mm256_loadu_ps(src.as_ptr().add(at)),
                    _mm256_loadu_ps(src.as_ptr().add(at + nc)),
                )
            };
            for g in 0..G {
                let i = (a0 + g) * nb + b;
                let (c, s) = unsafe {
                    (
                        _mm256_set1_ps(*tc.as_ptr().add(i)),
                        _mm256_set1_ps(*ts.as_ptr().add(i)),
                    )
                };
                re[g] = _mm256_fmadd_ps(c, xr, _mm256_fnmadd_ps(s, xi, re[g]));
                im[g] = _mm256_fmadd_ps(c, xi, _mm256_fmadd_ps(s, xr, im[g]));
            }
        }
        for g in 0..G {
            let at = ((a0 + g) * nv + v) * 2 * nc + cb;
            unsafe {
                _mm256_storeu_ps(dst.as_mut_ptr().add(at), re[g]);
                _mm256_storeu_ps(dst.as_mut_ptr().add(at + nc), im[g]);
            }
        }
    }

    /// `o[s][bin][re, im][o] = sum_c khat[bin][c][o] f[s][bin][c]` (complex), for `co` of
    /// 8 or 16 output channels, two samples per pass over a frequency's kernels.
    #[target_feature(enable = "avx2,fma")]
    pub(super) unsafe fn pointwise(sp: &Spectrum, f: &[f32], count: usize, out: &mut [f32]) {
        let (ci, co) = (sp.ci, sp.co);
        let nb = sp.n * sp.nv;
        let halves = co / L;
        assert!((1..=2).contains(&halves) && co.is_multiple_of(L));
        assert!(f.len() >= count * nb * 2 * ci && out.len() >= count * nb * 2 * co);
        assert!(sp.khat.len() >= nb * ci * 2 * co);
        for bin in 0..nb {
            let mut s0 = 0;
            while s0 < count {
                let args = (sp, f, &mut *out, bin, s0);
                // SAFETY: in bounds by the asserts; the features are enabled.
                unsafe {
                    match (count - s0 >= 2, halves == 2) {
                        (true, true) => pointwise_block::<2, 2>(args),
                        (true, false) => pointwise_block::<2, 1>(args),
                        (false, true) => pointwise_block::<1, 2>(args),
                        (false, false) => pointwise_block::<1, 1>(args),
                    }
                }
                s0 += 2;
            }
        }
    }

    #[target_feature(enable = "avx2,fma")]
    unsafe fn pointwise_block<const S: usize, const H: usize>(
        args: (&Spectrum, &[f32], &mut [f32], usize, usize),
    ) {
        let (sp, f, out, bin, s0) = args;
        let (ci, co) = (sp.ci, sp.co);
        let nb = sp.n * sp.nv;
        let (fs, os) = (nb * 2 * ci, nb * 2 * co);
        let z = _mm256_setzero_ps();
        let (mut re, mut im) = ([[z; H]; S], [[z; H]; S]);
        // SAFETY (this function): bounded by the caller's asserts.
        let k0 = unsafe { sp.khat.as_ptr().add(bin * ci * 2 * co) };
        let f0 = unsafe { f.as_ptr().add(s0 * fs + bin * 2 * ci) };
        for c in 0..ci {
            let k = unsafe { k0.add(c * 2 * co) };
            let mut kr = [z; H];
            let mut ki = [z; H];
            for h in 0..H {
                unsafe {
                    kr[h] = _mm256_loadu_ps(k.add(h * L));
                    ki[h] = _mm256_loadu_ps(k.add(co + h * L));
                }
            }
            for s in 0..S {
                let (fr, fi) = unsafe {
                    let fp = f0.add(s * fs + c);
                    (_mm256_set1_ps(*fp), _mm256_set1_ps(*fp.add(ci)))
                };
                for h in 0..H {
                    re[s][h] = _mm256_fmadd_ps(kr[h], fr, _mm256_fnmadd_ps(ki[h], fi, re[s][h]));
                    im[s][h] = _mm256_fmadd_ps(kr[h], fi, _mm256_fmadd_ps(ki[h], fr, im[s][h]));
                }
            }
        }
        for s in 0..S {
            for h in 0..H {
                let at = (s0 + s) * os + bin * 2 * co + h * L;
                unsafe {
                    _mm256_storeu_ps(out.as_mut_ptr().add(at), re[s][h]);
                    _mm256_storeu_ps(out.as_mut_ptr().add(at + co), im[s][h]);
                }
            }
        }
    }

    /// `y[(y, x)][o] = sum_v p[(y, v)][re] wc[x, v] + p[(y, v)][im] ws[x, v]` over the
    /// valid columns (the Hermitian half's real sum).
    #[target_feature(enable = "avx2,fma")]
    pub(super) unsafe fn rows_inverse(sp: &Spectrum, p: &[f32], out: &mut [f32]) {
        let (nv, nw, co) = (sp.nv, sp.nw, sp.co);
        assert!(p.len() >= nw * nv * 2 * co && out.len() >= nw * nw * co);
        for y in 0..nw {
            for cb in (0..co).step_by(L) {
                blocks!(nw, |x0| rows_inverse_block(sp, p, out, y, cb, x0));
            }
        }
    }

    #[target_feature(enable = "avx2,fma")]
    unsafe fn rows_inverse_block<const G: usize>(
        sp: &Spectrum,
        p: &[f32],
        out: &mut [f32],
        y: usize,
        cb: usize,
        x0: usize,
    ) {
        let (nv, nw, co) = (sp.nv, sp.nw, sp.co);
        let (tc, ts) = (sp.irow_c.as_ptr(), sp.irow_s.as_ptr());
        let mut re = [_mm256_setzero_ps(); G];
        let mut im = [_mm256_setzero_ps(); G];
        // SAFETY (this function): bounded by the caller's assert and `Spectrum::new`.
        for v in 0..nv {
            let at = (y * nv + v) * 2 * co + cb;
            let (pr, pi) = unsafe {
                (
                    _mm256_loadu_ps(p.as_ptr().add(at)),
                    _mm256_loadu_ps(p.as_ptr().add(at + co)),
                )
            };
            for g in 0..G {
                let i = (x0 + g) * nv + v;
                let (c, s) = unsafe { (_mm256_set1_ps(*tc.add(i)), _mm256_set1_ps(*ts.add(i))) };
                re[g] = _mm256_fmadd_ps(c, pr, re[g]);
                im[g] = _mm256_fmadd_ps(s, pi, im[g]);
            }
        }
        for g in 0..G {
            unsafe {
                _mm256_storeu_ps(
                    out.as_mut_ptr().add((y * nw + x0 + g) * co + cb),
                    _mm256_add_ps(re[g], im[g]),
                )
            };
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::TrackerNetConfig;
    use crate::fast::spatial::tests::noise;

    /// The valid correlation, summed in `f64`.
    fn direct(d: &Dims, w: &[f32], a: &[f32], bias: &[f32]) -> Vec<f64> {
        let (n, k, ci, co, nw) = (d.n4a, d.k, d.tc, d.wc, d.nw);
        let mut out = vec![0f64; co * nw * nw];
        for o in 0..co {
            for y in 0..nw {
                for x in 0..nw {
                    let mut s = bias[o] as f64;
                    for c in 0..ci {
                        for i in 0..k {
                            for j in 0..k {
                                s += w[((o * ci + c) * k + i) * k + j] as f64
                                    * a[c * n * n + (y + i) * n + x + j] as f64;
                            }
                        }
                    }
                    out[(o * nw + y) * nw + x] = s;
                }
            }
        }
        out
    }

    #[test]
    fn the_frequency_domain_conv4b_is_the_direct_one_within_rounding() {
        for (image, tc, wc) in [(64, 32, 16), (32, 8, 8), (40, 16, 8), (70, 8, 16)] {
            let cfg = TrackerNetConfig {
                image_size: image,
                temporal_channels: tc,
                w_channels: wc,
                ..TrackerNetConfig::default()
            };
            let d = Dims::new(&cfg);
            let w = noise(d.wc * d.tc * d.k * d.k, 5);
            let a: Vec<f32> = noise(d.tc * d.n4a * d.n4a, 7)
                .iter()
                .map(|v| v.max(0.0))
                .collect();
            let bias = noise(d.wc, 9);
            let Some(sp) = Spectrum::new(&d, &w) else {
                assert!(
                    !cpu_has_kernels(),
                    "whole vectors on a CPU with the kernels"
                );
                return; // no AVX2 + FMA here: the direct convolution runs
            };
            let mut out = vec![f32::NAN; d.wc * d.nw * d.nw];
            conv(&sp, &a, 1, &bias, &mut out, &mut SpectralScratch::default());
            let want = direct(&d, &w, &a, &bias);
            let scale = want.iter().fold(0f64, |m, v| m.max(v.abs()));
            let err = out
                .iter()
                .zip(&want)
                .fold(0f64, |m, (&o, &w)| m.max((o as f64 - w).abs()));
            assert!(err <= 1e-5 * scale, "{image} {tc} {wc}: {err} of {scale}");
        }
    }

    #[test]
    fn channel_counts_that_are_not_whole_vectors_keep_the_direct_convolution() {
        let cfg = TrackerNetConfig {
            temporal_channels: 12,
            ..TrackerNetConfig::default()
        };
        let d = Dims::new(&cfg);
        assert!(Spectrum::new(&d, &vec![0.0; d.wc * d.tc * d.k * d.k]).is_none());
    }
}
