//! [`TrackerNet`]: the attention controller of Table A1, written with candle's own ops
//! (the readable reference every faster path is checked against).

use std::collections::BTreeMap;
use std::sync::Mutex;

use candle_core::{D, DType, Device, Tensor, Var};
use candle_nn::ops::sigmoid;
use rand::SeedableRng;

use crate::batch_norm::{BatchNorm2d, BnMode};
use crate::config::{TEMPORAL_STRIDE, TrackerNetConfig};
use crate::error::{Error, Result};
use crate::init::orthogonal;
use crate::layers::{Conv2d, Linear};

/// What one forward pass gives, for a batch of `B` observations.
#[derive(Debug, Clone)]
pub struct NetOutput {
    /// Mean of the Gaussian head `mu_a` (Eq. 9), `(B, action_dim)`, in (-1, 1) by tanh.
    pub mean: Tensor,
    /// State value, `(B)`.
    pub value: Tensor,
    /// Segmentation logits Z of each frame (Conv3b's output; `sigmoid(Z)` is Eq. 13),
    /// `(B, frames, H, W)`, frames in observation order (oldest first).
    pub z: Option<Tensor>,
    /// The map W of the temporal encoder (Conv4b + Tanh), `(B, w_channels, 12, 12)`: the
    /// prediction of the log motion-in-depth (Eq. 19).
    pub w: Option<Tensor>,
}

/// The hierarchical controller's network (or, with `action_dim = 4`, the end-to-end
/// ablation's). See the crate documentation for the layer-by-layer description.
#[derive(Debug)]
pub struct TrackerNet {
    config: TrackerNetConfig,
    device: Device,
    vars: Vec<(String, Var)>,
    conv1a: Conv2d,
    bn: BatchNorm2d,
    ca_fc1: Linear,
    ca_fc2: Linear,
    sa_conv: Conv2d,
    conv3b: Conv2d,
    conv4a: Conv2d,
    conv4b: Conv2d,
    fc1: Linear,
    actor: [Linear; 3],
    critic: [Linear; 2],
    log_std: Var,
}

/// How a parameter is initialised.
enum Init {
    /// Orthogonal with this gain (CleanRL's `layer_init`).
    Orthogonal(f64),
    /// A constant.
    Constant(f32),
}

fn init_for(name: &str, cfg: &TrackerNetConfig) -> Init {
    let relu = std::f64::consts::SQRT_2;
    if name == "log_std" {
        return Init::Constant(cfg.init_log_std as f32);
    }
    if name == "enc.bn.weight" {
        return Init::Constant(1.0);
    }
    if name.ends_with(".bias") {
        return Init::Constant(0.0);
    }
    match name {
        // Layers followed by a ReLU: gain sqrt(2).
        "enc.conv1a.weight" | "enc.ca.fc1.weight" | "conv4a.weight" | "fc1.weight"
        | "actor.0.weight" | "actor.2.weight" | "critic.0.weight" => Init::Orthogonal(relu),
        // The policy mean starts near zero (CleanRL: 0.01), the value head at gain 1.
        "actor.4.weight" => Init::Orthogonal(0.01),
        // Layers followed by a sigmoid or tanh, and the value output: gain 1.
        _ => Init::Orthogonal(1.0),
    }
}

impl TrackerNet {
    /// A freshly initialised network: every value drawn from a ChaCha8 stream seeded with
    /// `seed`, parameters visited in sorted name order, so the same seed gives the same
    /// weights bit for bit on every machine.
    pub fn new(config: TrackerNetConfig, seed: u64, device: &Device) -> Result<Self> {
        config.validate()?;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let mut values = BTreeMap::new();
        for (name, shape) in config.parameter_shapes() {
            let len: usize = shape.iter().product();
            let data = match init_for(&name, &config) {
                Init::Constant(c) => vec![c; len],
                Init::Orthogonal(gain) => {
                    let rows = shape[0];
                    orthogonal(rows, len / rows, gain, &mut rng)
                }
            };
            values.insert(name, Tensor::from_vec(data, shape, device)?);
        }
        Self::from_tensors(config, values, None, device)
    }

    /// A network with the given weights (all of [`TrackerNetConfig::parameter_shapes`]) and
    /// optional batch-norm running statistics (default mean 0, variance 1).
    pub fn from_tensors(
        config: TrackerNetConfig,
        mut values: BTreeMap<String, Tensor>,
        running: Option<(Tensor, Tensor)>,
        device: &Device,
    ) -> Result<Self> {
        config.validate()?;
        let mut vars = Vec::new();
        let mut by_name = BTreeMap::new();
        for (name, shape) in config.parameter_shapes() {
            let t = values.remove(&name).ok_or_else(|| Error::Shape {
                what: "parameters",
                expected: format!("a tensor named {name}"),
                got: "none".into(),
            })?;
            if t.dims() != shape.as_slice() {
                return Err(Error::Shape {
                    what: "parameter",
                    expected: format!("{name} {shape:?}"),
                    got: format!("{:?}", t.dims()),
                });
            }
            let v = Var::from_tensor(&t.to_dtype(DType::F32)?.to_device(device)?)?;
            by_name.insert(name.clone(), v.clone());
            vars.push((name, v));
        }
        let get = |n: &str| by_name[n].clone();
        let conv = |n: &str, padding, stride| Conv2d {
            weight: get(&format!("{n}.weight")),
            bias: get(&format!("{n}.bias")),
            padding,
            stride,
        };
        let lin = |n: &str| Linear {
            weight: get(&format!("{n}.weight")),
            bias: get(&format!("{n}.bias")),
        };
        let c = config.encoder_channels;
        let running = match running {
            Some((m, v)) => (m.to_device(device)?, v.to_device(device)?),
            None => (
                Tensor::zeros(c, DType::F32, device)?,
                Tensor::ones(c, DType::F32, device)?,
            ),
        };
        Ok(Self {
            config,
            device: device.clone(),
            conv1a: conv("enc.conv1a", 1, 1),
            bn: BatchNorm2d {
                weight: get("enc.bn.weight"),
                bias: get("enc.bn.bias"),
                running: Mutex::new(running),
                eps: 1e-5,
                momentum: 0.1,
            },
            ca_fc1: lin("enc.ca.fc1"),
            ca_fc2: lin("enc.ca.fc2"),
            sa_conv: conv("enc.sa.conv", 1, 1),
            conv3b: conv("enc.conv3b", 1, 1),
            conv4a: conv("conv4a", 0, TEMPORAL_STRIDE),
            conv4b: conv("conv4b", 0, 1),
            fc1: lin("fc1"),
            actor: [lin("actor.0"), lin("actor.2"), lin("actor.4")],
            critic: [lin("critic.0"), lin("critic.2")],
            log_std: get("log_std"),
            vars,
        })
    }

    /// The architecture.
    pub fn config(&self) -> &TrackerNetConfig {
        &self.config
    }

    /// The device the weights live on.
    pub fn device(&self) -> &Device {
        &self.device
    }

    /// Trainable variables with their stable names, in sorted name order.
    pub fn named_vars(&self) -> &[(String, Var)] {
        &self.vars
    }

    /// The batch normalisation of the spatial encoder (for its running statistics).
    pub fn batch_norm(&self) -> &BatchNorm2d {
        &self.bn
    }

    /// The learnable, state-independent log standard deviation of Eq. 9, `(action_dim)`.
    pub fn log_std(&self) -> &Tensor {
        self.log_std.as_tensor()
    }

    /// The spatial features encoder on single frames: `(N, C, H, W)` in [0, 1] to the
    /// segmentation logits Z, `(N, 1, H, W)`.
    pub fn encode(&self, frames: &Tensor, mode: BnMode) -> Result<Tensor> {
        // Conv1a + ReLU + BN.
        let h = self
            .bn
            .forward(&self.conv1a.forward(frames)?.relu()?, mode)?;
        let (n, c, _, _) = h.dims4()?;
        // Channel attention: average- and max-pooled descriptors through the shared MLP
        // Conv2a + ReLU, Conv2b; summed; sigmoid; scales the channels (Plus1).
        let avg = h
            .mean_keepdim(D::Minus1)?
            .mean_keepdim(D::Minus2)?
            .reshape((n, c))?;
        let max = h
            .max_keepdim(D::Minus1)?
            .max_keepdim(D::Minus2)?
            .reshape((n, c))?;
        let mlp = |x: &Tensor| -> Result<Tensor> {
            self.ca_fc2
                .forward_1x1(&self.ca_fc1.forward_1x1(x)?.relu()?)
        };
        let att = sigmoid(&(mlp(&avg)? + mlp(&max)?)?)?.reshape((n, c, 1, 1))?;
        let h1 = h.broadcast_mul(&att)?;
        // Spatial attention: channel mean and max, Conv3a (3x3), sigmoid (Plus2).
        let desc = Tensor::cat(&[h1.mean_keepdim(1)?, h1.max_keepdim(1)?], 1)?;
        let h2 = h1.broadcast_mul(&sigmoid(&self.sa_conv.forward(&desc)?)?)?;
        // Conv3b: the one-channel map Z.
        self.conv3b.forward(&h2)
    }

    /// The full network on a batch of observations `(B, frames, C, H, W)` in [0, 1],
    /// frames oldest first.
    pub fn forward(&self, obs: &Tensor, mode: BnMode) -> Result<NetOutput> {
        let cfg = &self.config;
        let (b, f, c, h, w) = obs.dims5()?;
        if (f, c, h, w) != (cfg.frames, cfg.channels, cfg.image_size, cfg.image_size) {
            return Err(Error::Shape {
                what: "observation batch",
                expected: format!(
                    "(B, {}, {}, {}, {})",
                    cfg.frames, cfg.channels, cfg.image_size, cfg.image_size
                ),
                got: format!("{:?}", obs.dims()),
            });
        }
        // The shared encoder, once per frame.
        let z = self
            .encode(&obs.reshape((b * f, c, h, w))?, mode)?
            .reshape((b, f, h, w))?;
        // Concat {Plus2a, Sub1, Plus2b, Sub2, Plus2c}: newest frame first, each followed by
        // its difference with the frame before.
        let mut parts = Vec::with_capacity(2 * f - 1);
        for i in (0..f).rev() {
            let zi = z.narrow(1, i, 1)?;
            if i > 0 {
                let diff = (&zi - z.narrow(1, i - 1, 1)?)?;
                parts.push(zi);
                parts.push(diff);
            } else {
                parts.push(zi);
            }
        }
        let t = Tensor::cat(&parts, 1)?;
        // Conv4a + ReLU, Conv4b + Tanh: W.
        let wmap = self
            .conv4b
            .forward(&self.conv4a.forward(&t)?.relu()?)?
            .tanh()?;
        // Flatten + Fc1 + ReLU.
        let feat = self.fc1.forward(&wmap.flatten_from(1)?)?.relu()?;
        // Decision-making layer FC2a-c: the Gaussian mean.
        let a = self.actor[0].forward(&feat)?.relu()?;
        let a = self.actor[1].forward(&a)?.relu()?;
        let mean = self.actor[2].forward(&a)?.tanh()?;
        // Value-fitting layer FC3a-b.
        let v = self.critic[0].forward(&feat)?.relu()?;
        let value = self.critic[1].forward(&v)?.reshape(b)?;
        Ok(NetOutput {
            mean,
            value,
            z: Some(z),
            w: Some(wmap),
        })
    }
}
