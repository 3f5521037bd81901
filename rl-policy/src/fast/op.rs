//! The two candle custom ops of the engine, each with its hand-written backward pass: the
//! spatial encoder `(observations, flat parameters) -> Z` and the temporal encoder with the
//! heads `(Z, flat parameters) -> [mean, value, W]`. Z is a tensor of its own, so the
//! segmentation loss reads it and its gradient joins the heads' without copies.

#[allow(unused_imports)]
use super::*;

/// What the encoder's forward pass leaves for its backward pass.
pub(super) struct EncSaved {
    pub(super) train: bool,
    pub(super) frames: Frames,
    /// Z of each distinct frame.
    pub(super) z: Vec<f32>,
    /// Conv1a's pre-activations of the first `kept` distinct frames (training mode, within
    /// [`FastOptions::keep_preactivations_mb`]), `C x hw` each, at the start of the
    /// engine's buffer (which may be longer).
    pub(super) pre: Vec<f32>,
    pub(super) kept: usize,
    pub(super) enc: EncParams,
}

/// What the heads' forward pass leaves for their backward pass.
pub(super) struct HeadSaved {
    pub(super) b: usize,
    pub(super) acts: TActs,
}

/// The spatial encoder: `(obs (B, f, C, H, W), flat params (P)) -> Z (B, f, H, W)`, each
/// distinct frame encoded once (frame sharing, the rollout cache).
pub(super) struct EncodeOp {
    pub(super) engine: Arc<Engine>,
    pub(super) mode: BnMode,
    /// How a lone sample runs (see [`inline`]).
    pub(super) lone: LoneRun,
    pub(super) saved: Mutex<Option<EncSaved>>,
}

/// The temporal encoder and the heads: `(Z (B, f, H, W), flat params (P)) -> (B, a + 1 +
/// flat_w)`, the mean, the value and W of each sample.
pub(super) struct HeadOp {
    pub(super) engine: Arc<Engine>,
    /// Conv4b in the frequency domain (evaluation mode; see [`FastOptions`]).
    pub(super) spectral: bool,
    /// How a lone sample runs (see [`inline`]).
    pub(super) lone: LoneRun,
    pub(super) saved: Mutex<Option<HeadSaved>>,
}

/// Whether a forward pass of `b` samples runs on the calling thread, every loop in order,
/// instead of on rayon's pool: a lone sample picked to run inline. Each call on the pool
/// from outside it is a hand-over to a pool thread and back (about 20 us on the 2-core
/// machines measured), a tenth of a batch-1 pass's time.
fn inline(lone: LoneRun, b: usize) -> bool {
    lone == LoneRun::Inline && b == 1
}

/// `f(i, chunk)` on every `n`-value chunk of `s`, on the pool or, `seq`, in order on the
/// calling thread.
fn each_chunk<T: Send>(
    seq: bool,
    s: &mut [T],
    n: usize,
    f: impl Fn(usize, &mut [T]) + Send + Sync,
) {
    if seq {
        s.chunks_mut(n).enumerate().for_each(|(i, c)| f(i, c));
    } else {
        s.par_chunks_mut(n).enumerate().for_each(|(i, c)| f(i, c));
    }
}

pub(crate) fn cpu_f32<'a>(
    s: &'a CpuStorage,
    l: &Layout,
    what: &str,
) -> candle_core::Result<&'a [f32]> {
    match s {
        CpuStorage::F32(v) => match l.contiguous_offsets() {
            Some((a, b)) => Ok(&v[a..b]),
            None => candle_core::bail!("{what} must be contiguous"),
        },
        _ => candle_core::bail!("{what} must be f32"),
    }
}

pub(super) fn split_acts<'a>(acts: &'a mut TActs, d: &Dims, n: usize) -> Vec<TActsChunk<'a>> {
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

impl Drop for EncodeOp {
    /// A forward pass without a backward one (a training-mode evaluation) hands its
    /// buffers back too.
    fn drop(&mut self) {
        let saved = self.saved.get_mut().map(Option::take);
        if let Ok(Some(s)) = saved {
            self.engine.give(s.z);
            self.engine.give_pre(s.pre);
        }
    }
}

impl EncodeOp {
    /// Z of every sample's frames (`b x f x hw`); `seq`: every loop in order on the calling
    /// thread (see [`inline`]).
    pub(super) fn run_forward(
        &self,
        obs: &[f32],
        flat: &[f32],
        seq: bool,
    ) -> candle_core::Result<Vec<f32>> {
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
        let use_cache = !train && options.cache_frames;
        // Hashing every frame pays where frames recur out of order (shuffled minibatches)
        // and where the rollout cache needs the hashes anyway.
        let mut frames = dedupe(
            obs,
            (b, d.f, per_frame),
            options.share_frames,
            train || use_cache,
            seq,
        );
        let nu = frames.unique.len();
        let frame = |u: usize| &obs[frames.unique[u] * per_frame..][..per_frame];
        let mut enc = e.enc_params(flat);
        let beta = flat[e.layout.r("enc.bn.bias")].to_vec();
        // Training: the first distinct frames' Conv1a pre-activations are kept from the
        // statistics pass, so the forward pass and the backward's recomputation skip Conv1a.
        let per_pre = d.c * d.hw;
        let kept = if train {
            nu.min(options.keep_preactivations_mb * (1 << 20) / (4 * per_pre))
        } else {
            0
        };
        let mut pre_buf = e.take_pre(kept * per_pre);
        let pre = &mut pre_buf[..kept * per_pre];
        // Batch-norm statistics: the running ones, or (training) the batch's, each distinct
        // frame weighted by its occurrences.
        if train {
            let mut slots: Vec<Option<&mut [f32]>> =
                pre.chunks_mut(FRAME_CHUNK * per_pre).map(Some).collect();
            slots.resize_with(nu.div_ceil(FRAME_CHUNK), || None);
            let chunks: Vec<(Vec<f64>, Vec<f64>)> = slots
                .into_par_iter()
                .enumerate()
                .map(|(ci, mut slot)| {
                    let mut w = e.worker();
                    let (mut s1, mut s2) = (vec![0f64; d.c], vec![0f64; d.c]);
                    for u in ci * FRAME_CHUNK..((ci + 1) * FRAME_CHUNK).min(nu) {
                        let k = u - ci * FRAME_CHUNK;
                        let keep = slot
                            .as_deref_mut()
                            .and_then(|p| p.get_mut(k * per_pre..(k + 1) * per_pre));
                        spatial::conv_stats(
                            d,
                            &enc.w1aug,
                            frame(u),
                            &mut w.sp,
                            keep,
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
        // Z of every distinct frame: from the rollout cache where it holds the frame, from
        // the encoder below otherwise (every value written, so the buffer is not zeroed).
        let mut z = e.take_dirty(nu * d.hw);
        // The cache slot holding each distinct frame (none without the cache).
        let slot: Vec<Option<usize>>;
        let mut hashes = Vec::new();
        if !use_cache {
            slot = vec![None; nu];
        } else {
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
            hashes = std::mem::take(&mut frames.hash);
            let cache = &*cache;
            let find = |u: usize| cache.find(hashes[u], frame(u));
            slot = if seq {
                (0..nu).map(find).collect()
            } else {
                (0..nu).into_par_iter().map(find).collect()
            };
            let slot = &slot;
            each_chunk(seq, &mut z, d.hw, |u, zu| {
                if let Some(j) = slot[u] {
                    zu.copy_from_slice(&cache.z[j * d.hw..(j + 1) * d.hw]);
                }
            });
        }
        // The frames the cache did not hold, in chunks of fewer frames when there are few, or
        // each in two halves when they would not fill the cores evenly, so a batch-1 call
        // spreads over the cores (a frame's Z does not depend on either); with one thread a
        // single frame is encoded on the calling thread, none takes no worker.
        let mut todo: Vec<(usize, &mut [f32])> = z
            .chunks_mut(d.hw)
            .enumerate()
            .filter(|(u, _)| slot[*u].is_none())
            .collect();
        let kept_pre = |u: usize| pre.get(u * per_pre..(u + 1) * per_pre);
        let encode = |part: &mut [(usize, &mut [f32])]| {
            let mut w = e.worker();
            w.sp.want_argmax = false;
            for (u, zu) in part.iter_mut() {
                spatial::forward(d, &enc, frame(*u), kept_pre(*u), &mut w.sp, zu);
            }
            e.give_back(w);
        };
        let threads = if seq { 1 } else { rayon::current_num_threads() };
        if threads > 1 && todo.len() < 2 * threads && !todo.len().is_multiple_of(threads) {
            let mut ws: Vec<_> = todo.iter().map(|_| e.worker()).collect();
            let mut jobs: Vec<spatial::FrameJob<'_>> = todo
                .iter_mut()
                .zip(&mut ws)
                .map(|((u, zu), w)| {
                    w.sp.want_argmax = false;
                    spatial::FrameJob {
                        frame: frame(*u),
                        kept: kept_pre(*u),
                        s: &mut w.sp,
                        z: zu,
                    }
                })
                .collect();
            spatial::forward_halves(d, &enc, &mut jobs);
            drop(jobs);
            ws.into_iter().for_each(|w| e.give_back(w));
        } else if todo.len() == 1 || seq {
            encode(&mut todo);
        } else {
            let fc = FRAME_CHUNK.min(todo.len().div_ceil(threads)).max(1);
            todo.par_chunks_mut(fc).for_each(encode);
        }
        drop(todo);
        if use_cache {
            let hit: Vec<usize> = slot.iter().flatten().copied().collect();
            let new: Vec<(&[f32], u64, &[f32])> = (0..nu)
                .filter(|&u| slot[u].is_none())
                .map(|u| (frame(u), hashes[u], &z[u * d.hw..(u + 1) * d.hw]))
                .collect();
            lock(&e.cache).refill(&hit, &new, (per_frame, d.hw));
        }
        // Every sample's frames, expanded from the distinct ones, into a buffer that is not
        // zeroed first.
        let n_out = b * d.f * d.hw;
        assert_eq!(
            frames.occ.len(),
            b * d.f,
            "one distinct frame per (sample, frame)"
        );
        let mut out: Vec<f32> = Vec::with_capacity(n_out);
        let occ = &frames.occ;
        each_chunk(
            seq,
            &mut out.spare_capacity_mut()[..n_out],
            d.hw,
            |i, dst| {
                let u = occ[i];
                let src = &z[u * d.hw..(u + 1) * d.hw];
                // SAFETY: `dst` and `src` are `d.hw` values each and cannot overlap (`dst` is
                // the new vector's spare capacity).
                unsafe {
                    std::ptr::copy_nonoverlapping(src.as_ptr(), dst.as_mut_ptr().cast(), d.hw)
                };
            },
        );
        // SAFETY: the chunks above, one per (sample, frame) (`frames.occ` has `b * f`
        // entries), wrote all `n_out` values.
        unsafe { out.set_len(n_out) };
        *lock(&self.saved) = Some(EncSaved {
            train,
            frames,
            z,
            pre: pre_buf,
            kept,
            enc,
        });
        Ok(out)
    }

    /// The parameter gradient (encoder entries; the rest zero) for the gradient `grad_z`
    /// of every sample's frames' Z.
    pub(super) fn run_backward(
        &self,
        obs: &[f32],
        grad_z: &[f32],
    ) -> candle_core::Result<Vec<f32>> {
        let e = &*self.engine;
        let d = &e.d;
        let saved = lock(&self.saved)
            .take()
            .ok_or_else(|| candle_core::Error::msg("fast net: backward without a forward pass"))?;
        let EncSaved {
            train,
            frames,
            z,
            pre: pre_buf,
            kept,
            enc,
        } = saved;
        let per_pre = d.c * d.hw;
        let pre = &pre_buf[..kept * per_pre];
        let kept_pre = |u: usize| pre.get(u * per_pre..(u + 1) * per_pre);
        let per_frame = d.ci * d.hw;
        let b = frames.occ.len() / d.f;
        if grad_z.len() != b * d.f * d.hw {
            candle_core::bail!("fast net: bad gradient size {}", grad_z.len());
        }
        // Each distinct frame's gradient of Z, summed over its occurrences.
        let nu = frames.unique.len();
        let mut dzu = e.take(nu * d.hw);
        for (i, &u) in frames.occ.iter().enumerate() {
            for (o, &g) in dzu[u * d.hw..(u + 1) * d.hw]
                .iter_mut()
                .zip(&grad_z[i * d.hw..(i + 1) * d.hw])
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
                    spatial::forward(d, &enc, frame(u), kept_pre(u), &mut w.sp, &mut zbuf);
                    spatial::backward(
                        d,
                        &enc,
                        &mut w.sp,
                        kept_pre(u),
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
        for v in [dzu, z] {
            e.give(v);
        }
        e.give_pre(pre_buf);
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

impl HeadOp {
    /// `[mean, value, W]` of every sample (`b x (a + 1 + flat_w)`) from its frames' Z
    /// (`b x f x hw`).
    pub(super) fn run_forward(
        &self,
        zs: &[f32],
        flat: &[f32],
        seq: bool,
    ) -> candle_core::Result<Vec<f32>> {
        let e = &*self.engine;
        let d = &e.d;
        let per_obs = d.f * d.hw;
        if !zs.len().is_multiple_of(per_obs) || flat.len() != e.layout.len {
            candle_core::bail!(
                "fast net: bad head input sizes {} / {}",
                zs.len(),
                flat.len()
            );
        }
        let b = zs.len() / per_obs;
        // The temporal encoder and the heads.
        // The forward pass writes every activation.
        let mut acts = TActs::with(d, b, &mut |n| e.take_dirty(n));
        let tp = e.tparams(flat, self.spectral, self.lone == LoneRun::Split);
        {
            let zref = temporal::ZSrc { z: zs };
            let per = forward_chunk(b);
            let run = |(ci, mut chunk): (usize, TActsChunk<'_>)| {
                let mut w = e.worker();
                let s0 = ci * per;
                let count = per.min(b - s0);
                temporal::forward(d, &tp, zref, s0, count, &mut chunk, &mut w.tp);
                e.give_back(w);
            };
            let chunks = split_acts(&mut acts, d, per);
            if seq {
                chunks.into_iter().enumerate().for_each(run);
            } else {
                chunks.into_par_iter().enumerate().for_each(run);
            }
        }
        let ow = d.head_width();
        let mut out = vec![0f32; b * ow];
        each_chunk(seq, &mut out, ow, |s, row| {
            row[..d.a].copy_from_slice(&acts.mean[s * d.a..(s + 1) * d.a]);
            row[d.a] = acts.value[s];
            row[d.a + 1..].copy_from_slice(&acts.w[s * d.flat_w..(s + 1) * d.flat_w]);
        });
        *lock(&self.saved) = Some(HeadSaved { b, acts });
        Ok(out)
    }

    /// The gradients of every sample's frames' Z (`b x f x hw`) and of the parameters
    /// (temporal and head entries; the rest zero) for the gradient `grad_out` of the
    /// output.
    pub(super) fn run_backward(
        &self,
        zs: &[f32],
        flat: &[f32],
        grad_out: &[f32],
    ) -> candle_core::Result<(Vec<f32>, Vec<f32>)> {
        let e = &*self.engine;
        let d = &e.d;
        let saved = lock(&self.saved)
            .take()
            .ok_or_else(|| candle_core::Error::msg("fast net: backward without a forward pass"))?;
        let HeadSaved { b, acts } = saved;
        let z = zs;
        let ow = d.head_width();
        if grad_out.len() != b * ow || z.len() != b * d.f * d.hw {
            candle_core::bail!("fast net: bad head gradient size {}", grad_out.len());
        }
        // Upstream gradients, unpacked.
        let mut gm = e.take(b * d.a);
        let mut gv = e.take(b);
        let mut gw = e.take(b * d.flat_w);
        for (s, row) in grad_out.chunks(ow).enumerate() {
            gm[s * d.a..(s + 1) * d.a].copy_from_slice(&row[..d.a]);
            gv[s] = row[d.a];
            gw[s * d.flat_w..(s + 1) * d.flat_w].copy_from_slice(&row[d.a + 1..]);
        }
        let tp = e.tparams(flat, false, false);
        let zref = temporal::ZSrc { z };
        let na = d.tc * d.n4a * d.n4a;
        let mut dz_samples = vec![0f32; b * d.f * d.hw];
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
                };
                temporal::backward(
                    d, &tp, &e.to, zref, s0, n, &aref, &up, &mut grad, dzc, &mut w.tp,
                );
                e.give_back(w);
                grad
            })
            .collect();
        debug_assert_eq!(tgrads.len(), nchunks);
        let mut grad = vec![0f32; e.layout.len];
        for t in tgrads {
            for (o, &v) in grad.iter_mut().zip(&t) {
                *o += v;
            }
            e.give(t);
        }
        for v in [gm, gv, gw] {
            e.give(v);
        }
        for v in acts.into_buffers() {
            e.give(v);
        }
        Ok((dz_samples, grad))
    }
}

fn cpu_tensor<'a>(s: &'a Storage, l: &Layout, what: &str) -> candle_core::Result<&'a [f32]> {
    match s {
        Storage::Cpu(s) => cpu_f32(s, l, what),
        _ => candle_core::bail!("fast net: CPU tensors only"),
    }
}

impl CustomOp2 for EncodeOp {
    fn name(&self) -> &'static str {
        "rl-policy-fast-encoder"
    }

    fn cpu_fwd(
        &self,
        s1: &CpuStorage,
        l1: &Layout,
        s2: &CpuStorage,
        l2: &Layout,
    ) -> candle_core::Result<(CpuStorage, Shape)> {
        let obs = cpu_f32(s1, l1, "fast net: observations")?;
        let flat = cpu_f32(s2, l2, "fast net: parameters")?;
        // On one of the pool's threads as a whole: one hand-over per call instead of one
        // per parallel loop (a loop over one item then runs inline); a lone sample on the
        // calling thread, with none.
        let d = &self.engine.d;
        let b = obs.len() / (d.f * d.ci * d.hw);
        let out = if inline(self.lone, b) {
            self.run_forward(obs, flat, true)?
        } else {
            rayon::scope(|_| self.run_forward(obs, flat, false))?
        };
        let b = out.len() / (d.f * d.hw);
        Ok((CpuStorage::F32(out), Shape::from((b, d.f, d.side, d.side))))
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
        let grad = rayon::scope(|_| {
            self.run_backward(
                cpu_tensor(&os, ol, "fast net: observations")?,
                cpu_tensor(&gs, gl, "fast net: gradient of Z")?,
            )
        })?;
        let n = grad.len();
        Ok((None, Some(Tensor::from_vec(grad, n, arg2.device())?)))
    }
}

impl CustomOp2 for HeadOp {
    fn name(&self) -> &'static str {
        "rl-policy-fast-heads"
    }

    fn cpu_fwd(
        &self,
        s1: &CpuStorage,
        l1: &Layout,
        s2: &CpuStorage,
        l2: &Layout,
    ) -> candle_core::Result<(CpuStorage, Shape)> {
        let zs = cpu_f32(s1, l1, "fast net: Z")?;
        let flat = cpu_f32(s2, l2, "fast net: parameters")?;
        let b = zs.len() / (self.engine.d.f * self.engine.d.hw);
        let out = if inline(self.lone, b) {
            self.run_forward(zs, flat, true)?
        } else {
            rayon::scope(|_| self.run_forward(zs, flat, false))?
        };
        let b = out.len() / self.engine.d.head_width();
        Ok((
            CpuStorage::F32(out),
            Shape::from((b, self.engine.d.head_width())),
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
        let (zs, zl) = arg1.storage_and_layout();
        let (ps, pl) = arg2.storage_and_layout();
        let (dz, grad) = rayon::scope(|_| {
            self.run_backward(
                cpu_tensor(&zs, zl, "fast net: Z")?,
                cpu_tensor(&ps, pl, "fast net: parameters")?,
                cpu_tensor(&gs, gl, "fast net: output gradient")?,
            )
        })?;
        let n = grad.len();
        Ok((
            Some(Tensor::from_vec(dz, arg1.shape(), arg1.device())?),
            Some(Tensor::from_vec(grad, n, arg2.device())?),
        ))
    }
}
