//! The engine behind a [`FastNet`]: per-worker scratch, the rollout frame cache, and the
//! forward and backward sweeps over chunks of frames and samples.

use super::simd::dispatch;
use super::spectral::{self, Spectrum};
#[allow(unused_imports)]
use super::*;

/// One worker's scratch.
pub(super) struct Worker {
    pub(super) sp: SpatialScratch,
    pub(super) tp: TemporalScratch,
}

/// Z of recently encoded frames, for rollouts (evaluation mode only): the distinct frames of
/// the last call, each in a slot that it keeps while every call holds it again, so a
/// rollout step copies in only its new frames.
#[derive(Default)]
pub(super) struct FrameCache {
    /// The encoder's parameters and batch-norm statistics the entries were made with.
    pub(super) key: Vec<u32>,
    /// Slot `j`'s frame, `per_frame` values.
    pub(super) frames: Vec<f32>,
    /// Slot `j`'s Z, `hw` values.
    pub(super) z: Vec<f32>,
    /// Slot `j`'s frame hash; `None`: the slot is free.
    pub(super) hash: Vec<Option<u64>>,
    /// Occupied slots by frame hash.
    pub(super) index: HashMap<u64, Vec<usize>>,
}

impl FrameCache {
    /// Which slot holds `frame` (hash `h`), bit for bit.
    pub(super) fn find(&self, h: u64, frame: &[f32]) -> Option<usize> {
        let per = frame.len();
        self.index
            .get(&h)
            .into_iter()
            .flatten()
            .copied()
            .find(|&j| same_bits(&self.frames[j * per..(j + 1) * per], frame))
    }

    /// Leaves the cache holding exactly this call's distinct frames: the slots `hit` (by
    /// the call's frames found in them) stay as they are, every other slot is freed, and
    /// each `(frame, hash, z)` of `new` goes into a free slot. When the slots outnumber the
    /// call's frames by more than two to one, they are packed first. Frames hold `per`
    /// values, Z `hw`.
    #[allow(clippy::type_complexity)]
    pub(super) fn refill(
        &mut self,
        hit: &[usize],
        new: &[(&[f32], u64, &[f32])],
        (per, hw): (usize, usize),
    ) {
        let slots = self.hash.len();
        let mut keep = vec![false; slots];
        hit.iter().for_each(|&j| keep[j] = true);
        if slots > 2 * (hit.len() + new.len()).max(8) {
            let kept: Vec<usize> = (0..slots).filter(|&j| keep[j]).collect();
            let frames: Vec<f32> = kept
                .iter()
                .flat_map(|&j| self.frames[j * per..(j + 1) * per].iter().copied())
                .collect();
            let z: Vec<f32> = kept
                .iter()
                .flat_map(|&j| self.z[j * hw..(j + 1) * hw].iter().copied())
                .collect();
            self.hash = kept.iter().map(|&j| self.hash[j]).collect();
            (self.frames, self.z) = (frames, z);
            keep = vec![true; kept.len()];
        }
        let mut free: Vec<usize> = (0..keep.len()).rev().filter(|&j| !keep[j]).collect();
        for &j in &free {
            self.hash[j] = None;
        }
        let mut at: Vec<Option<usize>> = vec![None; keep.len()];
        for (i, &(_, h, _)) in new.iter().enumerate() {
            let j = free.pop().unwrap_or_else(|| {
                self.hash.push(None);
                at.push(None);
                self.hash.len() - 1
            });
            self.hash[j] = Some(h);
            at[j] = Some(i);
        }
        let n = self.hash.len();
        self.frames.resize(n * per, 0.0);
        self.z.resize(n * hw, 0.0);
        self.frames
            .par_chunks_mut(per.max(1))
            .zip(self.z.par_chunks_mut(hw.max(1)))
            .zip(at.par_iter())
            .for_each(|((f, z), a)| {
                if let Some(i) = *a {
                    f.copy_from_slice(new[i].0);
                    z.copy_from_slice(new[i].2);
                }
            });
        self.index.clear();
        for (j, h) in self.hash.iter().enumerate() {
            if let Some(h) = *h {
                self.index.entry(h).or_default().push(j);
            }
        }
    }
}

pub(super) struct Engine {
    pub(super) cfg: TrackerNetConfig,
    pub(super) d: Dims,
    pub(super) layout: ParamLayout,
    pub(super) to: TOffsets,
    pub(super) enc_range: std::ops::Range<usize>,
    pub(super) running: Mutex<(Vec<f32>, Vec<f32>)>,
    pub(super) workers: Mutex<Vec<Worker>>,
    /// Large buffers kept between calls: allocating (and page-faulting) ~170 MB per
    /// 640-sample update cost more than a tenth of it.
    pub(super) pool: Mutex<Vec<Vec<f32>>>,
    /// See [`Engine::take_pre`].
    pub(super) pre: Mutex<Vec<f32>>,
    pub(super) cache: Mutex<FrameCache>,
    pub(super) options: Mutex<FastOptions>,
    /// Conv4a's and Conv4b's weights as the kernels want them, with the weights they were
    /// made from: reused while those are unchanged (every call of a rollout).
    pub(super) conv4: Mutex<Option<Conv4Weights>>,
    /// Times of a lone sample's two ways of running ([`super::LoneSample::Auto`]).
    pub(super) lone: Mutex<lone::LoneTuner>,
}

/// Conv4a's weights folded over the difference stack and transposed, Conv4b's transposed,
/// and the raw weights they came from.
pub(super) struct Conv4Weights {
    raw4a: Vec<f32>,
    raw4b: Vec<f32>,
    pub(super) w4a_eff: Arc<Vec<f32>>,
    pub(super) w4a_t: Arc<Vec<f32>>,
    pub(super) w4b_t: Arc<Vec<f32>>,
    /// Conv4b's kernels in the frequency domain, made on first use.
    pub(super) w4b_hat: Option<Arc<Spectrum>>,
}

pub(super) fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    // A worker that panicked cannot leave these in a state that matters: every use
    // overwrites what it reads.
    m.lock().unwrap_or_else(|e| e.into_inner())
}

/// `rows x cols` row-major, transposed.
fn transpose(x: &[f32], rows: usize, cols: usize) -> Vec<f32> {
    let mut t = vec![0f32; rows * cols];
    for (r, row) in x.chunks_exact(cols).enumerate() {
        for (c, &v) in row.iter().enumerate() {
            t[c * rows + r] = v;
        }
    }
    t
}

dispatch! {
    /// Whether `a` and `b` hold the same bits (a cache key compare: unlike `==` on floats,
    /// NaN matches itself and -0 does not match 0), in blocks that vectorise.
    pub(super) fn same_bits => same_bits_imp(a: &[f32], b: &[f32]) -> bool
}

#[inline(always)]
fn same_bits_imp(a: &[f32], b: &[f32]) -> bool {
    const L: usize = 64;
    a.len() == b.len()
        && a.chunks(L).zip(b.chunks(L)).all(|(x, y)| {
            x.iter()
                .zip(y)
                .fold(0u32, |acc, (u, v)| acc | (u.to_bits() ^ v.to_bits()))
                == 0
        })
}

dispatch! {
    /// A 64-bit hash of `x`'s bits, the key of a frame whose every hit is then confirmed
    /// by [`same_bits`]: 32 independent 32-bit lanes (multiplies that vectorise), folded
    /// with the length and the tail.
    pub(super) fn frame_hash => frame_hash_imp(x: &[f32]) -> u64
}

#[inline(always)]
fn frame_hash_imp(x: &[f32]) -> u64 {
    const L: usize = 32;
    let mut h: [u32; L] =
        std::array::from_fn(|l| 0x9E37_79B9 ^ (l as u32).wrapping_mul(0x85EB_CA6B));
    let mut it = x.chunks_exact(L);
    for c in &mut it {
        for l in 0..L {
            h[l] = (h[l] ^ c[l].to_bits())
                .wrapping_mul(0x2C1B_3C6D)
                .rotate_left(13);
        }
    }
    let mix = |acc: u64, v: u32| {
        (acc ^ v as u64)
            .wrapping_mul(0x100_0000_01B3)
            .rotate_left(29)
    };
    let mut acc = mix(0xCBF2_9CE4_8422_2325, x.len() as u32);
    for v in h
        .into_iter()
        .chain(it.remainder().iter().map(|v| v.to_bits()))
    {
        acc = mix(acc, v);
    }
    acc ^= acc >> 33;
    acc = acc.wrapping_mul(0xFF51_AFD7_ED55_8CCD);
    acc ^ (acc >> 29)
}

impl Engine {
    pub(super) fn new(cfg: TrackerNetConfig) -> Self {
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
            pre: Mutex::new(Vec::new()),
            cache: Mutex::new(FrameCache::default()),
            options: Mutex::new(FastOptions::default()),
            conv4: Mutex::new(None),
            lone: Mutex::new(lone::LoneTuner::default()),
        }
    }

    pub(super) fn worker(&self) -> Worker {
        lock(&self.workers).pop().unwrap_or_else(|| Worker {
            sp: SpatialScratch::new(&self.d),
            tp: TemporalScratch::new(&self.d, SAMPLE_CHUNK),
        })
    }

    pub(super) fn give_back(&self, w: Worker) {
        lock(&self.workers).push(w);
    }

    /// The smallest pooled buffer of at least `len` values' capacity, or a new one.
    fn pick(&self, len: usize) -> Vec<f32> {
        let mut pool = lock(&self.pool);
        let pick = pool
            .iter()
            .enumerate()
            .filter(|(_, v)| v.capacity() >= len)
            .min_by_key(|(_, v)| v.capacity())
            .map(|(i, _)| i);
        match pick {
            Some(i) => pool.swap_remove(i),
            None => Vec::with_capacity(len),
        }
    }

    /// A zeroed buffer of `len` values, reusing a pooled one where one is large enough.
    pub(super) fn take(&self, len: usize) -> Vec<f32> {
        let mut v = self.pick(len);
        v.clear();
        v.resize(len, 0.0);
        v
    }

    /// [`Engine::take`] without the zeroing: `len` values whose contents are unspecified
    /// (an earlier call's, zeros where the buffer grew), for a caller that writes every
    /// one before it reads any.
    pub(super) fn take_dirty(&self, len: usize) -> Vec<f32> {
        let mut v = self.pick(len);
        v.truncate(len);
        v.resize(len, 0.0);
        v
    }

    /// The buffer for Conv1a's kept pre-activations, at least `len` values whose contents
    /// are unspecified (an earlier step's, zeros where it grew): its caller uses the first
    /// `len` and overwrites every one before reading it. One buffer of its own, which never
    /// shrinks, so its pages stay mapped and are zeroed only once, however the number of
    /// kept frames varies from one step to the next.
    pub(super) fn take_pre(&self, len: usize) -> Vec<f32> {
        if len == 0 {
            return Vec::new();
        }
        let mut v = std::mem::take(&mut *lock(&self.pre));
        if v.len() < len {
            v.resize(len, 0.0);
        }
        v
    }

    /// Returns the pre-activation buffer (the larger one, where two meet).
    pub(super) fn give_pre(&self, v: Vec<f32>) {
        let mut slot = lock(&self.pre);
        if v.capacity() > slot.capacity() {
            *slot = v;
        }
    }

    /// Returns a buffer to the pool.
    pub(super) fn give(&self, v: Vec<f32>) {
        let mut pool = lock(&self.pool);
        if pool.len() < 96 {
            pool.push(v);
        }
    }

    /// The temporal part's weights; `spectral` adds Conv4b's in the frequency domain;
    /// `split_lone` lets a lone sample's convolutions run in two bands on two threads.
    pub(super) fn tparams<'a>(
        &self,
        flat: &'a [f32],
        spectral: bool,
        split_lone: bool,
    ) -> TParams<'a> {
        let g = |n: &str| &flat[self.layout.r(n)];
        let (raw4a, raw4b) = (g("conv4a.weight"), g("conv4b.weight"));
        let mut conv4 = lock(&self.conv4);
        let fresh = conv4
            .as_ref()
            .is_some_and(|c| same_bits(&c.raw4a, raw4a) && same_bits(&c.raw4b, raw4b));
        if !fresh {
            let d = &self.d;
            let w4a_eff = temporal::fold_conv4a(d, raw4a);
            *conv4 = Some(Conv4Weights {
                raw4a: raw4a.to_vec(),
                raw4b: raw4b.to_vec(),
                w4a_t: Arc::new(transpose(&w4a_eff, d.tc, d.f * d.k * d.k)),
                w4a_eff: Arc::new(w4a_eff),
                w4b_t: Arc::new(transpose(raw4b, d.wc, d.tc * d.k * d.k)),
                w4b_hat: None,
            });
        }
        let c = conv4.as_mut().expect("set above");
        let spectral = spectral && spectral::available();
        // `Spectrum::new` returns at once where it cannot be made, so trying again is free.
        if spectral && c.w4b_hat.is_none() {
            c.w4b_hat = Spectrum::new(&self.d, raw4b).map(Arc::new);
        }
        let w4b_hat = if spectral { c.w4b_hat.clone() } else { None };
        TParams {
            split_lone,
            w4a_eff: c.w4a_eff.clone(),
            w4a_t: c.w4a_t.clone(),
            b4a: g("conv4a.bias"),
            w4b: raw4b,
            w4b_t: c.w4b_t.clone(),
            w4b_hat,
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
    pub(super) fn enc_params(&self, flat: &[f32]) -> EncParams {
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

#[cfg(test)]
mod tests {
    use super::same_bits;

    #[test]
    fn same_bits_compares_bit_patterns() {
        let a: Vec<f32> = (0..200).map(|i| i as f32 * 0.5).collect();
        let mut b = a.clone();
        assert!(same_bits(&a, &b));
        b[137] = f32::from_bits(b[137].to_bits() ^ 1);
        assert!(!same_bits(&a, &b));
        assert!(!same_bits(&a, &a[..199]));
        assert!(same_bits(&[f32::NAN], &[f32::NAN]));
        assert!(!same_bits(&[0.0], &[-0.0]));
    }
}
