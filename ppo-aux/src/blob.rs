//! A tiny image task and a tiny policy for it, for tests, examples and benches of the
//! trainer: a red square drifts sideways over a textured grey background and the agent
//! pushes it back to the centre of the image. Small enough that PPO learns it in seconds
//! on a CPU, with real segmentation labels (the square's mask) for the auxiliary loss.

use std::collections::BTreeMap;

use candle_core::{D, Device, Tensor, Var};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rl_policy::batch_norm::BnMode;
use rl_policy::init::orthogonal;
use rl_policy::{Actor, Conv2d, Linear, NetOutput, Policy};

use crate::vec_env::{EnvError, ObsSpec, VecEnv, VecStep};

/// Image side, pixels.
pub const SIZE: usize = 16;
/// Side of the square, pixels.
pub const BLOB: usize = 4;
/// Frames per observation.
pub const FRAMES: usize = 3;
/// Steps before truncation.
pub const HORIZON: usize = 32;

#[derive(Debug, Clone)]
struct Blob {
    x: f64,
    drift: f64,
    steps: usize,
    history: [f64; FRAMES],
}

/// `n` copies of the task, with same-step autoreset.
#[derive(Debug)]
pub struct BlobEnv {
    envs: Vec<Blob>,
    rngs: Vec<ChaCha8Rng>,
    texture: Vec<u8>,
    obs: Vec<u8>,
    final_obs: Vec<u8>,
    masks: Vec<u8>,
    mid: Vec<f32>,
    rewards: Vec<f32>,
    terminated: Vec<bool>,
    truncated: Vec<bool>,
}

impl BlobEnv {
    /// `n` environments.
    pub fn new(n: usize) -> Self {
        let mut tex_rng = ChaCha8Rng::seed_from_u64(77);
        let texture = (0..SIZE * SIZE)
            .map(|_| tex_rng.random_range(90..150))
            .collect();
        let spec = Self::spec_of();
        Self {
            envs: Vec::new(),
            rngs: Vec::new(),
            texture,
            obs: vec![0; n * spec.obs_len()],
            final_obs: vec![0; n * spec.obs_len()],
            masks: vec![0; n * spec.mask_len()],
            mid: vec![0.0; n * spec.depth_label_len()],
            rewards: vec![0.0; n],
            terminated: vec![false; n],
            truncated: vec![false; n],
        }
        .with_len(n)
    }

    fn with_len(mut self, n: usize) -> Self {
        self.rngs = (0..n)
            .map(|i| ChaCha8Rng::seed_from_u64(i as u64))
            .collect();
        self.envs = (0..n)
            .map(|_| Blob {
                x: 0.0,
                drift: 0.0,
                steps: 0,
                history: [0.0; FRAMES],
            })
            .collect();
        self
    }

    fn spec_of() -> ObsSpec {
        ObsSpec {
            frames: FRAMES,
            height: SIZE,
            width: SIZE,
            channels: 3,
            action_dim: 1,
            depth_label: (1, 1),
        }
    }

    fn start(rng: &mut ChaCha8Rng) -> Blob {
        let x = rng.random_range(-0.8..0.8);
        let drift = if rng.random::<bool>() { 0.06 } else { -0.06 };
        Blob {
            x,
            drift,
            steps: 0,
            history: [x; FRAMES],
        }
    }

    /// Column of the square's left edge for position `x` in [-1, 1].
    fn column(x: f64) -> isize {
        let centre = (x + 1.0) * 0.5 * SIZE as f64;
        (centre - BLOB as f64 / 2.0).round() as isize
    }

    fn render(&mut self, i: usize, into_final: bool) {
        let spec = Self::spec_of();
        let (ol, ml) = (spec.obs_len(), spec.mask_len());
        let b = &self.envs[i];
        let top = (SIZE - BLOB) / 2;
        for (f, &x) in b.history.iter().enumerate() {
            let left = Self::column(x);
            for y in 0..SIZE {
                for c in 0..SIZE {
                    let inside = (top..top + BLOB).contains(&y)
                        && (c as isize) >= left
                        && (c as isize) < left + BLOB as isize;
                    let p = i * ol + ((f * SIZE + y) * SIZE + c) * 3;
                    let g = self.texture[y * SIZE + c];
                    let px = if inside { [220, 30, 30] } else { [g, g, g] };
                    let dst = if into_final {
                        &mut self.final_obs
                    } else {
                        &mut self.obs
                    };
                    dst[p..p + 3].copy_from_slice(&px);
                    if !into_final {
                        self.masks[i * ml + (f * SIZE + y) * SIZE + c] = inside as u8;
                    }
                }
            }
        }
    }

    fn view(&self) -> VecStep<'_> {
        VecStep {
            obs: &self.obs,
            rewards: &self.rewards,
            terminated: &self.terminated,
            truncated: &self.truncated,
            final_obs: &self.final_obs,
            masks: &self.masks,
            log_motion_in_depth: &self.mid,
        }
    }
}

impl VecEnv for BlobEnv {
    fn num_envs(&self) -> usize {
        self.envs.len()
    }

    fn spec(&self) -> ObsSpec {
        Self::spec_of()
    }

    fn reset(&mut self, seed: u64) -> Result<VecStep<'_>, EnvError> {
        for i in 0..self.envs.len() {
            self.rngs[i] = ChaCha8Rng::seed_from_u64(seed.wrapping_add(i as u64));
            self.envs[i] = Self::start(&mut self.rngs[i]);
            self.rewards[i] = 0.0;
            self.terminated[i] = false;
            self.truncated[i] = false;
            self.render(i, false);
        }
        Ok(self.view())
    }

    fn step(&mut self, actions: &[f32]) -> Result<VecStep<'_>, EnvError> {
        if actions.len() != self.envs.len() {
            return Err(EnvError {
                env: 0,
                message: format!(
                    "{} actions for {} environments",
                    actions.len(),
                    self.envs.len()
                ),
            });
        }
        for (i, &a) in actions.iter().enumerate() {
            if !a.is_finite() {
                return Err(EnvError {
                    env: i,
                    message: format!("non-finite action {a}"),
                });
            }
            let b = &mut self.envs[i];
            b.x += 0.25 * a.clamp(-1.0, 1.0) as f64 + b.drift;
            b.steps += 1;
            b.history.rotate_left(1);
            b.history[FRAMES - 1] = b.x;
            let out = b.x.abs() > 1.0;
            self.rewards[i] = if out { 0.0 } else { (1.0 - b.x.abs()) as f32 };
            self.terminated[i] = out;
            self.truncated[i] = !out && b.steps >= HORIZON;
            if out || b.steps >= HORIZON {
                self.render(i, true);
                self.envs[i] = Self::start(&mut self.rngs[i]);
            }
            self.render(i, false);
        }
        Ok(self.view())
    }
}

/// A small convolutional actor-critic for [`BlobEnv`]: two 3x3 convolutions give a
/// segmentation map per frame (the auxiliary loss's Z), a linear layer over the frames'
/// maps gives the features, then a tanh mean and a value.
#[derive(Debug)]
pub struct BlobPolicy {
    device: Device,
    vars: Vec<(String, Var)>,
    conv1: Conv2d,
    conv2: Conv2d,
    fc: Linear,
    mean: Linear,
    value: Linear,
    log_std: Var,
}

impl BlobPolicy {
    /// A seeded policy.
    pub fn new(seed: u64, device: &Device) -> rl_policy::Result<Self> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let hidden = 32;
        let flat = FRAMES * SIZE * SIZE;
        let mut shapes: Vec<(&str, Vec<usize>, f64)> = vec![
            ("conv1.weight", vec![8, 3, 3, 3], 2f64.sqrt()),
            ("conv1.bias", vec![8], 0.0),
            ("conv2.weight", vec![1, 8, 3, 3], 1.0),
            ("conv2.bias", vec![1], 0.0),
            ("fc.weight", vec![hidden, flat], 2f64.sqrt()),
            ("fc.bias", vec![hidden], 0.0),
            ("mean.weight", vec![1, hidden], 0.01),
            ("mean.bias", vec![1], 0.0),
            ("value.weight", vec![1, hidden], 1.0),
            ("value.bias", vec![1], 0.0),
            ("log_std", vec![1], 0.0),
        ];
        shapes.sort_by(|a, b| a.0.cmp(b.0));
        let mut map = BTreeMap::new();
        let mut vars = Vec::new();
        for (name, shape, gain) in shapes {
            let len: usize = shape.iter().product();
            let data = if name.ends_with("bias") || name == "log_std" {
                vec![0f32; len]
            } else {
                orthogonal(shape[0], len / shape[0], gain, &mut rng)
            };
            let v = Var::from_tensor(&Tensor::from_vec(data, shape, device)?)?;
            map.insert(name, v.clone());
            vars.push((name.to_string(), v));
        }
        let conv = |n: &str| Conv2d {
            weight: map[format!("{n}.weight").as_str()].clone(),
            bias: map[format!("{n}.bias").as_str()].clone(),
            padding: 1,
            stride: 1,
        };
        let lin = |n: &str| Linear {
            weight: map[format!("{n}.weight").as_str()].clone(),
            bias: map[format!("{n}.bias").as_str()].clone(),
        };
        Ok(Self {
            device: device.clone(),
            conv1: conv("conv1"),
            conv2: conv("conv2"),
            fc: lin("fc"),
            mean: lin("mean"),
            value: lin("value"),
            log_std: map["log_std"].clone(),
            vars,
        })
    }
}

impl Actor for BlobPolicy {
    fn input_shape(&self) -> (usize, usize, usize, usize) {
        (FRAMES, 3, SIZE, SIZE)
    }

    fn action_dim(&self) -> usize {
        1
    }

    fn device(&self) -> &Device {
        &self.device
    }

    fn forward(&self, obs: &Tensor, _mode: BnMode) -> rl_policy::Result<NetOutput> {
        let (b, f, c, h, w) = obs.dims5()?;
        let x = obs.reshape((b * f, c, h, w))?;
        let z = self
            .conv2
            .forward(&self.conv1.forward(&x)?.relu()?)?
            .reshape((b, f, h, w))?;
        let feat = self
            .fc
            .forward(&candle_nn::ops::sigmoid(&z)?.flatten_from(1)?)?
            .relu()?;
        Ok(NetOutput {
            mean: self.mean.forward(&feat)?.tanh()?,
            value: self.value.forward(&feat)?.squeeze(D::Minus1)?,
            z: Some(z),
            w: None,
        })
    }

    fn log_std(&self) -> &Tensor {
        self.log_std.as_tensor()
    }
}

impl Policy for BlobPolicy {
    fn named_vars(&self) -> &[(String, Var)] {
        &self.vars
    }
}

/// The mean return of `episodes` episodes of [`BlobEnv`] under a policy's mean actions
/// (deterministic), from seed `seed`.
pub fn evaluate_blob(policy: &impl Policy, episodes: usize, seed: u64) -> crate::Result<f64> {
    let mut env = BlobEnv::new(episodes);
    let mut obs = env.reset(seed)?.obs.to_vec();
    let mut ret = vec![0f64; episodes];
    let mut done = vec![false; episodes];
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    while !done.iter().all(|&d| d) {
        let t = rl_policy::obs_to_tensor(&obs, episodes, policy.input_shape(), policy.device())?;
        let a = policy.act(&t, rl_policy::Sampling::Deterministic, &mut rng)?;
        let st = env.step(&a.actions)?;
        for i in 0..episodes {
            if !done[i] {
                ret[i] += st.rewards[i] as f64;
                done[i] = st.terminated[i] || st.truncated[i];
            }
        }
        obs.copy_from_slice(st.obs);
    }
    Ok(ret.iter().sum::<f64>() / episodes as f64)
}
