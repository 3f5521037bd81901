//! The temporal features encoder and the heads, fused per sample: the difference stack
//! (Concat of Table A1) folded into Conv4a's weights, Conv4a + ReLU, Conv4b + Tanh (the
//! map W), Fc1 + ReLU, the actor FC2a-c and the critic FC3a-b, forward and backward.

// Kernels index several parallel arrays with one counter.
#![allow(clippy::needless_range_loop)]

use std::sync::Arc;

use super::Dims;
use super::gemm::{Mat, affine_few, matmul};
use super::rows;
use super::simd::dispatch;
use super::spectral::{self, SpectralScratch, Spectrum};

mod backward;

use backward::backward_imp;
pub(crate) use backward::{TActsRef, TGrads};

dispatch! {
    /// Forward pass for a chunk of samples (see `forward_imp`).
    pub(crate) fn forward => forward_imp(d: &Dims, p: &TParams<'_>, z: ZSrc<'_>, s0: usize, count: usize, acts: &mut TActsChunk<'_>, sc: &mut TemporalScratch)
}

dispatch! {
    /// Backward pass for a chunk of samples (see `backward_imp`).
    pub(crate) fn backward => backward_imp(d: &Dims, p: &TParams<'_>, o: &TOffsets, z: ZSrc<'_>, s0: usize, count: usize, acts: &TActsRef<'_>, up: &TGrads<'_>, grad: &mut [f32], dz: &mut [f32], sc: &mut TemporalScratch)
}

/// The temporal encoder's and heads' weights: views into the flat parameter vector.
pub(crate) struct TParams<'a> {
    /// A lone sample's two convolutions split by rows over two threads.
    pub split_lone: bool,
    /// Conv4a's weights folded over the difference stack (see [`fold_conv4a`]).
    pub w4a_eff: Arc<Vec<f32>>,
    /// The same folded weights transposed, `(f k k) x tc`, for [`rows::fwd_t`].
    pub w4a_t: Arc<Vec<f32>>,
    pub b4a: &'a [f32],
    pub w4b: &'a [f32],
    /// Conv4b's weights transposed, `(tc k k) x wc`, for [`rows::fwd_t`].
    pub w4b_t: Arc<Vec<f32>>,
    /// Conv4b's kernels in the frequency domain, where it runs there (evaluation).
    pub w4b_hat: Option<Arc<Spectrum>>,
    pub b4b: &'a [f32],
    pub fc1: &'a [f32],
    pub fc1b: &'a [f32],
    pub a0: &'a [f32],
    pub a0b: &'a [f32],
    pub a2: &'a [f32],
    pub a2b: &'a [f32],
    pub a4: &'a [f32],
    pub a4b: &'a [f32],
    pub c0: &'a [f32],
    pub c0b: &'a [f32],
    pub c2: &'a [f32],
    pub c2b: &'a [f32],
}

/// Offsets of the same tensors in a flat gradient vector.
#[derive(Debug, Clone)]
pub(crate) struct TOffsets {
    pub w4a: usize,
    pub b4a: usize,
    pub w4b: usize,
    pub b4b: usize,
    pub fc1: usize,
    pub fc1b: usize,
    pub a0: usize,
    pub a0b: usize,
    pub a2: usize,
    pub a2b: usize,
    pub a4: usize,
    pub a4b: usize,
    pub c0: usize,
    pub c0b: usize,
    pub c2: usize,
    pub c2b: usize,
}

/// What the backward pass needs from the forward pass, per sample of a batch.
#[derive(Debug, Default)]
pub(crate) struct TActs {
    /// Conv4a + ReLU, `tc x n4a^2` per sample.
    pub a4: Vec<f32>,
    /// W (after tanh), flattened, per sample.
    pub w: Vec<f32>,
    /// Fc1 + ReLU.
    pub feat: Vec<f32>,
    /// Actor hidden layers.
    pub h0: Vec<f32>,
    pub h1: Vec<f32>,
    /// Actor output (after tanh).
    pub mean: Vec<f32>,
    /// Critic hidden layer.
    pub c1: Vec<f32>,
    /// Value.
    pub value: Vec<f32>,
}

impl TActs {
    /// Activations for `b` samples, buffers from `take`.
    pub fn with(d: &Dims, b: usize, take: &mut dyn FnMut(usize) -> Vec<f32>) -> Self {
        Self {
            a4: take(b * d.tc * d.n4a * d.n4a),
            w: take(b * d.flat_w),
            feat: take(b * d.fd),
            h0: take(b * d.h0),
            h1: take(b * d.h1),
            mean: take(b * d.a),
            c1: take(b * d.ch),
            value: take(b),
        }
    }

    /// The buffers, to reuse.
    pub fn into_buffers(self) -> [Vec<f32>; 8] {
        [
            self.a4, self.w, self.feat, self.h0, self.h1, self.mean, self.c1, self.value,
        ]
    }
}

/// One worker's buffers for the temporal encoder.
#[derive(Debug)]
pub(crate) struct TemporalScratch {
    t: Vec<f32>,
    col4a: Vec<f32>,
    dcol: Vec<f32>,
    dw: Vec<f32>,
    /// `dw` transposed (positions x channels), for [`rows::dot_t`].
    dwt: Vec<f32>,
    da4: Vec<f32>,
    phase: Vec<f32>,
    /// The frames split into their `stride x stride` phases (`f x st x st` planes of
    /// `pw x pw`), so that the strided Conv4a is a stride-1 window product: its taps
    /// `(c, ky, kx)` as offsets into the planes, and its output window.
    planes: Vec<f32>,
    offs4a: Vec<usize>,
    reg4a: rows::Region,
    /// The gradient of the folded Conv4a weights, summed over a chunk's samples.
    dw4a_eff: Vec<f32>,
    /// Conv4b's output on the full-width grid (`wc x nw * n4a`), and Conv4a's output
    /// padded by `k` values so that every full-width row of the im2col is in bounds.
    wfull: Vec<f32>,
    pad: Vec<f32>,
    /// Conv4b's taps `(c, ky, kx)` as offsets into the padded Conv4a output, and its
    /// output window (`nw x nw` of a row stride `n4a` input).
    offs4b: Vec<usize>,
    reg4b: rows::Region,
    /// Conv4a's and Conv4b's output windows in two bands of rows, and a buffer per band:
    /// one sample's convolutions split over two threads.
    bands4a: [rows::Region; 2],
    bands4b: [rows::Region; 2],
    band_out: [Vec<f32>; 2],
    /// Conv4b in the frequency domain.
    spec: SpectralScratch,
    // Per chunk of samples.
    dm: Vec<f32>,
    d1: Vec<f32>,
    d0: Vec<f32>,
    dc: Vec<f32>,
    dfeat: Vec<f32>,
    dflat: Vec<f32>,
}

impl TemporalScratch {
    pub fn new(d: &Dims, chunk: usize) -> Self {
        let k2 = d.k * d.k;
        let na = d.n4a * d.n4a;
        let pw = d.side.div_ceil(d.stride);
        Self {
            t: vec![0.0; d.f * d.hw],
            col4a: vec![0.0; d.f * k2 * na],
            dcol: vec![0.0; (d.f * k2 * na).max(d.tc * k2 * d.nw * d.n4a)],
            dw: vec![0.0; d.flat_w],
            dwt: vec![0.0; d.flat_w],
            da4: vec![0.0; d.tc * na],
            phase: vec![0.0; d.f * d.side * d.stride * d.side.div_ceil(d.stride)],
            planes: vec![0.0; d.f * d.stride * d.stride * pw * pw],
            offs4a: (0..d.f * k2)
                .map(|r| {
                    let (c, ky, kx) = (r / k2, r % k2 / d.k, r % d.k);
                    let plane = (c * d.stride + ky % d.stride) * d.stride + kx % d.stride;
                    plane * pw * pw + (ky / d.stride) * pw + kx / d.stride
                })
                .collect(),
            reg4a: rows::Region::new(d.n4a, d.n4a, d.n4a, pw),
            dw4a_eff: vec![0.0; d.tc * d.f * k2],
            wfull: vec![0.0; d.wc * d.nw * d.n4a],
            pad: vec![0.0; d.tc * na + d.k],
            offs4b: (0..d.tc * k2)
                .map(|r| (r / k2) * na + (r % k2 / d.k) * d.n4a + r % d.k)
                .collect(),
            reg4b: rows::Region::new(d.nw, d.nw, d.nw, d.n4a),
            bands4a: [
                rows::Region::band(0, d.n4a / 2, d.n4a, pw),
                rows::Region::band(d.n4a / 2, d.n4a, d.n4a, pw),
            ],
            bands4b: [
                rows::Region::band(0, d.nw / 2, d.nw, d.n4a),
                rows::Region::band(d.nw / 2, d.nw, d.nw, d.n4a),
            ],
            band_out: [0, 1].map(|_| vec![0.0; (d.tc * na).max(d.wc * d.nw * d.nw)]),
            spec: SpectralScratch::default(),
            dm: vec![0.0; chunk * d.a],
            d1: vec![0.0; chunk * d.h1],
            d0: vec![0.0; chunk * d.h0],
            dc: vec![0.0; chunk * d.ch],
            dfeat: vec![0.0; chunk * d.fd],
            dflat: vec![0.0; chunk * d.flat_w],
        }
    }
}

/// im2col of a `ch x n x n` map for a `k x k` kernel with stride `st`, no padding. With a
/// stride, each input row is first split into its `st` phases (`phase`, scratch), so every
/// copy is a contiguous run of `no` values.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn im2col(
    src: &[f32],
    ch: usize,
    n: usize,
    k: usize,
    st: usize,
    no: usize,
    col: &mut [f32],
    phase: &mut [f32],
) {
    let hw = n * n;
    let cols = no * no;
    let pw = n.div_ceil(st);
    if st > 1 {
        for c in 0..ch {
            for y in 0..n {
                let row = &src[c * hw + y * n..c * hw + (y + 1) * n];
                let out = &mut phase[(c * n + y) * st * pw..(c * n + y + 1) * st * pw];
                for (x, &v) in row.iter().enumerate() {
                    out[(x % st) * pw + x / st] = v;
                }
            }
        }
    }
    for c in 0..ch {
        for ky in 0..k {
            for kx in 0..k {
                let row = &mut col[((c * k + ky) * k + kx) * cols..][..cols];
                for oy in 0..no {
                    let out = &mut row[oy * no..(oy + 1) * no];
                    let y = oy * st + ky;
                    if st == 1 {
                        let base = c * hw + y * n + kx;
                        out.copy_from_slice(&src[base..base + no]);
                    } else {
                        let base = (c * n + y) * st * pw + (kx % st) * pw + kx / st;
                        out.copy_from_slice(&phase[base..base + no]);
                    }
                }
            }
        }
    }
}

/// The adjoint of [`im2col`]: accumulates `col` back onto `dst` (zeroed first).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn col2im(
    col: &[f32],
    ch: usize,
    n: usize,
    k: usize,
    st: usize,
    no: usize,
    dst: &mut [f32],
    phase: &mut [f32],
) {
    let hw = n * n;
    let cols = no * no;
    let pw = n.div_ceil(st);
    if st > 1 {
        phase[..ch * n * st * pw].fill(0.0);
    } else {
        dst[..ch * hw].fill(0.0);
    }
    for c in 0..ch {
        for ky in 0..k {
            for kx in 0..k {
                let row = &col[((c * k + ky) * k + kx) * cols..][..cols];
                for oy in 0..no {
                    let src = &row[oy * no..(oy + 1) * no];
                    let y = oy * st + ky;
                    let out = if st == 1 {
                        let base = c * hw + y * n + kx;
                        &mut dst[base..base + no]
                    } else {
                        let base = (c * n + y) * st * pw + (kx % st) * pw + kx / st;
                        &mut phase[base..base + no]
                    };
                    for (o, &v) in out.iter_mut().zip(src) {
                        *o += v;
                    }
                }
            }
        }
    }
    if st > 1 {
        for c in 0..ch {
            for y in 0..n {
                let ph = &phase[(c * n + y) * st * pw..(c * n + y + 1) * st * pw];
                let out = &mut dst[c * hw + y * n..c * hw + (y + 1) * n];
                for (x, o) in out.iter_mut().enumerate() {
                    *o = ph[(x % st) * pw + x / st];
                }
            }
        }
    }
}

/// The adjoint of a stride-1 `k x k` im2col on the full-width grid (output rows `0..no`,
/// columns `0..n`, each im2col row one contiguous run of `no * n` values of the input
/// padded by `k`): accumulates `col` onto `dst`. Garbage columns must carry zero gradient.
#[inline(always)]
fn col2im_wide(
    col: &[f32],
    ch: usize,
    n: usize,
    k: usize,
    no: usize,
    pad: &mut [f32],
    dst: &mut [f32],
) {
    let hw = n * n;
    let len = no * n;
    pad[..ch * hw + k].fill(0.0);
    for c in 0..ch {
        for ky in 0..k {
            for kx in 0..k {
                let base = c * hw + ky * n + kx;
                let src = &col[((c * k + ky) * k + kx) * len..][..len];
                for (o, &v) in pad[base..base + len].iter_mut().zip(src) {
                    *o += v;
                }
            }
        }
    }
    dst[..ch * hw].copy_from_slice(&pad[..ch * hw]);
}

/// `tanh(x)` from [`fast_exp`](super::spatial::fast_exp): `1 - 2 / (exp(2x) + 1)`, and
/// `x (1 - x^2 / 3)` where that loses precision (|x| < 0.01).
#[inline(always)]
fn fast_tanh(x: f32) -> f32 {
    let t = 1.0 - 2.0 / (super::spatial::fast_exp(2.0 * x) + 1.0);
    if x.abs() < 0.01 {
        x * (1.0 - x * x / 3.0)
    } else {
        t
    }
}

/// Each sample's frames' Z, `b x f x hw`.
#[derive(Clone, Copy)]
pub(crate) struct ZSrc<'a> {
    pub z: &'a [f32],
}

impl<'a> ZSrc<'a> {
    fn get(&self, d: &Dims, s: usize, k: usize) -> &'a [f32] {
        let u = s * d.f + k;
        &self.z[u * d.hw..(u + 1) * d.hw]
    }
}

/// The stacked channel (Concat of Table A1: for frames `f-1` down to `0`, the frame, then
/// its difference from the one before) and frame `j`'s coefficient in it: `+1`, `-1` or 0.
fn stack_coef(f: usize, ch: usize, j: usize) -> f32 {
    let i = f - 1 - ch / 2;
    match (ch % 2, j) {
        (0, j) if j == i => 1.0,
        (1, j) if j == i => 1.0,
        (1, j) if j + 1 == i => -1.0,
        _ => 0.0,
    }
}

/// Conv4a is linear in its input channels, so Conv4a of the difference stack is a
/// convolution of the `f` frames themselves with folded weights `W'_j = sum_ch coef(ch, j)
/// W_ch` (`tc x f x k x k`): `f` input channels instead of `2f - 1`, and the stack is never
/// formed.
pub(crate) fn fold_conv4a(d: &Dims, w4a: &[f32]) -> Vec<f32> {
    let k2 = d.k * d.k;
    let mut out = vec![0f32; d.tc * d.f * k2];
    for o in 0..d.tc {
        for ch in 0..d.cc {
            let w = &w4a[(o * d.cc + ch) * k2..][..k2];
            for j in 0..d.f {
                let a = stack_coef(d.f, ch, j);
                if a != 0.0 {
                    let dst = &mut out[(o * d.f + j) * k2..][..k2];
                    dst.iter_mut().zip(w).for_each(|(x, &v)| *x += a * v);
                }
            }
        }
    }
    out
}

/// The adjoint of [`fold_conv4a`]: adds the gradient of the folded weights onto Conv4a's.
fn unfold_conv4a_grad(d: &Dims, dw_eff: &[f32], dw4a: &mut [f32]) {
    let k2 = d.k * d.k;
    for o in 0..d.tc {
        for ch in 0..d.cc {
            let dst = &mut dw4a[(o * d.cc + ch) * k2..][..k2];
            for j in 0..d.f {
                let a = stack_coef(d.f, ch, j);
                if a != 0.0 {
                    let g = &dw_eff[(o * d.f + j) * k2..][..k2];
                    dst.iter_mut().zip(g).for_each(|(x, &v)| *x += a * v);
                }
            }
        }
    }
}

/// Sample `s`'s frames split into their stride phases: plane `(j, py, px)` holds
/// `z_j[st a + py][st b + px]` at `(a, b)`, row stride `pw`.
#[inline(always)]
fn to_planes(d: &Dims, src: ZSrc<'_>, s: usize, planes: &mut [f32]) {
    let (st, n) = (d.stride, d.side);
    let pw = n.div_ceil(st);
    for j in 0..d.f {
        let zj = src.get(d, s, j);
        for y in 0..n {
            let row = &zj[y * n..(y + 1) * n];
            let base = ((j * st + y % st) * st) * pw * pw + (y / st) * pw;
            for px in 0..st {
                let dst = &mut planes[base + px * pw * pw..][..n.saturating_sub(px).div_ceil(st)];
                for (o, &v) in dst.iter_mut().zip(row[px..].iter().step_by(st)) {
                    *o = v;
                }
            }
        }
    }
}

/// Sample `s`'s frames, in order, as `f` channels of `t`.
#[inline(always)]
fn frames_of(d: &Dims, src: ZSrc<'_>, s: usize, t: &mut [f32]) {
    for j in 0..d.f {
        t[j * d.hw..(j + 1) * d.hw].copy_from_slice(src.get(d, s, j));
    }
}

/// `y (S x out) = x (S x in) W^T + b`, row-major `W (out x in)`: a few samples (inference)
/// read `W` in place, a training chunk packs it once for the blocked product.
#[inline(always)]
fn linear(y: &mut [f32], x: &[f32], w: &[f32], b: &[f32], s: usize, inp: usize, out: usize) {
    if s <= FEW_SAMPLES {
        affine_few(y, x, w, b, s, inp, out);
        return;
    }
    matmul(
        y,
        out,
        Mat::new(x, s, inp),
        Mat::new(w, out, inp).t(),
        1.0,
        false,
    );
    for r in 0..s {
        for (v, &bb) in y[r * out..(r + 1) * out].iter_mut().zip(b) {
            *v += bb;
        }
    }
}

/// Chunks of at most this many samples take [`affine_few`] in [`linear`].
const FEW_SAMPLES: usize = 8;

/// [`rows::fwd_t`] over two bands of the output window's rows on two threads, each into
/// its buffer, then into `out` (`m x ldo`); false where that kernel does not run.
#[allow(clippy::too_many_arguments)]
fn fwd_t_bands(
    out: &mut [f32],
    ldo: usize,
    wt: &[f32],
    m: usize,
    src: &[f32],
    offs: &[usize],
    bands: &[rows::Region; 2],
    bias: &[f32],
    outs: &mut [Vec<f32>; 2],
) -> bool {
    let [o0, o1] = outs;
    let n0 = bands[0].end;
    let n1 = bands[1].end;
    let (r0, r1) = rayon::join(
        || {
            rows::fwd_t(
                rows::MatMut::new(o0, n0),
                wt,
                m,
                rows::Windows::new(src, offs, &bands[0]),
                bias,
            )
        },
        || {
            rows::fwd_t(
                rows::MatMut::new(o1, n1),
                wt,
                m,
                rows::Windows::new(src, offs, &bands[1]),
                bias,
            )
        },
    );
    if !(r0 && r1) {
        return false;
    }
    for (c, row) in out.chunks_exact_mut(ldo).take(m).enumerate() {
        row[..n0].copy_from_slice(&o0[c * n0..(c + 1) * n0]);
        row[n0..n0 + n1].copy_from_slice(&o1[c * n1..(c + 1) * n1]);
    }
    true
}

/// Forward pass for samples `s0..s0 + count` of the batch; `z(s, k)` is frame `k` of
/// sample `s`'s segmentation logits. Fills `acts` for those samples.
#[inline(always)]
fn forward_imp(
    d: &Dims,
    p: &TParams<'_>,
    z: ZSrc<'_>,
    s0: usize,
    count: usize,
    acts: &mut TActsChunk<'_>,
    sc: &mut TemporalScratch,
) {
    let na = d.n4a * d.n4a;
    let k2 = d.k * d.k;
    // A lone sample (batch-1 inference) may have its two convolutions split by rows over
    // two threads; each output is the same sum either way.
    let split = p.split_lone && count == 1 && rayon::current_num_threads() > 1;
    // Conv4b in the frequency domain (where `tparams` made its spectrum) for the whole
    // chunk at once, after every Conv4a.
    let spectrum = p.w4b_hat.as_deref();
    for i in 0..count {
        to_planes(d, z, s0 + i, &mut sc.planes);
        let a4 = &mut acts.a4[i * d.tc * na..(i + 1) * d.tc * na];
        let (planes, offs, reg) = (&sc.planes, &sc.offs4a, &sc.reg4a);
        let (bands, outs) = (&sc.bands4a, &mut sc.band_out);
        let done = (split && fwd_t_bands(a4, na, &p.w4a_t, d.tc, planes, offs, bands, p.b4a, outs))
            || rows::fwd_t(
                rows::MatMut::new(a4, na),
                &p.w4a_t,
                d.tc,
                rows::Windows::new(planes, offs, reg),
                p.b4a,
            );
        if !done {
            let wa = &p.w4a_eff;
            rows::fwd(
                rows::MatMut::new(a4, na),
                rows::Mat::new(wa, d.f * k2, d.tc),
                rows::Windows::new(planes, offs, reg),
                Some(p.b4a),
                false,
            );
        }
        for v in a4.iter_mut() {
            *v = v.max(0.0);
        }
        if spectrum.is_some() {
            continue;
        }
        let w = &mut acts.w[i * d.flat_w..(i + 1) * d.flat_w];
        sc.pad[..d.tc * na].copy_from_slice(a4);
        sc.pad[d.tc * na..].fill(0.0);
        let (nwn, reg) = (d.nw * d.nw, &sc.reg4b);
        let (bands, outs) = (&sc.bands4b, &mut sc.band_out);
        let (pad, offs) = (&sc.pad, &sc.offs4b);
        let done = (split && fwd_t_bands(w, nwn, &p.w4b_t, d.wc, pad, offs, bands, p.b4b, outs))
            || rows::fwd_t(
                rows::MatMut::new(w, nwn),
                &p.w4b_t,
                d.wc,
                rows::Windows::new(pad, offs, reg),
                p.b4b,
            );
        if !done {
            rows::fwd(
                rows::MatMut::new(w, nwn),
                rows::Mat::new(p.w4b, d.tc * k2, d.wc),
                rows::Windows::new(&sc.pad, &sc.offs4b, reg),
                Some(p.b4b),
                false,
            );
        }
        for v in w.iter_mut() {
            *v = fast_tanh(*v);
        }
    }
    if let Some(sp) = spectrum {
        let (a4, w) = (
            &acts.a4[..count * d.tc * na],
            &mut acts.w[..count * d.flat_w],
        );
        spectral::conv(sp, a4, count, p.b4b, w, &mut sc.spec);
        for v in w.iter_mut() {
            *v = fast_tanh(*v);
        }
    }
    let n = count;
    linear(acts.feat, acts.w, p.fc1, p.fc1b, n, d.flat_w, d.fd);
    acts.feat.iter_mut().for_each(|v| *v = v.max(0.0));
    linear(acts.h0, acts.feat, p.a0, p.a0b, n, d.fd, d.h0);
    acts.h0.iter_mut().for_each(|v| *v = v.max(0.0));
    linear(acts.h1, acts.h0, p.a2, p.a2b, n, d.h0, d.h1);
    acts.h1.iter_mut().for_each(|v| *v = v.max(0.0));
    linear(acts.mean, acts.h1, p.a4, p.a4b, n, d.h1, d.a);
    acts.mean.iter_mut().for_each(|v| *v = v.tanh());
    linear(acts.c1, acts.feat, p.c0, p.c0b, n, d.fd, d.ch);
    acts.c1.iter_mut().for_each(|v| *v = v.max(0.0));
    linear(acts.value, acts.c1, p.c2, p.c2b, n, d.ch, 1);
}

/// Mutable views of [`TActs`] for one chunk of samples.
pub(crate) struct TActsChunk<'a> {
    pub a4: &'a mut [f32],
    pub w: &'a mut [f32],
    pub feat: &'a mut [f32],
    pub h0: &'a mut [f32],
    pub h1: &'a mut [f32],
    pub mean: &'a mut [f32],
    pub c1: &'a mut [f32],
    pub value: &'a mut [f32],
}
