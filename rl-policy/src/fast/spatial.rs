//! The spatial features encoder on one frame, fused: Conv1a + ReLU + BN, channel attention,
//! spatial attention and Conv3b, forward and backward, with no intermediate the size of a
//! feature map written beyond one frame's scratch.
//!
//! The channel attention's scale is folded into Conv3b's weights, so the attended maps
//! `h1 = att * h` and `h2 = h1 * s` are never formed: Conv3b's nine taps and the channel
//! mean come out of one product `U = G h` with `G = [w3 * att; att / C]` (10 x C).

// Kernels index several parallel arrays with one counter.
#![allow(clippy::needless_range_loop)]

use super::Dims;
use super::rows::{self, Mat, MatMut, Region, Windows};
use super::simd::dispatch;

mod backward;
mod steps;

use backward::backward_imp;
use steps::*;

dispatch! {
    /// Conv1a + ReLU on one frame, adding `weight * sum r` and `weight * sum r^2` per
    /// channel (batch-norm's batch statistics).
    /// With `keep`, the pre-activations go there (for `forward` and `backward` to reuse).
    pub(crate) fn conv_stats => conv_stats_imp(d: &Dims, w1aug: &[f32], frame: &[f32], s: &mut SpatialScratch, keep: Option<&mut [f32]>, weight: f64, sum: &mut [f64], sumsq: &mut [f64])
}

dispatch! {
    /// The encoder's forward pass on one frame (see `forward_imp`).
    pub(crate) fn forward => forward_imp(d: &Dims, p: &EncParams, frame: &[f32], kept: Option<&[f32]>, s: &mut SpatialScratch, z: &mut [f32])
}

dispatch! {
    /// The encoder's backward pass on one frame (see `backward_imp`).
    pub(crate) fn backward => backward_imp(d: &Dims, p: &EncParams, s: &mut SpatialScratch, kept: Option<&[f32]>, dz: &[f32], mult: f32, train: bool, acc: &mut EncGrads)
}

/// The encoder's weights, arranged for the kernels, with the batch-norm affine folded in.
#[derive(Debug, Clone, Default)]
pub(crate) struct EncParams {
    /// Conv1a's weight with its bias as the last column, `C x (9 Ci + 1)`.
    pub w1aug: Vec<f32>,
    /// Batch-norm statistics in use: mean and `1 / sqrt(var + eps)`, `C` each.
    pub mu: Vec<f32>,
    pub inv: Vec<f32>,
    /// Batch-norm scale gamma, `C`.
    pub gamma: Vec<f32>,
    /// `y = r * bn_a + bn_b` (the normalisation and affine in one).
    pub bn_a: Vec<f32>,
    pub bn_b: Vec<f32>,
    /// Channel-attention MLP: `Ah x C`, `Ah`, `C x Ah`, `C`.
    pub fc1: Vec<f32>,
    pub fc1b: Vec<f32>,
    pub fc2: Vec<f32>,
    pub fc2b: Vec<f32>,
    /// Spatial-attention conv, `2 x 9` (mean map, max map), and bias.
    pub sa: Vec<f32>,
    pub sab: f32,
    /// Conv3b, `C x 9`, and bias.
    pub w3: Vec<f32>,
    pub b3: f32,
}

impl EncParams {
    /// Sets the batch-norm statistics (mean, `1/sqrt(var+eps)`) and the folded affine.
    pub fn set_stats(&mut self, mu: &[f32], inv: &[f32], beta: &[f32]) {
        self.mu = mu.to_vec();
        self.inv = inv.to_vec();
        self.bn_a = (0..mu.len()).map(|c| self.gamma[c] * inv[c]).collect();
        self.bn_b = (0..mu.len())
            .map(|c| beta[c] - self.gamma[c] * inv[c] * mu[c])
            .collect();
    }
}

/// Gradients of the encoder, accumulated over frames. Conv1a's gradient is kept in three
/// parts (see [`backward`]) so that batch-norm's batch-wide terms can be applied at the end.
#[derive(Debug, Clone)]
pub(crate) struct EncGrads {
    /// `sum mask * g * col^T`, `C x K1`.
    pub a1: Vec<f32>,
    /// `sum m * mask * col^T` (rows 0..C) and `sum m * mask * xhat * col^T` (rows C..2C).
    pub a23: Vec<f32>,
    pub dgamma: Vec<f32>,
    pub dbeta: Vec<f32>,
    pub dfc1: Vec<f32>,
    pub dfc1b: Vec<f32>,
    pub dfc2: Vec<f32>,
    pub dfc2b: Vec<f32>,
    pub dsa: Vec<f32>,
    pub dsab: f32,
    pub dw3: Vec<f32>,
    pub db3: f32,
}

impl EncGrads {
    pub fn new(d: &Dims) -> Self {
        Self {
            a1: vec![0.0; d.c * d.k1],
            a23: vec![0.0; 2 * d.c * d.k1],
            dgamma: vec![0.0; d.c],
            dbeta: vec![0.0; d.c],
            dfc1: vec![0.0; d.ah * d.c],
            dfc1b: vec![0.0; d.ah],
            dfc2: vec![0.0; d.c * d.ah],
            dfc2b: vec![0.0; d.c],
            dsa: vec![0.0; 18],
            dsab: 0.0,
            dw3: vec![0.0; d.c * 9],
            db3: 0.0,
        }
    }

    pub fn add(&mut self, o: &Self) {
        let add = |a: &mut Vec<f32>, b: &Vec<f32>| a.iter_mut().zip(b).for_each(|(x, y)| *x += y);
        add(&mut self.a1, &o.a1);
        add(&mut self.a23, &o.a23);
        add(&mut self.dgamma, &o.dgamma);
        add(&mut self.dbeta, &o.dbeta);
        add(&mut self.dfc1, &o.dfc1);
        add(&mut self.dfc1b, &o.dfc1b);
        add(&mut self.dfc2, &o.dfc2);
        add(&mut self.dfc2b, &o.dfc2b);
        add(&mut self.dsa, &o.dsa);
        add(&mut self.dw3, &o.dw3);
        self.dsab += o.dsab;
        self.db3 += o.db3;
    }
}

/// One worker's buffers for one frame (allocated once, reused for every frame).
#[derive(Debug)]
pub(crate) struct SpatialScratch {
    /// The frame with a zero border of one pixel (`Ci x (n+2)^2`, plus 2 so the last tap's
    /// window stays inside), Conv1a's taps as offsets into it, and its output window.
    xpad: Vec<f32>,
    /// Conv1a's bias (the last column of `w1aug`), contiguous.
    b1: Vec<f32>,
    offs1: Vec<usize>,
    reg1: Region,
    /// The channels of `h` (and the rows of `U`) as the taps of a product over one window
    /// of `hw` values.
    offs_h: Vec<usize>,
    offs_u: Vec<usize>,
    reg_h: Region,
    pre: Vec<f32>,
    h: Vec<f32>,
    u: Vec<f32>,
    mx: Vec<f32>,
    /// The channel of the max, as a float (so the select vectorises with the max).
    amax: Vec<f32>,
    s: Vec<f32>,
    avg_c: Vec<f32>,
    max_c: Vec<f32>,
    argmax_c: Vec<usize>,
    hid_avg: Vec<f32>,
    hid_max: Vec<f32>,
    att: Vec<f32>,
    g: Vec<f32>,
    // Backward only.
    /// `G` transposed, `C x 10`.
    gt: Vec<f32>,
    du: Vec<f32>,
    e: Vec<f32>,
    blk: Vec<f32>,
    ds: Vec<f32>,
    hd: Vec<f32>,
    datt: Vec<f32>,
    /// Whether [`forward`] records the max-pool's argmax (the backward pass needs it).
    pub want_argmax: bool,
    dpool_avg: Vec<f32>,
    dpool_max: Vec<f32>,
    dhid: Vec<f32>,
}

impl SpatialScratch {
    pub fn new(d: &Dims) -> Self {
        let (c, hw) = (d.c, d.hw);
        Self {
            xpad: vec![0.0; d.ci * (d.side + 2) * (d.side + 2) + 2],
            b1: vec![0.0; c],
            offs1: (0..d.ci * 9)
                .map(|r| (r / 9) * (d.side + 2) * (d.side + 2) + (r % 9 / 3) * (d.side + 2) + r % 3)
                .collect(),
            reg1: Region::new(d.side, d.side, d.side, d.side + 2),
            offs_h: (0..c).map(|ch| ch * d.lh).collect(),
            offs_u: (0..10).map(|r| r * hw).collect(),
            reg_h: Region::new(1, hw, hw, hw),
            pre: vec![0.0; c * hw],
            h: vec![0.0; c * d.lh],
            u: vec![0.0; 10 * hw],
            mx: vec![0.0; hw],
            amax: vec![0.0; hw],
            s: vec![0.0; hw],
            avg_c: vec![0.0; c],
            max_c: vec![0.0; c],
            argmax_c: vec![0; c],
            hid_avg: vec![0.0; d.ah],
            hid_max: vec![0.0; d.ah],
            att: vec![0.0; c],
            g: vec![0.0; 10 * c],
            gt: vec![0.0; 10 * c],
            du: vec![0.0; 10 * hw],
            e: vec![0.0; c * hw],
            blk: vec![0.0; 2 * c * hw],
            ds: vec![0.0; 2 * hw],
            hd: vec![0.0; c * 10],
            datt: vec![0.0; c],
            want_argmax: false,
            dpool_avg: vec![0.0; c],
            dpool_max: vec![0.0; c],
            dhid: vec![0.0; d.ah],
        }
    }
}

/// Output range `[lo, hi)` of a 3x3 tap with offset `d` in {-1, 0, 1} on a side `n`: the
/// positions whose neighbour at `+d` is inside.
#[inline(always)]
fn span(d: isize, n: usize) -> (usize, usize) {
    match d {
        -1 => (1, n),
        1 => (0, n - 1),
        _ => (0, n),
    }
}

/// `h = relu(pre) * a + b`; returns `(sum h, max h)`, in one sweep with 16 lanes each: the
/// same sums and maxima, in the same order, as [`lane_sum`] of `h` and a max in 16 lanes.
#[inline(always)]
fn bn_relu(pre: &[f32], h: &mut [f32], a: f32, b: f32) -> (f32, f32) {
    const L: usize = 16;
    let mut sum = [0f32; L];
    let mut max = [f32::NEG_INFINITY; L];
    let mut hc = h.chunks_exact_mut(L);
    let mut pc = pre.chunks_exact(L);
    for (o, p) in (&mut hc).zip(&mut pc) {
        for l in 0..L {
            let v = p[l].max(0.0) * a + b;
            o[l] = v;
            sum[l] += v;
            max[l] = max[l].max(v);
        }
    }
    let tail = hc.into_remainder();
    for (o, &p) in tail.iter_mut().zip(pc.remainder()) {
        *o = p.max(0.0) * a + b;
    }
    let s = sum.iter().sum::<f32>() + tail.iter().sum::<f32>();
    let m = max
        .iter()
        .chain(tail.iter())
        .fold(f32::NEG_INFINITY, |m, &v| m.max(v));
    (s, m)
}

/// Max in 16 lanes (what [`bn_relu`] computes in its sweep).
#[cfg(test)]
fn lane_max(x: &[f32]) -> f32 {
    const L: usize = 16;
    let mut acc = [f32::NEG_INFINITY; L];
    let mut it = x.chunks_exact(L);
    for c in &mut it {
        for l in 0..L {
            acc[l] = acc[l].max(c[l]);
        }
    }
    acc.iter()
        .chain(it.remainder())
        .fold(f32::NEG_INFINITY, |m, &v| m.max(v))
}

/// The first index where `x` equals `v` (0 if none), scanning 16 lanes at a time.
#[inline(always)]
fn first_index_of(x: &[f32], v: f32) -> usize {
    const L: usize = 16;
    for (i, c) in x.chunks(L).enumerate() {
        if c.iter().fold(false, |acc, &y| acc | (y == v)) {
            return i * L + c.iter().position(|&y| y == v).unwrap_or(0);
        }
    }
    0
}

/// Sum in 16 lanes (vectorises; a plain fold of floats does not).
#[inline(always)]
pub(crate) fn lane_sum(x: &[f32]) -> f32 {
    const L: usize = 16;
    let mut acc = [0f32; L];
    let mut it = x.chunks_exact(L);
    for c in &mut it {
        for l in 0..L {
            acc[l] += c[l];
        }
    }
    acc.iter().sum::<f32>() + it.remainder().iter().sum::<f32>()
}

/// Dot product in 16 lanes.
#[inline(always)]
pub(crate) fn lane_dot(x: &[f32], y: &[f32]) -> f32 {
    const L: usize = 16;
    let mut acc = [0f32; L];
    let mut ix = x.chunks_exact(L);
    let mut iy = y.chunks_exact(L);
    for (a, b) in (&mut ix).zip(&mut iy) {
        for l in 0..L {
            acc[l] += a[l] * b[l];
        }
    }
    acc.iter().sum::<f32>()
        + ix.remainder()
            .iter()
            .zip(iy.remainder())
            .map(|(a, b)| a * b)
            .sum::<f32>()
}

/// `exp(x)` by Cephes' `expf` scheme (range reduction by `ln 2`, a degree-6 polynomial,
/// the exponent put back by bit arithmetic): within 2 ulp of `f32::exp` on [-87, 88], and,
/// unlike the libm call, it vectorises.
#[inline(always)]
pub(crate) fn fast_exp(x: f32) -> f32 {
    let x = x.clamp(-87.0, 88.0);
    let n = (x * std::f32::consts::LOG2_E + 0.5).floor();
    let r = x - n * 0.693_359_4 - n * -2.121_944_4e-4;
    let p = 1.987_569_1e-4f32;
    let p = p * r + 1.398_2e-3;
    let p = p * r + 8.333_452e-3;
    let p = p * r + 4.166_579_6e-2;
    let p = p * r + 1.666_666_5e-1;
    let p = p * r + 0.5;
    let y = p * r * r + r + 1.0;
    y * f32::from_bits(((n as i32 + 127) as u32) << 23)
}

#[inline(always)]
fn sigmoid(x: f32) -> f32 {
    1.0 / (1.0 + fast_exp(-x))
}

/// The frame into the interior of `s.xpad` (its zero border stays) and Conv1a's bias (the
/// last column of `w1aug`) into `s.b1`: what Conv1a reads, before any of its channels run.
#[inline(always)]
fn prepare(d: &Dims, w1aug: &[f32], frame: &[f32], s: &mut SpatialScratch) {
    let (n, hw) = (d.side, d.hw);
    let np = n + 2;
    for ch in 0..d.ci {
        for y in 0..n {
            let dst = ch * np * np + (y + 1) * np + 1;
            s.xpad[dst..dst + n].copy_from_slice(&frame[ch * hw + y * n..ch * hw + (y + 1) * n]);
        }
    }
    for c in 0..d.c {
        s.b1[c] = w1aug[c * d.k1 + d.k1 - 1];
    }
}

/// Conv1a (3x3, zero padding 1) with its bias, straight from the padded frame, into `out`
/// (`C x hw`) or, without it, into `s.pre`.
#[inline(always)]
fn conv1a(d: &Dims, w1aug: &[f32], frame: &[f32], s: &mut SpatialScratch, out: Option<&mut [f32]>) {
    prepare(d, w1aug, frame, s);
    let dst = match out {
        Some(o) => o,
        None => &mut s.pre[..],
    };
    rows::fwd(
        MatMut::new(dst, d.hw),
        Mat::new(w1aug, d.k1, d.c),
        Windows::new(&s.xpad, &s.offs1, &s.reg1),
        Some(&s.b1),
        false,
    );
}

/// Conv1a + ReLU on one frame, adding `weight * sum r` and `weight * sum r^2` per channel
/// (batch-norm's batch statistics).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn conv_stats_imp(
    d: &Dims,
    w1aug: &[f32],
    frame: &[f32],
    s: &mut SpatialScratch,
    keep: Option<&mut [f32]>,
    weight: f64,
    sum: &mut [f64],
    sumsq: &mut [f64],
) {
    let pre_all: &[f32] = match keep {
        Some(k) => {
            conv1a(d, w1aug, frame, s, Some(&mut *k));
            k
        }
        None => {
            conv1a(d, w1aug, frame, s, None);
            &s.pre
        }
    };
    for c in 0..d.c {
        let pre = &pre_all[c * d.hw..(c + 1) * d.hw];
        const L: usize = 16;
        let (mut a, mut b) = ([0f32; L], [0f32; L]);
        for ch in pre.chunks_exact(L) {
            for l in 0..L {
                let r = ch[l].max(0.0);
                a[l] += r;
                b[l] += r * r;
            }
        }
        let (mut a, mut b) = (a.iter().sum::<f32>(), b.iter().sum::<f32>());
        for &x in pre.chunks_exact(L).remainder() {
            let r = x.max(0.0);
            a += r;
            b += r * r;
        }
        sum[c] += weight * a as f64;
        sumsq[c] += weight * b as f64;
    }
}

/// The encoder's forward pass on one frame (`Ci x n x n`), writing Z (`n x n`) and leaving
/// in `s` what [`backward`] needs; `kept`: the frame's Conv1a pre-activations from
/// [`conv_stats`], which skip Conv1a here. The same pieces as [`forward_halves`], over
/// whole ranges.
#[inline(always)]
fn forward_imp(
    d: &Dims,
    p: &EncParams,
    frame: &[f32],
    kept: Option<&[f32]>,
    s: &mut SpatialScratch,
    z: &mut [f32],
) {
    let (c, hw, n) = (d.c, d.hw, d.side);
    prepare(d, &p.w1aug, frame, s);
    let S {
        xpad,
        b1,
        offs1,
        reg1,
        offs_h,
        reg_h,
        pre,
        h,
        u,
        mx,
        amax,
        s: sa,
        avg_c,
        max_c,
        argmax_c,
        hid_avg,
        hid_max,
        att,
        g,
        want_argmax,
        ..
    } = s;
    let conv = Conv1 {
        xpad,
        b1,
        offs: offs1,
        reg: reg1,
    };
    let mut pools = Pools {
        avg: avg_c,
        max: max_c,
        argmax: argmax_c,
    };
    conv_bn(d, p, &conv, kept, 0, c, pre, h, &mut pools, *want_argmax);
    attention(d, p, avg_c, max_c, hid_avg, hid_max, att, g);
    taps(d, g, Windows::new(h, offs_h, reg_h), 0..10, u);
    channel_max(d, att, h, 0..hw, mx, amax, *want_argmax);
    spatial_att(d, p, &u[9 * hw..], mx, 0, n, sa);
    conv3b(d, p, u, sa, 0, n, z);
}

use SpatialScratch as S;

dispatch! {
    /// [`bn_relu`] on one channel, compiled on its own: inlined into the encoder's large
    /// functions its accumulators were spilled to the stack on every step.
    fn bn_relu_channel => bn_relu(pre: &[f32], h: &mut [f32], a: f32, b: f32) -> (f32, f32)
}

dispatch! {
    fn conv_bn_part => conv_bn(d: &Dims, p: &EncParams, conv: &Conv1<'_>, kept: Option<&[f32]>, c0: usize, c1: usize, pre: &mut [f32], h: &mut [f32], pools: &mut Pools<'_>, want_argmax: bool)
}

dispatch! {
    fn taps_part => taps(d: &Dims, g: &[f32], h: Windows<'_>, rows: std::ops::Range<usize>, u: &mut [f32])
}

dispatch! {
    fn channel_max_part => channel_max(d: &Dims, att: &[f32], h: &[f32], pixels: std::ops::Range<usize>, mx: &mut [f32], amax: &mut [f32], want_argmax: bool)
}

dispatch! {
    fn spatial_att_part => spatial_att(d: &Dims, p: &EncParams, mean: &[f32], mx: &[f32], y0: usize, y1: usize, out: &mut [f32])
}

dispatch! {
    fn conv3b_part => conv3b(d: &Dims, p: &EncParams, u: &[f32], s: &[f32], y0: usize, y1: usize, z: &mut [f32])
}

/// One frame for [`forward_halves`]: its pixels, its kept pre-activations (if any), the
/// scratch it leaves for [`backward`] and its Z.
pub(crate) struct FrameJob<'a> {
    pub frame: &'a [f32],
    pub kept: Option<&'a [f32]>,
    pub s: &'a mut SpatialScratch,
    pub z: &'a mut [f32],
}

/// [`forward`] on a few frames with each frame's work in two halves, run as parallel tasks
/// with a barrier between the steps: Conv1a + BN by channels, `U = G h` by its rows, the
/// channel max by pixels, the spatial attention and Conv3b by image rows (the channel MLP
/// between the first two, per frame). A lone frame, or three on two cores, then keeps
/// every core busy. Every output is the same sum as in [`forward`], bit for bit.
pub(crate) fn forward_halves(d: &Dims, p: &EncParams, jobs: &mut [FrameJob<'_>]) {
    use rayon::prelude::*;
    let (c, hw, n) = (d.c, d.hw, d.side);
    let (c_mid, p_mid, y_mid) = (c / 2, hw / 2, n / 2);
    for j in jobs.iter_mut() {
        prepare(d, &p.w1aug, j.frame, j.s);
    }
    // Conv1a + ReLU + BN, by channels.
    let mut tasks = Vec::with_capacity(2 * jobs.len());
    for j in jobs.iter_mut() {
        let S {
            xpad,
            b1,
            offs1,
            reg1,
            pre,
            h,
            avg_c,
            max_c,
            argmax_c,
            want_argmax,
            ..
        } = &mut *j.s;
        let conv = Conv1 {
            xpad,
            b1,
            offs: offs1,
            reg: reg1,
        };
        let (pre0, pre1) = pre.split_at_mut(c_mid * hw);
        let (h0, h1) = h.split_at_mut(c_mid * d.lh);
        let (a0, a1) = avg_c.split_at_mut(c_mid);
        let (m0, m1) = max_c.split_at_mut(c_mid);
        let (i0, i1) = argmax_c.split_at_mut(c_mid);
        let pools0 = Pools {
            avg: a0,
            max: m0,
            argmax: i0,
        };
        let pools1 = Pools {
            avg: a1,
            max: m1,
            argmax: i1,
        };
        let want = *want_argmax;
        tasks.push((conv, j.kept, 0, c_mid, pre0, h0, pools0, want));
        tasks.push((conv, j.kept, c_mid, c, pre1, h1, pools1, want));
    }
    tasks
        .into_par_iter()
        .for_each(|(conv, kept, c0, c1, pre, h, mut pools, want)| {
            conv_bn_part(d, p, &conv, kept, c0, c1, pre, h, &mut pools, want)
        });
    for j in jobs.iter_mut() {
        let S {
            avg_c,
            max_c,
            hid_avg,
            hid_max,
            att,
            g,
            ..
        } = &mut *j.s;
        attention(d, p, avg_c, max_c, hid_avg, hid_max, att, g);
    }
    // U = G h by its rows (half the taps each), the channel max by pixels.
    let mut tasks = Vec::with_capacity(2 * jobs.len());
    for j in jobs.iter_mut() {
        let S {
            offs_h,
            reg_h,
            h,
            u,
            mx,
            amax,
            att,
            g,
            want_argmax,
            ..
        } = &mut *j.s;
        let (u0, u1) = u.split_at_mut(5 * hw);
        let (mx0, mx1) = mx.split_at_mut(p_mid);
        let (am0, am1) = amax.split_at_mut(p_mid);
        let (h, att, g, want) = (&*h, &*att, &*g, *want_argmax);
        let tap = (&offs_h[..], &*reg_h);
        tasks.push((h, att, g, tap, 0, 5, u0, 0, p_mid, mx0, am0, want));
        tasks.push((h, att, g, tap, 5, 10, u1, p_mid, hw, mx1, am1, want));
    }
    tasks.into_par_iter().for_each(
        |(h, att, g, (offs, reg), r0, r1, u, p0, p1, mx, amax, want)| {
            taps_part(d, g, Windows::new(h, offs, reg), r0..r1, u);
            channel_max_part(d, att, h, p0..p1, mx, amax, want);
        },
    );
    // Spatial attention, then Conv3b, by image rows.
    let mut tasks = Vec::with_capacity(2 * jobs.len());
    for j in jobs.iter_mut() {
        let S { u, mx, s: sa, .. } = &mut *j.s;
        let (s0, s1) = sa.split_at_mut(y_mid * n);
        let (mean, mx) = (&u[9 * hw..], &mx[..]);
        tasks.push((mean, mx, 0, y_mid, s0));
        tasks.push((mean, mx, y_mid, n, s1));
    }
    tasks
        .into_par_iter()
        .for_each(|(mean, mx, y0, y1, out)| spatial_att_part(d, p, mean, mx, y0, y1, out));
    let mut tasks = Vec::with_capacity(2 * jobs.len());
    for j in jobs.iter_mut() {
        let (z0, z1) = j.z.split_at_mut(y_mid * n);
        let (u, sa) = (&j.s.u[..], &j.s.s[..]);
        tasks.push((u, sa, 0, y_mid, z0));
        tasks.push((u, sa, y_mid, n, z1));
    }
    tasks
        .into_par_iter()
        .for_each(|(u, sa, y0, y1, z)| conv3b_part(d, p, u, sa, y0, y1, z));
}

#[cfg(test)]
pub(crate) mod tests;
