//! [`FastNet`]: the same network as [`TrackerNet`], run by a purpose-built CPU engine.
//!
//! The whole network is one candle custom op, `(observations, flat parameters) -> packed
//! outputs`, whose backward pass is written by hand. The losses (PPO's surrogate, the value
//! loss, the auxiliary segmentation and motion-in-depth losses) stay ordinary candle graph
//! code on the small outputs, so `ppo-aux` trains a `FastNet` through the same [`Policy`]
//! trait as the reference. One op rather than one per layer because the cost of this network
//! is in moving feature maps: fused per frame, a frame's maps stay in the core's cache, and
//! no `(B x 32 x 64 x 64)` tensor is ever formed (the reference forms several).
//!
//! What makes it fast:
//! - the spatial encoder runs frame by frame, fused (module `spatial`): Conv1a's product, the
//!   batch-norm affine and ReLU in one sweep, the channel attention folded into Conv3b's
//!   weights, and only Z (`H x W`) kept per frame;
//! - each distinct frame of a batch is encoded once (consecutive steps of one environment
//!   share two of their three frames), and batch-norm's statistics and gradients weight it by
//!   how often it occurs, so the result is the reference's;
//! - in rollouts, the frames of the previous call are kept with their Z, so each step
//!   encodes only its new frame;
//! - matrix products go through `gemm` with its AVX-512 kernels (runtime dispatch);
//! - work is split into fixed chunks (of samples, of frames) run on rayon's pool and
//!   reduced in chunk order, so results do not depend on the thread count or scheduling.
//!
//! Memory is bounded by a frame's scratch per worker plus, per sample, Z and the small
//! temporal activations: the backward pass recomputes each frame's encoder activations
//! rather than storing them.

mod gemm;
pub mod layout;
mod rows;
mod simd;
pub use simd::{portable_kernels, set_portable_kernels};
mod spatial;
mod temporal;

use std::collections::{BTreeMap, HashMap};
use std::sync::{Arc, Mutex, MutexGuard};

use candle_core::{CpuStorage, CustomOp2, DType, Device, Layout, Shape, Storage, Tensor, Var};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::batch_norm::BnMode;
use crate::checkpoint::{RUNNING_MEAN, RUNNING_VAR};
use crate::config::{TEMPORAL_KERNEL, TEMPORAL_STRIDE, TrackerNetConfig};
use crate::error::{Error, Result};
use crate::net::{NetOutput, TrackerNet};
use crate::policy::Policy;
pub use layout::{ParamLayout, ParamSlot};
use spatial::{EncGrads, EncParams, SpatialScratch};
use temporal::{TActs, TActsChunk, TActsRef, TGrads, TOffsets, TParams, TemporalScratch};

/// Samples per chunk of temporal-encoder work in the backward pass (each chunk has its own
/// gradient accumulator, summed in chunk order).
const SAMPLE_CHUNK: usize = 32;
/// Samples per chunk in the forward pass: small for small batches, so a rollout batch of a
/// few environments still spreads over every core, large for large ones, so Fc1's weights
/// are read once per 32 samples. (Each sample's result does not depend on it.)
fn forward_chunk(b: usize) -> usize {
    if b >= 128 {
        SAMPLE_CHUNK
    } else if b >= 8 {
        4
    } else {
        1
    }
}
/// Frames per chunk of spatial-encoder work.
const FRAME_CHUNK: usize = 4;
/// Batch-norm epsilon and momentum (PyTorch's).
const BN_EPS: f32 = 1e-5;
const BN_MOMENTUM: f64 = 0.1;

/// Sizes derived from a [`TrackerNetConfig`].
#[derive(Debug, Clone)]
pub(crate) struct Dims {
    f: usize,
    ci: usize,
    side: usize,
    hw: usize,
    c: usize,
    ah: usize,
    k1: usize,
    cc: usize,
    tc: usize,
    wc: usize,
    k: usize,
    stride: usize,
    n4a: usize,
    nw: usize,
    flat_w: usize,
    fd: usize,
    h0: usize,
    h1: usize,
    ch: usize,
    a: usize,
}

impl Dims {
    fn new(cfg: &TrackerNetConfig) -> Self {
        let nw = cfg.w_size();
        Self {
            f: cfg.frames,
            ci: cfg.channels,
            side: cfg.image_size,
            hw: cfg.image_size * cfg.image_size,
            c: cfg.encoder_channels,
            ah: cfg.attention_hidden,
            k1: cfg.channels * 9 + 1,
            cc: cfg.concat_channels(),
            tc: cfg.temporal_channels,
            wc: cfg.w_channels,
            k: TEMPORAL_KERNEL,
            stride: TEMPORAL_STRIDE,
            n4a: cfg.conv4a_size(),
            nw,
            flat_w: cfg.w_channels * nw * nw,
            fd: cfg.feature_dim,
            h0: cfg.actor_hidden[0],
            h1: cfg.actor_hidden[1],
            ch: cfg.critic_hidden,
            a: cfg.action_dim,
        }
    }

    /// Values per sample in the op's packed output: mean, value, Z of every frame, W.
    fn out_width(&self) -> usize {
        self.a + 1 + self.f * self.hw + self.flat_w
    }
}

/// Switches for the engine's two kinds of frame sharing (both on by default). Turning
/// them off gives the cost of encoding every frame of every observation, the work the
/// reference and PyTorch do.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FastOptions {
    /// Encode each distinct frame of a batch once (consecutive steps share frames).
    pub share_frames: bool,
    /// In evaluation mode, keep the previous call's frames and their Z, so a rollout step
    /// encodes only its new frame.
    pub cache_frames: bool,
}

impl Default for FastOptions {
    fn default() -> Self {
        Self {
            share_frames: true,
            cache_frames: true,
        }
    }
}

/// One worker's scratch.
struct Worker {
    sp: SpatialScratch,
    tp: TemporalScratch,
}

/// Z of recently encoded frames, for rollouts (evaluation mode only).
#[derive(Default)]
struct FrameCache {
    /// The encoder's parameters and batch-norm statistics the entries were made with.
    key: Vec<u32>,
    frames: Vec<f32>,
    z: Vec<f32>,
    index: HashMap<u64, Vec<usize>>,
}

struct Engine {
    cfg: TrackerNetConfig,
    d: Dims,
    layout: ParamLayout,
    to: TOffsets,
    enc_range: std::ops::Range<usize>,
    running: Mutex<(Vec<f32>, Vec<f32>)>,
    workers: Mutex<Vec<Worker>>,
    /// Large buffers kept between calls: allocating (and page-faulting) ~170 MB per
    /// 640-sample update cost more than a tenth of it.
    pool: Mutex<Vec<Vec<f32>>>,
    cache: Mutex<FrameCache>,
    options: Mutex<FastOptions>,
}

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    // A worker that panicked cannot leave these in a state that matters: every use
    // overwrites what it reads.
    m.lock().unwrap_or_else(|e| e.into_inner())
}

fn frame_hash(x: &[f32]) -> u64 {
    let mut h = [
        0x9E37_79B9_7F4A_7C15u64,
        0xC2B2_AE3D_27D4_EB4F,
        0x1656_67B1_9E37_79F9,
        0x27D4_EB2F_1656_67C5,
    ];
    for (i, chunk) in x.chunks(4).enumerate() {
        for (j, v) in chunk.iter().enumerate() {
            h[j] = (h[j] ^ v.to_bits() as u64)
                .wrapping_mul(0x100_0000_01B3)
                .rotate_left(17);
        }
        if i % 64 == 63 {
            h[0] = h[0].wrapping_add(h[3]);
        }
    }
    h[0] ^ h[1].rotate_left(7) ^ h[2].rotate_left(23) ^ h[3].rotate_left(41)
}

impl Engine {
    fn new(cfg: TrackerNetConfig) -> Self {
        let d = Dims::new(&cfg);
        let layout = ParamLayout::new(&cfg);
        let s = |n: &str| layout.r(n).start;
        let to = TOffsets {
            w4a: s("conv4a.weight"),
            b4a: s("conv4a.bias"),
            w4b: s("conv4b.weight"),
            b4b: s("conv4b.bias"),
            fc1: s("fc1.weight"),
            fc1b: s("fc1.bias"),
            a0: s("actor.0.weight"),
            a0b: s("actor.0.bias"),
            a2: s("actor.2.weight"),
            a2b: s("actor.2.bias"),
            a4: s("actor.4.weight"),
            a4b: s("actor.4.bias"),
            c0: s("critic.0.weight"),
            c0b: s("critic.0.bias"),
            c2: s("critic.2.weight"),
            c2b: s("critic.2.bias"),
        };
        let enc: Vec<_> = layout
            .slots
            .iter()
            .filter(|s| s.name.starts_with("enc."))
            .collect();
        let enc_range = enc[0].offset..enc[enc.len() - 1].offset + enc[enc.len() - 1].len;
        let c = cfg.encoder_channels;
        Self {
            cfg,
            d,
            layout,
            to,
            enc_range,
            running: Mutex::new((vec![0.0; c], vec![1.0; c])),
            workers: Mutex::new(Vec::new()),
            pool: Mutex::new(Vec::new()),
            cache: Mutex::new(FrameCache::default()),
            options: Mutex::new(FastOptions::default()),
        }
    }

    fn worker(&self) -> Worker {
        lock(&self.workers).pop().unwrap_or_else(|| Worker {
            sp: SpatialScratch::new(&self.d),
            tp: TemporalScratch::new(&self.d, SAMPLE_CHUNK),
        })
    }

    fn give_back(&self, w: Worker) {
        lock(&self.workers).push(w);
    }

    /// A zeroed buffer of `len` values, reusing a pooled one where one is large enough.
    fn take(&self, len: usize) -> Vec<f32> {
        let mut pool = lock(&self.pool);
        let pick = pool
            .iter()
            .enumerate()
            .filter(|(_, v)| v.capacity() >= len)
            .min_by_key(|(_, v)| v.capacity())
            .map(|(i, _)| i);
        let mut v = match pick {
            Some(i) => pool.swap_remove(i),
            None => Vec::with_capacity(len),
        };
        drop(pool);
        v.clear();
        v.resize(len, 0.0);
        v
    }

    /// Returns a buffer to the pool.
    fn give(&self, v: Vec<f32>) {
        let mut pool = lock(&self.pool);
        if pool.len() < 96 {
            pool.push(v);
        }
    }

    fn tparams<'a>(&self, flat: &'a [f32]) -> TParams<'a> {
        let g = |n: &str| &flat[self.layout.r(n)];
        TParams {
            w4a: g("conv4a.weight"),
            b4a: g("conv4a.bias"),
            w4b: g("conv4b.weight"),
            b4b: g("conv4b.bias"),
            fc1: g("fc1.weight"),
            fc1b: g("fc1.bias"),
            a0: g("actor.0.weight"),
            a0b: g("actor.0.bias"),
            a2: g("actor.2.weight"),
            a2b: g("actor.2.bias"),
            a4: g("actor.4.weight"),
            a4b: g("actor.4.bias"),
            c0: g("critic.0.weight"),
            c0b: g("critic.0.bias"),
            c2: g("critic.2.weight"),
            c2b: g("critic.2.bias"),
        }
    }

    /// The encoder's weights (batch-norm statistics set later).
    fn enc_params(&self, flat: &[f32]) -> EncParams {
        let d = &self.d;
        let g = |n: &str| flat[self.layout.r(n)].to_vec();
        let w1 = g("enc.conv1a.weight");
        let b1 = g("enc.conv1a.bias");
        let mut w1aug = vec![0.0; d.c * d.k1];
        for c in 0..d.c {
            w1aug[c * d.k1..c * d.k1 + d.k1 - 1]
                .copy_from_slice(&w1[c * (d.k1 - 1)..(c + 1) * (d.k1 - 1)]);
            w1aug[c * d.k1 + d.k1 - 1] = b1[c];
        }
        EncParams {
            w1aug,
            gamma: g("enc.bn.weight"),
            fc1: g("enc.ca.fc1.weight"),
            fc1b: g("enc.ca.fc1.bias"),
            fc2: g("enc.ca.fc2.weight"),
            fc2b: g("enc.ca.fc2.bias"),
            sa: g("enc.sa.conv.weight"),
            sab: flat[self.layout.r("enc.sa.conv.bias")][0],
            w3: g("enc.conv3b.weight"),
            b3: flat[self.layout.r("enc.conv3b.bias")][0],
            ..EncParams::default()
        }
    }
}

/// Frames of the batch: which distinct frame each `(sample, frame)` is, and how often each
/// distinct frame occurs.
struct Frames {
    /// Index into the observation data (`sample * f + frame`) of each distinct frame.
    unique: Vec<usize>,
    /// Distinct-frame index of each `(sample, frame)`.
    occ: Vec<usize>,
    /// Occurrences of each distinct frame.
    mult: Vec<u32>,
}

fn dedupe(obs: &[f32], b: usize, f: usize, per_frame: usize, share: bool) -> Frames {
    let frame = |i: usize| &obs[i * per_frame..(i + 1) * per_frame];
    let mut unique = Vec::with_capacity(b * f);
    let mut occ = Vec::with_capacity(b * f);
    let mut mult = Vec::with_capacity(b * f);
    for s in 0..b {
        for k in 0..f {
            let i = s * f + k;
            let mut found = None;
            if share {
                // Consecutive steps: frame k of this sample is frame k + 1 of the last one;
                // a reset stack repeats its first frame.
                let mut cands = [None, None];
                if s > 0 && k + 1 < f {
                    cands[0] = Some(i - f + 1);
                }
                if k > 0 {
                    cands[1] = Some(i - 1);
                }
                for j in cands.into_iter().flatten() {
                    if frame(j) == frame(i) {
                        found = Some(occ[j]);
                        break;
                    }
                }
            }
            match found {
                Some(u) => {
                    occ.push(u);
                    mult[u] += 1;
                }
                None => {
                    occ.push(unique.len());
                    unique.push(i);
                    mult.push(1);
                }
            }
        }
    }
    Frames { unique, occ, mult }
}

/// What the forward pass leaves for the backward pass.
struct Saved {
    train: bool,
    b: usize,
    frames: Frames,
    z: Vec<f32>,
    enc: EncParams,
    acts: TActs,
}

/// The custom op: `(obs (B, f, C, H, W), flat params (P)) -> (B, out_width)`.
struct NetOp {
    engine: Arc<Engine>,
    mode: BnMode,
    saved: Mutex<Option<Saved>>,
}

fn cpu_f32<'a>(s: &'a CpuStorage, l: &Layout, what: &str) -> candle_core::Result<&'a [f32]> {
    match s {
        CpuStorage::F32(v) => match l.contiguous_offsets() {
            Some((a, b)) => Ok(&v[a..b]),
            None => candle_core::bail!("fast net: {what} must be contiguous"),
        },
        _ => candle_core::bail!("fast net: {what} must be f32"),
    }
}

fn split_acts<'a>(acts: &'a mut TActs, d: &Dims, n: usize) -> Vec<TActsChunk<'a>> {
    let na = d.tc * d.n4a * d.n4a;
    acts.a4
        .chunks_mut(n * na)
        .zip(acts.w.chunks_mut(n * d.flat_w))
        .zip(acts.feat.chunks_mut(n * d.fd))
        .zip(acts.h0.chunks_mut(n * d.h0))
        .zip(acts.h1.chunks_mut(n * d.h1))
        .zip(acts.mean.chunks_mut(n * d.a))
        .zip(acts.c1.chunks_mut(n * d.ch))
        .zip(acts.value.chunks_mut(n))
        .map(
            |(((((((a4, w), feat), h0), h1), mean), c1), value)| TActsChunk {
                a4,
                w,
                feat,
                h0,
                h1,
                mean,
                c1,
                value,
            },
        )
        .collect()
}

impl NetOp {
    fn run_forward(&self, obs: &[f32], flat: &[f32]) -> candle_core::Result<Vec<f32>> {
        let e = &*self.engine;
        let d = &e.d;
        let per_frame = d.ci * d.hw;
        let per_obs = d.f * per_frame;
        if !obs.len().is_multiple_of(per_obs) || flat.len() != e.layout.len {
            candle_core::bail!("fast net: bad input sizes {} / {}", obs.len(), flat.len());
        }
        let b = obs.len() / per_obs;
        let options = *lock(&e.options);
        let train = self.mode == BnMode::Train;
        let frames = dedupe(obs, b, d.f, per_frame, options.share_frames);
        let nu = frames.unique.len();
        let frame = |u: usize| &obs[frames.unique[u] * per_frame..][..per_frame];
        let mut enc = e.enc_params(flat);
        let beta = flat[e.layout.r("enc.bn.bias")].to_vec();
        // Batch-norm statistics: the running ones, or (training) the batch's, each distinct
        // frame weighted by its occurrences.
        if train {
            let chunks: Vec<(Vec<f64>, Vec<f64>)> = (0..nu.div_ceil(FRAME_CHUNK))
                .into_par_iter()
                .map(|ci| {
                    let mut w = e.worker();
                    let (mut s1, mut s2) = (vec![0f64; d.c], vec![0f64; d.c]);
                    for u in ci * FRAME_CHUNK..((ci + 1) * FRAME_CHUNK).min(nu) {
                        spatial::conv_stats(
                            d,
                            &enc.w1aug,
                            frame(u),
                            &mut w.sp,
                            frames.mult[u] as f64,
                            &mut s1,
                            &mut s2,
                        );
                    }
                    e.give_back(w);
                    (s1, s2)
                })
                .collect();
            let (mut s1, mut s2) = (vec![0f64; d.c], vec![0f64; d.c]);
            for (a, b2) in &chunks {
                for c in 0..d.c {
                    s1[c] += a[c];
                    s2[c] += b2[c];
                }
            }
            let count = (b * d.f * d.hw) as f64;
            let mean: Vec<f64> = s1.iter().map(|s| s / count).collect();
            let var: Vec<f64> = s2
                .iter()
                .zip(&mean)
                .map(|(s, m)| (s / count - m * m).max(0.0))
                .collect();
            let mut run = lock(&e.running);
            let unbias = count / (count - 1.0).max(1.0);
            for c in 0..d.c {
                run.0[c] = ((1.0 - BN_MOMENTUM) * run.0[c] as f64 + BN_MOMENTUM * mean[c]) as f32;
                run.1[c] =
                    ((1.0 - BN_MOMENTUM) * run.1[c] as f64 + BN_MOMENTUM * var[c] * unbias) as f32;
            }
            drop(run);
            let mu: Vec<f32> = mean.iter().map(|&m| m as f32).collect();
            let inv: Vec<f32> = var
                .iter()
                .map(|&v| 1.0 / (v as f32 + BN_EPS).sqrt())
                .collect();
            enc.set_stats(&mu, &inv, &beta);
        } else {
            let run = lock(&e.running);
            let inv: Vec<f32> = run.1.iter().map(|&v| 1.0 / (v + BN_EPS).sqrt()).collect();
            let mu = run.0.clone();
            drop(run);
            enc.set_stats(&mu, &inv, &beta);
        }
        // Z of every distinct frame: from the rollout cache where it holds the frame.
        let mut z = e.take(nu * d.hw);
        let mut have = vec![false; nu];
        let use_cache = !train && options.cache_frames;
        let mut hashes = Vec::new();
        if use_cache {
            let mut key: Vec<u32> = flat[e.enc_range.clone()]
                .iter()
                .map(|v| v.to_bits())
                .collect();
            key.extend(enc.mu.iter().chain(&enc.inv).map(|v| v.to_bits()));
            let mut cache = lock(&e.cache);
            if cache.key != key {
                *cache = FrameCache {
                    key,
                    ..FrameCache::default()
                };
            }
            hashes = (0..nu).map(|u| frame_hash(frame(u))).collect();
            #[allow(clippy::needless_range_loop)]
            for u in 0..nu {
                if let Some(slots) = cache.index.get(&hashes[u]) {
                    for &j in slots {
                        if cache.frames[j * per_frame..(j + 1) * per_frame] == *frame(u) {
                            z[u * d.hw..(u + 1) * d.hw]
                                .copy_from_slice(&cache.z[j * d.hw..(j + 1) * d.hw]);
                            have[u] = true;
                            break;
                        }
                    }
                }
            }
        }
        z.par_chunks_mut(FRAME_CHUNK * d.hw)
            .enumerate()
            .for_each(|(ci, zc)| {
                let lo = ci * FRAME_CHUNK;
                if (lo..(lo + FRAME_CHUNK).min(nu)).all(|u| have[u]) {
                    return;
                }
                let mut w = e.worker();
                w.sp.want_argmax = false;
                for (j, zu) in zc.chunks_mut(d.hw).enumerate() {
                    if !have[lo + j] {
                        spatial::forward(d, &enc, frame(lo + j), &mut w.sp, zu);
                    }
                }
                e.give_back(w);
            });
        if use_cache {
            let mut cache = lock(&e.cache);
            cache.frames.clear();
            cache.z.clear();
            cache.index.clear();
            for (u, &h) in hashes.iter().enumerate() {
                cache.frames.extend_from_slice(frame(u));
                cache.index.entry(h).or_default().push(u);
            }
            cache.z.extend_from_slice(&z);
        }
        // The temporal encoder and the heads.
        let mut acts = TActs::with(d, b, &mut |n| e.take(n));
        let tp = e.tparams(flat);
        {
            let zref = temporal::ZSrc {
                z: &z,
                occ: &frames.occ,
            };
            let per = forward_chunk(b);
            split_acts(&mut acts, d, per)
                .into_par_iter()
                .enumerate()
                .for_each(|(ci, mut chunk)| {
                    let mut w = e.worker();
                    let s0 = ci * per;
                    let count = per.min(b - s0);
                    temporal::forward(d, &tp, zref, s0, count, &mut chunk, &mut w.tp);
                    e.give_back(w);
                });
        }
        // Pack: mean, value, Z per frame, W.
        let ow = d.out_width();
        let mut out = vec![0f32; b * ow];
        for (s, row) in out.chunks_mut(ow).enumerate() {
            row[..d.a].copy_from_slice(&acts.mean[s * d.a..(s + 1) * d.a]);
            row[d.a] = acts.value[s];
            for k in 0..d.f {
                let u = frames.occ[s * d.f + k];
                row[d.a + 1 + k * d.hw..d.a + 1 + (k + 1) * d.hw]
                    .copy_from_slice(&z[u * d.hw..(u + 1) * d.hw]);
            }
            row[d.a + 1 + d.f * d.hw..].copy_from_slice(&acts.w[s * d.flat_w..(s + 1) * d.flat_w]);
        }
        *lock(&self.saved) = Some(Saved {
            train,
            b,
            frames,
            z,
            enc,
            acts,
        });
        Ok(out)
    }

    fn run_backward(
        &self,
        obs: &[f32],
        flat: &[f32],
        grad_out: &[f32],
    ) -> candle_core::Result<Vec<f32>> {
        let e = &*self.engine;
        let d = &e.d;
        let saved = lock(&self.saved)
            .take()
            .ok_or_else(|| candle_core::Error::msg("fast net: backward without a forward pass"))?;
        let Saved {
            train,
            b,
            frames,
            z,
            enc,
            acts,
        } = saved;
        let ow = d.out_width();
        let per_frame = d.ci * d.hw;
        // Upstream gradients, unpacked.
        let mut gm = e.take(b * d.a);
        let mut gv = e.take(b);
        let mut gz = e.take(b * d.f * d.hw);
        let mut gw = e.take(b * d.flat_w);
        for (s, row) in grad_out.chunks(ow).enumerate() {
            gm[s * d.a..(s + 1) * d.a].copy_from_slice(&row[..d.a]);
            gv[s] = row[d.a];
            gz[s * d.f * d.hw..(s + 1) * d.f * d.hw]
                .copy_from_slice(&row[d.a + 1..d.a + 1 + d.f * d.hw]);
            gw[s * d.flat_w..(s + 1) * d.flat_w].copy_from_slice(&row[d.a + 1 + d.f * d.hw..]);
        }
        let tp = e.tparams(flat);
        let zref = temporal::ZSrc {
            z: &z,
            occ: &frames.occ,
        };
        let na = d.tc * d.n4a * d.n4a;
        let mut dz_samples = e.take(b * d.f * d.hw);
        let nchunks = b.div_ceil(SAMPLE_CHUNK);
        let tgrads: Vec<Vec<f32>> = dz_samples
            .par_chunks_mut(SAMPLE_CHUNK * d.f * d.hw)
            .enumerate()
            .map(|(ci, dzc)| {
                let mut w = e.worker();
                let mut grad = e.take(e.layout.len);
                let s0 = ci * SAMPLE_CHUNK;
                let n = SAMPLE_CHUNK.min(b - s0);
                let r = |per: usize| s0 * per..(s0 + n) * per;
                let aref = TActsRef {
                    a4: &acts.a4[r(na)],
                    w: &acts.w[r(d.flat_w)],
                    feat: &acts.feat[r(d.fd)],
                    h0: &acts.h0[r(d.h0)],
                    h1: &acts.h1[r(d.h1)],
                    mean: &acts.mean[r(d.a)],
                    c1: &acts.c1[r(d.ch)],
                };
                let up = TGrads {
                    mean: &gm[r(d.a)],
                    value: &gv[r(1)],
                    w: &gw[r(d.flat_w)],
                    z: &gz[r(d.f * d.hw)],
                };
                temporal::backward(
                    d, &tp, &e.to, zref, s0, n, &aref, &up, &mut grad, dzc, &mut w.tp,
                );
                e.give_back(w);
                grad
            })
            .collect();
        debug_assert_eq!(tgrads.len(), nchunks);
        // Each distinct frame's gradient of Z, summed over its occurrences.
        let nu = frames.unique.len();
        let mut dzu = e.take(nu * d.hw);
        for (i, &u) in frames.occ.iter().enumerate() {
            for (o, &g) in dzu[u * d.hw..(u + 1) * d.hw]
                .iter_mut()
                .zip(&dz_samples[i * d.hw..(i + 1) * d.hw])
            {
                *o += g;
            }
        }
        let frame = |u: usize| &obs[frames.unique[u] * per_frame..][..per_frame];
        let egrads: Vec<EncGrads> = (0..nu.div_ceil(FRAME_CHUNK))
            .into_par_iter()
            .map(|ci| {
                let mut w = e.worker();
                let mut acc = EncGrads::new(d);
                let mut zbuf = vec![0f32; d.hw];
                w.sp.want_argmax = true;
                for u in ci * FRAME_CHUNK..((ci + 1) * FRAME_CHUNK).min(nu) {
                    spatial::forward(d, &enc, frame(u), &mut w.sp, &mut zbuf);
                    spatial::backward(
                        d,
                        &enc,
                        &mut w.sp,
                        &dzu[u * d.hw..(u + 1) * d.hw],
                        frames.mult[u] as f32,
                        train,
                        &mut acc,
                    );
                }
                e.give_back(w);
                acc
            })
            .collect();
        let mut eg = EncGrads::new(d);
        for g in &egrads {
            eg.add(g);
        }
        // Assemble the flat gradient.
        let mut grad = vec![0f32; e.layout.len];
        for t in tgrads {
            for (o, &v) in grad.iter_mut().zip(&t) {
                *o += v;
            }
            e.give(t);
        }
        for v in [gm, gv, gz, gw, dz_samples, dzu, z] {
            e.give(v);
        }
        for v in acts.into_buffers() {
            e.give(v);
        }
        let count = (b * d.f * d.hw) as f32;
        let w1 = e.layout.r("enc.conv1a.weight").start;
        let b1 = e.layout.r("enc.conv1a.bias").start;
        for c in 0..d.c {
            let alpha = enc.gamma[c] * enc.inv[c];
            let (beta, delta) = if train {
                (-alpha * eg.dbeta[c] / count, -alpha * eg.dgamma[c] / count)
            } else {
                (0.0, 0.0)
            };
            for j in 0..d.k1 {
                let v = alpha * eg.a1[c * d.k1 + j]
                    + beta * eg.a23[c * d.k1 + j]
                    + delta * eg.a23[(d.c + c) * d.k1 + j];
                if j + 1 < d.k1 {
                    grad[w1 + c * (d.k1 - 1) + j] = v;
                } else {
                    grad[b1 + c] = v;
                }
            }
        }
        let mut put = |name: &str, v: &[f32]| {
            let r = e.layout.r(name);
            grad[r].copy_from_slice(v);
        };
        put("enc.bn.weight", &eg.dgamma);
        put("enc.bn.bias", &eg.dbeta);
        put("enc.ca.fc1.weight", &eg.dfc1);
        put("enc.ca.fc1.bias", &eg.dfc1b);
        put("enc.ca.fc2.weight", &eg.dfc2);
        put("enc.ca.fc2.bias", &eg.dfc2b);
        put("enc.sa.conv.weight", &eg.dsa);
        put("enc.sa.conv.bias", &[eg.dsab]);
        put("enc.conv3b.weight", &eg.dw3);
        put("enc.conv3b.bias", &[eg.db3]);
        Ok(grad)
    }
}

impl CustomOp2 for NetOp {
    fn name(&self) -> &'static str {
        "rl-policy-fast-net"
    }

    fn cpu_fwd(
        &self,
        s1: &CpuStorage,
        l1: &Layout,
        s2: &CpuStorage,
        l2: &Layout,
    ) -> candle_core::Result<(CpuStorage, Shape)> {
        let obs = cpu_f32(s1, l1, "observations")?;
        let flat = cpu_f32(s2, l2, "parameters")?;
        let out = self.run_forward(obs, flat)?;
        let b = out.len() / self.engine.d.out_width();
        Ok((
            CpuStorage::F32(out),
            Shape::from((b, self.engine.d.out_width())),
        ))
    }

    fn bwd(
        &self,
        arg1: &Tensor,
        arg2: &Tensor,
        _res: &Tensor,
        grad_res: &Tensor,
    ) -> candle_core::Result<(Option<Tensor>, Option<Tensor>)> {
        let g = grad_res.contiguous()?;
        let (gs, gl) = g.storage_and_layout();
        let (os, ol) = arg1.storage_and_layout();
        let (ps, pl) = arg2.storage_and_layout();
        let (Storage::Cpu(gs), Storage::Cpu(os), Storage::Cpu(ps)) = (&*gs, &*os, &*ps) else {
            candle_core::bail!("fast net: CPU tensors only");
        };
        let grad = self.run_backward(
            cpu_f32(os, ol, "observations")?,
            cpu_f32(ps, pl, "parameters")?,
            cpu_f32(gs, gl, "output gradient")?,
        )?;
        let n = grad.len();
        Ok((None, Some(Tensor::from_vec(grad, n, arg2.device())?)))
    }
}

/// The hierarchical controller's network (Table A1) on the fast CPU engine: the same
/// parameters, outputs and gradients as [`TrackerNet`], behind the same [`Policy`] trait.
///
/// Its weights are one flat variable (see [`ParamLayout`]) plus the log-std; checkpoints
/// use the reference's tensor names, so either network loads the other's.
pub struct FastNet {
    engine: Arc<Engine>,
    flat: Var,
    log_std: Var,
    vars: Vec<(String, Var)>,
}

impl std::fmt::Debug for FastNet {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("FastNet")
            .field("config", &self.engine.cfg)
            .field("options", &self.options())
            .finish()
    }
}

impl FastNet {
    /// A freshly initialised network: the same weights, bit for bit, as
    /// [`TrackerNet::new`] with the same seed.
    pub fn new(config: TrackerNetConfig, seed: u64) -> Result<Self> {
        Self::from_reference(&TrackerNet::new(config, seed, &Device::Cpu)?)
    }

    /// The same network as `net` (weights, log-std and batch-norm statistics copied).
    pub fn from_reference(net: &TrackerNet) -> Result<Self> {
        let state: HashMap<String, Tensor> = net.state_tensors().into_iter().collect();
        Self::from_state(*net.config(), &state)
    }

    /// A network from named tensors (the reference's names, with the batch-norm buffers).
    pub fn from_state(config: TrackerNetConfig, tensors: &HashMap<String, Tensor>) -> Result<Self> {
        config.validate()?;
        let engine = Arc::new(Engine::new(config));
        let flat = Var::zeros(engine.layout.len, DType::F32, &Device::Cpu)?;
        let log_std = Var::zeros(config.action_dim, DType::F32, &Device::Cpu)?;
        let vars = vec![
            ("log_std".to_string(), log_std.clone()),
            ("params".to_string(), flat.clone()),
        ];
        let net = Self {
            engine,
            flat,
            log_std,
            vars,
        };
        net.load_state(tensors)?;
        Ok(net)
    }

    /// Loads a checkpoint written by either network (see [`TrackerNet::load`]).
    pub fn load(path: &std::path::Path) -> Result<(Self, crate::Sidecar)> {
        let (net, sidecar, _) = TrackerNet::load(path, &Device::Cpu)?;
        Ok((Self::from_reference(&net)?, sidecar))
    }

    /// The same network as a [`TrackerNet`] (the reference).
    pub fn to_reference(&self) -> Result<TrackerNet> {
        let mut state = self.state_tensors();
        let running = (
            state.remove(RUNNING_MEAN).unwrap_or_else(|| unreachable!()),
            state.remove(RUNNING_VAR).unwrap_or_else(|| unreachable!()),
        );
        TrackerNet::from_tensors(self.engine.cfg, state, Some(running), &Device::Cpu)
    }

    /// The architecture.
    pub fn config(&self) -> &TrackerNetConfig {
        &self.engine.cfg
    }

    /// Where each parameter lives in the flat variable.
    pub fn layout(&self) -> &ParamLayout {
        &self.engine.layout
    }

    /// The frame-sharing switches in force.
    pub fn options(&self) -> FastOptions {
        *lock(&self.engine.options)
    }

    /// Sets the frame-sharing switches (and empties the rollout cache).
    pub fn set_options(&self, options: FastOptions) {
        *lock(&self.engine.options) = options;
        *lock(&self.engine.cache) = FrameCache::default();
    }

    /// The batch-norm running mean and variance.
    pub fn running_stats(&self) -> (Vec<f32>, Vec<f32>) {
        lock(&self.engine.running).clone()
    }
}

impl Policy for FastNet {
    fn input_shape(&self) -> (usize, usize, usize, usize) {
        let c = self.config();
        (c.frames, c.channels, c.image_size, c.image_size)
    }

    fn action_dim(&self) -> usize {
        self.config().action_dim
    }

    fn device(&self) -> &Device {
        self.flat.device()
    }

    fn forward(&self, obs: &Tensor, mode: BnMode) -> Result<NetOutput> {
        let d = &self.engine.d;
        let (b, f, c, h, w) = obs.dims5().map_err(|_| shape_err(d, obs))?;
        if (f, c, h, w) != (d.f, d.ci, d.side, d.side) {
            return Err(shape_err(d, obs));
        }
        if !obs.device().is_cpu() {
            return Err(Error::Shape {
                what: "observation device",
                expected: "the CPU (the fast engine is CPU-only)".into(),
                got: format!("{:?}", obs.device()),
            });
        }
        let obs = obs.to_dtype(DType::F32)?.contiguous()?;
        let op = NetOp {
            engine: self.engine.clone(),
            mode,
            saved: Mutex::new(None),
        };
        let out = obs.apply_op2(self.flat.as_tensor(), op)?;
        let mut o = 0;
        let mut take = |n: usize| -> Result<Tensor> {
            let t = out.narrow(1, o, n)?;
            o += n;
            Ok(t)
        };
        let mean = take(d.a)?;
        let value = take(1)?.reshape(b)?;
        let z = take(d.f * d.hw)?.reshape((b, d.f, d.side, d.side))?;
        let wmap = take(d.flat_w)?.reshape((b, d.wc, d.nw, d.nw))?;
        Ok(NetOutput {
            mean,
            value,
            z: Some(z),
            w: Some(wmap),
        })
    }

    fn log_std(&self) -> &Tensor {
        self.log_std.as_tensor()
    }

    fn named_vars(&self) -> &[(String, Var)] {
        &self.vars
    }

    fn state_tensors(&self) -> BTreeMap<String, Tensor> {
        let mut m = BTreeMap::new();
        let flat: Vec<f32> = self.flat.as_tensor().to_vec1().unwrap_or_default();
        for s in &self.engine.layout.slots {
            if let Ok(t) = Tensor::from_slice(
                &flat[s.offset..s.offset + s.len],
                s.shape.as_slice(),
                &Device::Cpu,
            ) {
                m.insert(s.name.clone(), t);
            }
        }
        m.insert("log_std".into(), self.log_std.as_tensor().clone());
        let (rm, rv) = self.running_stats();
        let c = rm.len();
        if let (Ok(a), Ok(b)) = (
            Tensor::from_vec(rm, c, &Device::Cpu),
            Tensor::from_vec(rv, c, &Device::Cpu),
        ) {
            m.insert(RUNNING_MEAN.into(), a);
            m.insert(RUNNING_VAR.into(), b);
        }
        m
    }

    fn load_state(&self, tensors: &HashMap<String, Tensor>) -> Result<()> {
        let e = &self.engine;
        let get = |name: &str, shape: &[usize]| -> Result<Vec<f32>> {
            let t = tensors.get(name).ok_or_else(|| Error::Shape {
                what: "state",
                expected: format!("a tensor named {name}"),
                got: "none".into(),
            })?;
            if t.dims() != shape {
                return Err(Error::Shape {
                    what: "state tensor",
                    expected: format!("{name} {shape:?}"),
                    got: format!("{:?}", t.dims()),
                });
            }
            Ok(t.to_dtype(DType::F32)?.flatten_all()?.to_vec1()?)
        };
        let mut flat = vec![0f32; e.layout.len];
        for s in &e.layout.slots {
            flat[s.offset..s.offset + s.len].copy_from_slice(&get(&s.name, &s.shape)?);
        }
        let log_std = get("log_std", &[e.cfg.action_dim])?;
        let c = e.cfg.encoder_channels;
        let rm = get(RUNNING_MEAN, &[c])?;
        let rv = get(RUNNING_VAR, &[c])?;
        if flat
            .iter()
            .chain(&log_std)
            .chain(&rm)
            .chain(&rv)
            .any(|v| !v.is_finite())
        {
            return Err(Error::NonFinite("state tensors"));
        }
        self.flat
            .set(&Tensor::from_vec(flat, e.layout.len, &Device::Cpu)?)?;
        self.log_std
            .set(&Tensor::from_vec(log_std, e.cfg.action_dim, &Device::Cpu)?)?;
        *lock(&e.running) = (rm, rv);
        *lock(&e.cache) = FrameCache::default();
        Ok(())
    }

    fn architecture(&self) -> serde_json::Value {
        serde_json::to_value(self.config()).unwrap_or(serde_json::Value::Null)
    }
}

fn shape_err(d: &Dims, obs: &Tensor) -> Error {
    Error::Shape {
        what: "observation batch",
        expected: format!("(B, {}, {}, {}, {})", d.f, d.ci, d.side, d.side),
        got: format!("{:?}", obs.dims()),
    }
}
