//! The temporal encoder's and the heads' backward pass for a chunk of samples
//! (`backward_imp`, dispatched as `temporal::backward`), and the views it reads.

use super::*;

/// Read-only views of [`TActs`] for one chunk of samples.
pub(crate) struct TActsRef<'a> {
    pub a4: &'a [f32],
    pub w: &'a [f32],
    pub feat: &'a [f32],
    pub h0: &'a [f32],
    pub h1: &'a [f32],
    pub mean: &'a [f32],
    pub c1: &'a [f32],
}

/// Upstream gradients for one chunk: of the mean `(S x A)`, the value `(S)` and W
/// `(S x flat_w)`.
pub(crate) struct TGrads<'a> {
    pub mean: &'a [f32],
    pub value: &'a [f32],
    pub w: &'a [f32],
}

#[inline(always)]
pub(super) fn relu_mask(g: &mut [f32], act: &[f32]) {
    // A bit mask, not a conditional store: LLVM turns that into masked stores, which are
    // slow on AMD cores.
    for (g, &a) in g.iter_mut().zip(act) {
        let keep = if a <= 0.0 { 0 } else { u32::MAX };
        *g = f32::from_bits(g.to_bits() & keep);
    }
}

#[inline(always)]
pub(super) fn add_col_sums(dst: &mut [f32], g: &[f32], rows: usize, cols: usize) {
    for r in 0..rows {
        for (o, &v) in dst.iter_mut().zip(&g[r * cols..(r + 1) * cols]) {
            *o += v;
        }
    }
}

/// `dW += g^T x` (`g: S x out`, `x: S x in`) and `db += sum g`; `dx = g W` when asked.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub(super) fn linear_back(
    grad: &mut [f32],
    ow: usize,
    ob: usize,
    g: &[f32],
    x: &[f32],
    w: &[f32],
    s: usize,
    inp: usize,
    out: usize,
    dx: Option<&mut [f32]>,
    dx_accumulate: bool,
) {
    matmul(
        &mut grad[ow..ow + out * inp],
        inp,
        Mat::new(g, s, out).t(),
        Mat::new(x, s, inp),
        1.0,
        true,
    );
    add_col_sums(&mut grad[ob..ob + out], g, s, out);
    if let Some(dx) = dx {
        matmul(
            dx,
            inp,
            Mat::new(g, s, out),
            Mat::new(w, out, inp),
            1.0,
            dx_accumulate,
        );
    }
}

/// Backward pass for one chunk of `count` samples starting at `s0`: accumulates the
/// parameter gradients into `grad` (flat layout, offsets `o`) and writes each sample's
/// gradient of its frames' Z (`count x f x hw`) into `dz`.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub(super) fn backward_imp(
    d: &Dims,
    p: &TParams<'_>,
    o: &TOffsets,
    z: ZSrc<'_>,
    s0: usize,
    count: usize,
    acts: &TActsRef<'_>,
    up: &TGrads<'_>,
    grad: &mut [f32],
    dz: &mut [f32],
    sc: &mut TemporalScratch,
) {
    let n = count;
    let (na, nwn) = (d.n4a * d.n4a, d.nw * d.nw);
    let k2 = d.k * d.k;
    // Actor: mean = tanh(FC2c(relu(FC2b(relu(FC2a(feat)))))).
    let dm = &mut sc.dm[..n * d.a];
    for ((g, &u), &m) in dm.iter_mut().zip(up.mean).zip(acts.mean) {
        *g = u * (1.0 - m * m);
    }
    let d1 = &mut sc.d1[..n * d.h1];
    linear_back(
        grad,
        o.a4,
        o.a4b,
        dm,
        acts.h1,
        p.a4,
        n,
        d.h1,
        d.a,
        Some(d1),
        false,
    );
    relu_mask(d1, acts.h1);
    let d0 = &mut sc.d0[..n * d.h0];
    linear_back(
        grad,
        o.a2,
        o.a2b,
        d1,
        acts.h0,
        p.a2,
        n,
        d.h0,
        d.h1,
        Some(d0),
        false,
    );
    relu_mask(d0, acts.h0);
    let dfeat = &mut sc.dfeat[..n * d.fd];
    linear_back(
        grad,
        o.a0,
        o.a0b,
        d0,
        acts.feat,
        p.a0,
        n,
        d.fd,
        d.h0,
        Some(dfeat),
        false,
    );
    // Critic: value = FC3b(relu(FC3a(feat))).
    let dc = &mut sc.dc[..n * d.ch];
    linear_back(
        grad,
        o.c2,
        o.c2b,
        up.value,
        acts.c1,
        p.c2,
        n,
        d.ch,
        1,
        Some(dc),
        false,
    );
    relu_mask(dc, acts.c1);
    linear_back(
        grad,
        o.c0,
        o.c0b,
        dc,
        acts.feat,
        p.c0,
        n,
        d.fd,
        d.ch,
        Some(dfeat),
        true,
    );
    // Fc1 + ReLU.
    relu_mask(dfeat, acts.feat);
    let dflat = &mut sc.dflat[..n * d.flat_w];
    dflat.copy_from_slice(&up.w[..n * d.flat_w]);
    linear_back(
        grad,
        o.fc1,
        o.fc1b,
        dfeat,
        acts.w,
        p.fc1,
        n,
        d.flat_w,
        d.fd,
        Some(dflat),
        true,
    );
    for i in 0..n {
        // Conv4b + Tanh.
        let w = &acts.w[i * d.flat_w..(i + 1) * d.flat_w];
        for ((g, &u), &wv) in sc.dw.iter_mut().zip(&dflat[i * d.flat_w..]).zip(w) {
            *g = u * (1.0 - wv * wv);
        }
        let a4 = &acts.a4[i * d.tc * na..(i + 1) * d.tc * na];
        for c in 0..d.wc {
            grad[o.b4b + c] += crate::fast::spatial::lane_sum(&sc.dw[c * nwn..(c + 1) * nwn]);
        }
        // The gradient on the full-width grid, zero in the garbage columns.
        let wide = d.nw * d.n4a;
        sc.wfull.fill(0.0);
        for c in 0..d.wc {
            for oy in 0..d.nw {
                sc.wfull[c * wide + oy * d.n4a..][..d.nw]
                    .copy_from_slice(&sc.dw[(c * d.nw + oy) * d.nw..][..d.nw]);
            }
        }
        sc.pad[..d.tc * na].copy_from_slice(a4);
        sc.pad[d.tc * na..].fill(0.0);
        // Conv4b's weight gradient, by output channels where that kernel runs.
        for (q, row) in sc.dwt.chunks_exact_mut(d.wc).enumerate() {
            for (c, v) in row.iter_mut().enumerate() {
                *v = sc.dw[c * nwn + q];
            }
        }
        let g4b = &mut grad[o.w4b..o.w4b + d.wc * d.tc * k2];
        let (pad, offs, reg) = (&sc.pad, &sc.offs4b, &sc.reg4b);
        if !rows::dot_t(
            rows::MatMut::new(g4b, d.tc * k2),
            &sc.dwt,
            d.wc,
            rows::Windows::new(pad, offs, reg),
            1.0,
            true,
        ) {
            rows::dot(
                rows::MatMut::new(g4b, d.tc * k2),
                rows::Mat::new(&sc.dw, nwn, d.wc),
                rows::Windows::new(pad, offs, reg),
                1.0,
                true,
            );
        }
        let dcol = &mut sc.dcol[..d.tc * k2 * wide];
        matmul(
            dcol,
            wide,
            Mat::new(p.w4b, d.wc, d.tc * k2).t(),
            Mat::new(&sc.wfull, d.wc, wide),
            1.0,
            false,
        );
        col2im_wide(dcol, d.tc, d.n4a, d.k, d.nw, &mut sc.pad, &mut sc.da4);
        // Conv4a + ReLU.
        relu_mask(&mut sc.da4, a4);
        frames_of(d, z, s0 + i, &mut sc.t);
        im2col(
            &sc.t,
            d.f,
            d.side,
            d.k,
            d.stride,
            d.n4a,
            &mut sc.col4a,
            &mut sc.phase,
        );
        matmul(
            &mut sc.dw4a_eff,
            d.f * k2,
            Mat::new(&sc.da4, d.tc, na),
            Mat::new(&sc.col4a, d.f * k2, na).t(),
            1.0,
            i > 0,
        );
        for c in 0..d.tc {
            grad[o.b4a + c] += crate::fast::spatial::lane_sum(&sc.da4[c * na..(c + 1) * na]);
        }
        let dcol = &mut sc.dcol[..d.f * k2 * na];
        matmul(
            dcol,
            na,
            Mat::new(&p.w4a_eff, d.tc, d.f * k2).t(),
            Mat::new(&sc.da4, d.tc, na),
            1.0,
            false,
        );
        col2im(
            dcol,
            d.f,
            d.side,
            d.k,
            d.stride,
            d.n4a,
            // Each frame's Z: Conv4a's gradient through the folded weights.
            &mut dz[i * d.f * d.hw..(i + 1) * d.f * d.hw],
            &mut sc.phase,
        );
    }
    if n > 0 {
        unfold_conv4a_grad(d, &sc.dw4a_eff, &mut grad[o.w4a..o.w4a + d.tc * d.cc * k2]);
    }
}
