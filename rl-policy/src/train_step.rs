//! A stand-in training step (the loss `scripts/torch_bench.py` times in PyTorch), for
//! benchmarks that compare like with like against PyTorch, and a peak-memory reading.

use candle_core::{DType, Device, Tensor};
use candle_nn::{AdamW, Optimizer, ParamsAdamW};
use rand::{Rng, SeedableRng};

use crate::batch_norm::BnMode;
use crate::config::TrackerNetConfig;
use crate::error::{Error, Result};
use crate::net::TrackerNet;
use crate::policy::Policy;

/// Random inputs and targets of the stand-in loss for a minibatch of `b`.
#[derive(Debug)]
pub struct BenchBatch {
    /// Observations `(b, 3, 3, 64, 64)` in [0, 1].
    pub obs: Tensor,
    /// Action targets in [-1, 1], `(b, A)`.
    pub actions: Tensor,
    /// Value targets, `(b)`.
    pub values: Tensor,
    /// Mask targets, `(b, 3, 64, 64)`, about 10% ones.
    pub masks: Tensor,
    /// W targets in [-1, 1], `(b, 16, 12, 12)`.
    pub w: Tensor,
}

impl BenchBatch {
    /// Seeded random batch for `net`'s shapes: every frame of every observation drawn
    /// independently (no two observations share a frame).
    pub fn random(net: &TrackerNet, b: usize, seed: u64, device: &Device) -> Result<Self> {
        Self::chunked(net.config(), b, 1, seed, device)
    }

    /// Seeded random batch whose observations come in runs of `chunk_len` consecutive
    /// steps of one frame stream, as `ppo-aux` minibatches with `chunk_len` do: within a
    /// run, step `t + 1` shares all but one of its frames with step `t`. `chunk_len = 1` is
    /// [`BenchBatch::random`].
    pub fn chunked(
        c: &TrackerNetConfig,
        b: usize,
        chunk_len: usize,
        seed: u64,
        device: &Device,
    ) -> Result<Self> {
        let s = c.image_size;
        let ws = c.w_size();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let mut u = |n: usize, lo: f32, hi: f32| -> Vec<f32> {
            (0..n).map(|_| rng.random_range(lo..hi)).collect()
        };
        let per = c.channels * s * s;
        let f = c.frames;
        let chunk_len = chunk_len.max(1);
        let mut obs = Vec::with_capacity(b * f * per);
        let mut start = 0;
        while start < b {
            let n = chunk_len.min(b - start);
            let stream = u((n + f - 1) * per, 0.0, 1.0);
            for t in 0..n {
                obs.extend_from_slice(&stream[t * per..(t + f) * per]);
            }
            start += n;
        }
        let actions = u(b * c.action_dim, -1.0, 1.0);
        let values = u(b, -1.0, 1.0);
        let masks: Vec<f32> = u(b * c.frames * s * s, 0.0, 1.0)
            .into_iter()
            .map(|x| if x > 0.9 { 1.0 } else { 0.0 })
            .collect();
        let w = u(b * c.w_channels * ws * ws, -1.0, 1.0);
        Ok(Self {
            obs: Tensor::from_vec(obs, (b, c.frames, c.channels, s, s), device)?,
            actions: Tensor::from_vec(actions, (b, c.action_dim), device)?,
            values: Tensor::from_vec(values, b, device)?,
            masks: Tensor::from_vec(masks, (b, c.frames, s, s), device)?,
            w: Tensor::from_vec(w, (b, c.w_channels, ws, ws), device)?,
        })
    }
}

/// Adam (no weight decay) over the network's variables.
pub fn adam(net: &impl Policy, lr: f64) -> Result<AdamW> {
    Ok(AdamW::new(
        net.vars(),
        ParamsAdamW {
            lr,
            weight_decay: 0.0,
            ..ParamsAdamW::default()
        },
    )?)
}

/// One forward + backward + Adam step on the stand-in loss (MSE on actions and value,
/// binary cross-entropy with logits on Z, MSE on W); returns the loss.
pub fn bench_step(net: &impl Policy, opt: &mut AdamW, batch: &BenchBatch) -> Result<f32> {
    let out = net.forward(&batch.obs, BnMode::Train)?;
    let mse = |a: &Tensor, b: &Tensor| -> Result<Tensor> { Ok(a.sub(b)?.sqr()?.mean_all()?) };
    let missing = |what: &'static str| Error::Shape {
        what,
        expected: "an output map".into(),
        got: "none".into(),
    };
    let z = out.z.as_ref().ok_or_else(|| missing("Z"))?;
    let w = out.w.as_ref().ok_or_else(|| missing("W"))?;
    let loss = (mse(&out.mean, &batch.actions)?
        + mse(&out.value, &batch.values)?
        + crate::loss::bce_with_logits_mean(z, &batch.masks)?
        + mse(w, &batch.w)?)?;
    let grads = loss.backward()?;
    opt.step(&grads)?;
    Ok(loss.to_dtype(DType::F32)?.to_scalar()?)
}

/// Peak resident memory of this process so far (`VmHWM`), MB; `None` where `/proc` is
/// not there.
pub fn peak_rss_mb() -> Option<f64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb / 1024.0)
}
