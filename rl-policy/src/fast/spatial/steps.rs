//! The steps of the encoder's forward pass on one frame or on a part of one (Conv1a with
//! batch norm, the channel attention, the taps of `U = G h`, the channel max, the spatial
//! attention, Conv3b), shared by the whole-frame pass and the two halves.

use std::ops::Range;

use super::*;

/// Conv1a's padded input and taps, read by both halves.
#[derive(Clone, Copy)]
pub(super) struct Conv1<'a> {
    pub(super) xpad: &'a [f32],
    pub(super) b1: &'a [f32],
    pub(super) offs: &'a [usize],
    pub(super) reg: &'a Region,
}

/// One range of channels' pooled descriptors.
pub(super) struct Pools<'a> {
    pub(super) avg: &'a mut [f32],
    pub(super) max: &'a mut [f32],
    pub(super) argmax: &'a mut [usize],
}

/// Conv1a + ReLU + BN for channels `c0..c1` (`pre`, `h` and the pools hold those channels
/// only) and the channel pools: Conv1a from the padded frame, or the `kept` pre-activations
/// (every channel).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub(super) fn conv_bn(
    d: &Dims,
    p: &EncParams,
    conv: &Conv1<'_>,
    kept: Option<&[f32]>,
    c0: usize,
    c1: usize,
    pre: &mut [f32],
    h: &mut [f32],
    pools: &mut Pools<'_>,
    want_argmax: bool,
) {
    let hw = d.hw;
    let pre_all: &[f32] = match kept {
        Some(k) => &k[c0 * hw..c1 * hw],
        None => {
            rows::fwd(
                MatMut::new(pre, hw),
                Mat::new(&p.w1aug[c0 * d.k1..c1 * d.k1], d.k1, c1 - c0),
                Windows::new(conv.xpad, conv.offs, conv.reg),
                Some(&conv.b1[c0..c1]),
                false,
            );
            pre
        }
    };
    for i in 0..c1 - c0 {
        let ch = c0 + i;
        let (a, b) = (p.bn_a[ch], p.bn_b[ch]);
        let pr = &pre_all[i * hw..(i + 1) * hw];
        let hc = &mut h[i * d.lh..i * d.lh + hw];
        let (sum, best) = bn_relu_channel(pr, hc, a, b);
        pools.avg[i] = sum / hw as f32;
        pools.max[i] = best;
        // Where the max is (first on ties), for the backward pass only.
        pools.argmax[i] = if want_argmax {
            first_index_of(hc, best)
        } else {
            0
        };
    }
}

/// Channel attention: the shared MLP on the average- and max-pooled descriptors; then `G
/// = [w3 * att; att / C]`.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub(super) fn attention(
    d: &Dims,
    p: &EncParams,
    avg: &[f32],
    max: &[f32],
    hid_avg: &mut [f32],
    hid_max: &mut [f32],
    att: &mut [f32],
    g: &mut [f32],
) {
    let c = d.c;
    let mlp = |x: &[f32], hid: &mut [f32], out: &mut [f32], accumulate: bool| {
        for j in 0..d.ah {
            let row = &p.fc1[j * c..(j + 1) * c];
            let v: f32 = p.fc1b[j] + row.iter().zip(x).map(|(w, x)| w * x).sum::<f32>();
            hid[j] = v.max(0.0);
        }
        for ch in 0..c {
            let row = &p.fc2[ch * d.ah..(ch + 1) * d.ah];
            let v = p.fc2b[ch] + row.iter().zip(hid.iter()).map(|(w, x)| w * x).sum::<f32>();
            if accumulate {
                out[ch] += v
            } else {
                out[ch] = v
            }
        }
    };
    mlp(avg, hid_avg, att, false);
    mlp(max, hid_max, att, true);
    for a in att.iter_mut() {
        *a = sigmoid(*a);
    }
    for ch in 0..c {
        for kk in 0..9 {
            g[kk * c + ch] = p.w3[ch * 9 + kk] * att[ch];
        }
        g[9 * c + ch] = att[ch] / c as f32;
    }
}

/// Rows `rows` of `U = G h` (Conv3b's nine taps of the attended maps, then their channel
/// mean) into `u`: a product of [`rows::fwd`] with one tap per channel, whose windows `h`
/// (the maps, one tap per channel) it reads in place (a general matrix product would
/// first pack all of it).
#[inline(always)]
pub(super) fn taps(d: &Dims, g: &[f32], h: Windows<'_>, rows: Range<usize>, u: &mut [f32]) {
    let c = d.c;
    rows::fwd(
        MatMut::new(u, d.hw),
        Mat::new(&g[rows.start * c..rows.end * c], c, rows.len()),
        h,
        None,
        false,
    );
}

/// The channel max of the attended maps at `pixels` (`mx`, `amax` hold those), and (for
/// the backward pass only) which channel gave it (first on ties).
#[inline(always)]
pub(super) fn channel_max(
    d: &Dims,
    att: &[f32],
    h: &[f32],
    pixels: Range<usize>,
    mx: &mut [f32],
    amax: &mut [f32],
    want_argmax: bool,
) {
    let (p0, p1) = (pixels.start, pixels.end);
    mx.fill(f32::NEG_INFINITY);
    for ch in 0..d.c {
        let a = att[ch];
        let h = &h[ch * d.lh + p0..ch * d.lh + p1];
        if want_argmax {
            let chf = ch as f32;
            for ((m, am), &hv) in mx.iter_mut().zip(amax.iter_mut()).zip(h) {
                // A max and a blend, not a select with the stored value: LLVM turns that
                // into masked stores, which are slow on AMD cores.
                let (old, v) = (*m, a * hv);
                let gt = if v > old { 1.0 } else { 0.0 };
                *am += gt * (chf - *am);
                *m = old.max(v);
            }
        } else {
            for (m, &hv) in mx.iter_mut().zip(h) {
                *m = m.max(a * hv);
            }
        }
    }
}

/// Spatial attention on output rows `y0..y1` (`out` holds those): 3x3 conv of [mean, max],
/// sigmoid.
#[inline(always)]
pub(super) fn spatial_att(
    d: &Dims,
    p: &EncParams,
    mean: &[f32],
    mx: &[f32],
    y0: usize,
    y1: usize,
    out: &mut [f32],
) {
    let n = d.side;
    out.fill(p.sab);
    for (chn, map) in [mean, mx].into_iter().enumerate() {
        for ky in 0..3 {
            for kx in 0..3 {
                let w = p.sa[chn * 9 + ky * 3 + kx];
                let (dy, dx) = (ky as isize - 1, kx as isize - 1);
                let (ylo, yhi) = span(dy, n);
                let (xlo, xhi) = span(dx, n);
                for y in ylo.max(y0)..yhi.min(y1) {
                    let sy = (y as isize + dy) as usize;
                    let sx0 = (xlo as isize + dx) as usize;
                    let src = &map[sy * n + sx0..sy * n + sx0 + (xhi - xlo)];
                    let o = (y - y0) * n;
                    for (o, &m) in out[o + xlo..o + xhi].iter_mut().zip(src) {
                        *o += w * m;
                    }
                }
            }
        }
    }
    for v in out.iter_mut() {
        *v = sigmoid(*v);
    }
}

/// Conv3b on `h2 = h1 * s` for output rows `y0..y1` (`z` holds those): `Z = b3 + sum over
/// taps of (U_kk * s)` shifted.
#[inline(always)]
pub(super) fn conv3b(
    d: &Dims,
    p: &EncParams,
    u: &[f32],
    s: &[f32],
    y0: usize,
    y1: usize,
    z: &mut [f32],
) {
    let (n, hw) = (d.side, d.hw);
    z.fill(p.b3);
    for ky in 0..3 {
        for kx in 0..3 {
            let uk = &u[(ky * 3 + kx) * hw..(ky * 3 + kx + 1) * hw];
            let (dy, dx) = (ky as isize - 1, kx as isize - 1);
            let (ylo, yhi) = span(dy, n);
            let (xlo, xhi) = span(dx, n);
            for y in ylo.max(y0)..yhi.min(y1) {
                let sy = (y as isize + dy) as usize;
                let base = sy * n + (xlo as isize + dx) as usize;
                let len = xhi - xlo;
                let (us, ss) = (&uk[base..base + len], &s[base..base + len]);
                let o = (y - y0) * n;
                for ((o, &u), &sv) in z[o + xlo..o + xhi].iter_mut().zip(us).zip(ss) {
                    *o += u * sv;
                }
            }
        }
    }
}
