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
//! - in evaluation mode, Conv4b (the largest product: 4.72 M multiply-adds per sample)
//!   runs in the frequency domain, 1.27 M (module `spectral`, AVX2 + FMA);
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
mod engine;
mod frames;
mod lone;
pub use lone::LoneSample;
mod op;
mod spatial;
mod spectral;
mod temporal;

use std::collections::{BTreeMap, HashMap};
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::Instant;

use candle_core::{CpuStorage, CustomOp2, DType, Device, Layout, Shape, Storage, Tensor, Var};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::batch_norm::BnMode;
use crate::checkpoint::{RUNNING_MEAN, RUNNING_VAR};
use crate::config::{TEMPORAL_KERNEL, TEMPORAL_STRIDE, TrackerNetConfig};
use crate::error::{Error, Result};
use crate::net::{NetOutput, TrackerNet};
use crate::policy::{Actor, Policy};
use engine::{Engine, FrameCache, frame_hash, lock, same_bits};
use frames::{Frames, dedupe};
pub use layout::{ParamLayout, ParamSlot};
use lone::LoneRun;
pub(crate) use op::cpu_f32;
use op::{EncodeOp, HeadOp};
pub(crate) use spatial::fast_exp;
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
    /// Frames per observation (Table A1: 3).
    f: usize,
    /// Colour channels per frame (3).
    ci: usize,
    /// Image side, pixels (64).
    side: usize,
    /// Pixels per frame, `side * side`.
    hw: usize,
    /// Channel stride of the encoder's maps `h`: `hw` plus one cache line, so a pixel's
    /// channels (read together by `U = G h` and the channel max) do not all fall into one
    /// set of the L1 cache, as they do at a stride of 16 KB (64 x 64 frames).
    lh: usize,
    /// Spatial encoder channels, Conv1a's outputs (32).
    c: usize,
    /// Hidden width of the channel attention's MLP.
    ah: usize,
    /// Conv1a's taps per output channel plus its bias: `ci * 9 + 1`.
    k1: usize,
    /// Channels of the difference stack fed to Conv4a (Concat of Table A1).
    cc: usize,
    /// Conv4a's output channels (temporal encoder).
    tc: usize,
    /// Channels of the map W (Conv4b's outputs).
    wc: usize,
    /// Temporal kernel side (Conv4a and Conv4b: 8).
    k: usize,
    /// Conv4a's stride.
    stride: usize,
    /// Conv4a's output side.
    n4a: usize,
    /// W's side, Conv4b's output side (12).
    nw: usize,
    /// Values of W per sample, `wc * nw * nw`.
    flat_w: usize,
    /// Fc1's output width, the shared feature.
    fd: usize,
    /// The actor's first hidden width (FC2a).
    h0: usize,
    /// The actor's second hidden width (FC2b).
    h1: usize,
    /// The critic's hidden width (FC3a).
    ch: usize,
    /// Action dimension (2: forward speed, yaw rate).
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
            lh: cfg.image_size * cfg.image_size + 16,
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

    /// Values per sample in the heads' packed output: mean, value, W.
    fn head_width(&self) -> usize {
        self.a + 1 + self.flat_w
    }
}

/// Switches for the engine's two kinds of frame sharing (both on by default; turning them
/// off gives the cost of encoding every frame of every observation, the work the reference
/// and PyTorch do) and the memory it may keep between passes of a training step.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FastOptions {
    /// Encode each distinct frame of a batch once, weighted by its occurrences: consecutive
    /// steps share frames, and so do samples anywhere in a shuffled minibatch whose stacks
    /// overlap (found by content: a hash, every hit confirmed bit for bit).
    pub share_frames: bool,
    /// In evaluation mode, keep the previous call's frames and their Z, so a rollout step
    /// encodes only its new frame.
    pub cache_frames: bool,
    /// In training mode, keep up to this many MiB of Conv1a's pre-activations from the
    /// batch-statistics pass (16 KiB per encoder channel and frame at 64 x 64: 512 KiB at
    /// Table A1's 32 channels), so the forward pass and the backward's recomputation skip
    /// Conv1a for those frames; frames beyond it recompute it. 0 recomputes always. The
    /// results are the same either way.
    pub keep_preactivations_mb: usize,
    /// In evaluation mode, run Conv4b in the frequency domain (module `spectral`): 1.27 M
    /// multiply-adds per sample instead of 4.72 M at Table A1's sizes, equal to the direct
    /// convolution up to rounding (within 1e-5 of its scale). Off, evaluation runs the
    /// direct convolution of training mode.
    pub spectral_conv4b: bool,
    /// In evaluation mode, how a lone sample (batch-1 inference) uses rayon's threads:
    /// split over them, on the calling thread, or whichever of the two is faster on this
    /// machine now (timed; the default). The outputs are the same bit for bit either way.
    pub lone_sample: LoneSample,
}

impl Default for FastOptions {
    fn default() -> Self {
        Self {
            share_frames: true,
            cache_frames: true,
            keep_preactivations_mb: 768,
            spectral_conv4b: true,
            lone_sample: LoneSample::Auto,
        }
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
        let mut net = Self {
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

    /// [`FastNet::load`] from a checkpoint held in memory ([`TrackerNet::load_from_bytes`]).
    pub fn load_from_bytes(
        weights: &[u8],
        sidecar: &[u8],
        origin: &std::path::Path,
    ) -> Result<(Self, crate::Sidecar)> {
        let (net, sidecar, _) =
            TrackerNet::load_from_bytes(weights, sidecar, origin, &Device::Cpu)?;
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

    /// Replaces the batch-norm running mean and variance (one value per encoder channel;
    /// finite, variances not negative).
    pub fn set_running_stats(&self, mean: &[f32], var: &[f32]) -> Result<()> {
        let c = self.engine.cfg.encoder_channels;
        if mean.len() != c || var.len() != c {
            return Err(Error::Shape {
                what: "batch-norm statistics",
                expected: format!("{c} means and {c} variances"),
                got: format!("{} and {}", mean.len(), var.len()),
            });
        }
        if mean.iter().chain(var).any(|v| !v.is_finite()) || var.iter().any(|&v| v < 0.0) {
            return Err(Error::NonFinite("batch-norm statistics"));
        }
        *lock(&self.engine.running) = (mean.to_vec(), var.to_vec());
        *lock(&self.engine.cache) = FrameCache::default();
        Ok(())
    }

    /// The batch-norm statistics of a population of observations: the plain mean over
    /// `batches` (each `(B, F, C, H, W)`) of each batch's statistics (PyTorch's
    /// `momentum=None`), where training keeps an exponential average with momentum 0.1 over
    /// its last minibatches. The network's own running statistics are left as they were.
    pub fn estimate_running_stats(&self, batches: &[Tensor]) -> Result<(Vec<f32>, Vec<f32>)> {
        if batches.is_empty() {
            return Err(Error::Shape {
                what: "observation batches",
                expected: "at least one".into(),
                got: "none".into(),
            });
        }
        let kept = self.running_stats();
        let c = kept.0.len();
        let (mut mean, mut var) = (vec![0f64; c], vec![0f64; c]);
        let zeros = vec![0f32; c];
        let result: Result<()> = batches.iter().try_for_each(|obs| {
            // From zero, one training-mode pass leaves momentum x the batch's statistics.
            self.set_running_stats(&zeros, &zeros)?;
            self.forward(obs, BnMode::Train)?;
            let (m, v) = self.running_stats();
            for i in 0..c {
                mean[i] += f64::from(m[i]) / BN_MOMENTUM;
                var[i] += f64::from(v[i]) / BN_MOMENTUM;
            }
            Ok(())
        });
        self.set_running_stats(&kept.0, &kept.1)?;
        result?;
        let n = batches.len() as f64;
        Ok((
            mean.iter().map(|m| (m / n) as f32).collect(),
            var.iter().map(|v| (v / n) as f32).collect(),
        ))
    }
}

impl Actor for FastNet {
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
        let options = *lock(&self.engine.options);
        let eval = mode == BnMode::Eval;
        // A lone sample in evaluation mode runs split or inline (module `lone`); training
        // mode splits it as the forward pass always did.
        let tune = eval && b == 1 && options.lone_sample == LoneSample::Auto;
        let lone = match options.lone_sample {
            LoneSample::Inline if eval => LoneRun::Inline,
            LoneSample::Auto if tune => lock(&self.engine.lone).pick(),
            _ => LoneRun::Split,
        };
        let start = tune.then(Instant::now);
        let z = obs.apply_op2(
            self.flat.as_tensor(),
            EncodeOp {
                engine: self.engine.clone(),
                mode,
                lone,
                saved: Mutex::new(None),
            },
        )?;
        let out = z.apply_op2(
            self.flat.as_tensor(),
            HeadOp {
                engine: self.engine.clone(),
                spectral: eval && options.spectral_conv4b,
                lone,
                saved: Mutex::new(None),
            },
        )?;
        if let Some(start) = start {
            lock(&self.engine.lone).record(lone, start.elapsed().as_secs_f64());
        }
        let mut o = 0;
        let mut take = |n: usize| -> Result<Tensor> {
            let t = out.narrow(1, o, n)?;
            o += n;
            Ok(t)
        };
        let mean = take(d.a)?;
        let value = take(1)?.reshape(b)?;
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
}

impl Policy for FastNet {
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

    fn load_state(&mut self, tensors: &HashMap<String, Tensor>) -> Result<()> {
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

    fn architecture(&self) -> Option<TrackerNetConfig> {
        Some(*self.config())
    }
}

fn shape_err(d: &Dims, obs: &Tensor) -> Error {
    Error::Shape {
        what: "observation batch",
        expected: format!("(B, {}, {}, {}, {})", d.f, d.ci, d.side, d.side),
        got: format!("{:?}", obs.dims()),
    }
}
