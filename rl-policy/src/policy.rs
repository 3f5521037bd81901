//! [`Actor`] (what acting needs) and [`Policy`] (what training adds) over an actor-critic
//! network.

use std::collections::{BTreeMap, HashMap};

use candle_core::{Device, Tensor, Var};
use rand::RngCore;
use rand_distr::{Distribution, StandardNormal};

use crate::batch_norm::BnMode;
use crate::config::TrackerNetConfig;
use crate::error::{Error, Result};
use crate::gaussian::{clip_action, entropy, log_prob};
use crate::net::{NetOutput, TrackerNet};

/// How [`Actor::act`] chooses actions.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Sampling {
    /// Sample from the Gaussian (Eq. 9): exploration during training.
    Stochastic,
    /// Take the mean: evaluation.
    Deterministic,
}

/// Actions chosen for a batch, with what the rollout buffer stores.
#[derive(Debug, Clone)]
pub struct Acted {
    /// Actions clipped to [-1, 1] (Eq. 10), for the environment, `B x A` row-major.
    pub actions: Vec<f32>,
    /// The unclipped samples (what log-probabilities are taken of), `B x A`.
    pub raw: Vec<f32>,
    /// Log-probability of each raw sample, `B`.
    pub log_prob: Vec<f32>,
    /// Value estimate of each observation, `B`.
    pub value: Vec<f32>,
    /// The forward pass (Z and W for visualisation).
    pub output: NetOutput,
}

/// Log-probability, entropy and value of given actions, with the auxiliary maps, as graph
/// tensors (differentiable), for the PPO loss.
#[derive(Debug, Clone)]
pub struct Evaluation {
    /// `(B)`.
    pub log_prob: Tensor,
    /// `(B)`.
    pub entropy: Tensor,
    /// `(B)`.
    pub value: Tensor,
    /// The forward pass (Z and W feed the auxiliary losses).
    pub output: NetOutput,
}

/// What acting needs: the shapes, the forward pass and the Gaussian's log-std; [`Actor::act`]
/// is provided, so every network samples the same way. A deployed controller needs only
/// this trait.
pub trait Actor {
    /// Observation shape `(frames, channels, height, width)`.
    fn input_shape(&self) -> (usize, usize, usize, usize);

    /// Action dimension.
    fn action_dim(&self) -> usize;

    /// The device of the weights.
    fn device(&self) -> &Device;

    /// The forward pass on `(B, frames, C, H, W)` observations in [0, 1].
    fn forward(&self, obs: &Tensor, mode: BnMode) -> Result<NetOutput>;

    /// The state-independent log standard deviation, `(action_dim)`.
    fn log_std(&self) -> &Tensor;

    /// Chooses actions for a batch (batch-norm in eval mode). Noise comes from `rng`, so a
    /// seeded generator makes rollouts reproducible.
    fn act(&self, obs: &Tensor, sampling: Sampling, rng: &mut dyn RngCore) -> Result<Acted> {
        let output = self.forward(obs, BnMode::Eval)?;
        let mean: Vec<f32> = output.mean.flatten_all()?.to_vec1()?;
        let log_std: Vec<f32> = self.log_std().to_vec1()?;
        let a = log_std.len();
        let raw: Vec<f32> = match sampling {
            Sampling::Deterministic => mean.clone(),
            Sampling::Stochastic => mean
                .iter()
                .enumerate()
                .map(|(i, m)| {
                    let e: f64 = StandardNormal.sample(rng);
                    // Eq. 9: mu_a + N(0, Sigma).
                    m + (log_std[i % a] as f64).exp() as f32 * e as f32
                })
                .collect(),
        };
        let b = mean.len() / a;
        let raw_t = Tensor::from_slice(&raw, (b, a), self.device())?;
        let lp = log_prob(&output.mean, self.log_std(), &raw_t)?.to_vec1()?;
        let value = output.value.to_vec1()?;
        if value.iter().any(|v: &f32| !v.is_finite()) {
            return Err(Error::NonFinite("value output"));
        }
        Ok(Acted {
            actions: raw.iter().map(|&x| clip_action(x)).collect(),
            raw,
            log_prob: lp,
            value,
            output,
        })
    }
}

/// What training needs beyond acting: the variables for an optimiser, the differentiable
/// evaluation of stored actions, and the checkpoint state with its typed architecture.
pub trait Policy: Actor {
    /// Trainable variables, by stable name, in a fixed order.
    fn named_vars(&self) -> &[(String, Var)];

    /// Log-probability and entropy of the raw actions `(B, A)` and the value, through the
    /// graph (what the clipped surrogate and the value loss differentiate).
    fn evaluate(&self, obs: &Tensor, raw_actions: &Tensor, mode: BnMode) -> Result<Evaluation> {
        let output = self.forward(obs, mode)?;
        let b = output.mean.dims()[0];
        Ok(Evaluation {
            log_prob: log_prob(&output.mean, self.log_std(), raw_actions)?,
            entropy: entropy(self.log_std(), b)?,
            value: output.value.clone(),
            output,
        })
    }

    /// Everything a checkpoint must hold: the variables by name, plus any buffers (such as
    /// batch-norm running statistics). The default is the variables alone.
    fn state_tensors(&self) -> BTreeMap<String, Tensor> {
        self.named_vars()
            .iter()
            .map(|(k, v)| (k.clone(), v.as_tensor().clone()))
            .collect()
    }

    /// Restores what [`Policy::state_tensors`] gave: every name must be present with the
    /// same shape (a typed error otherwise); extra names are ignored.
    fn load_state(&mut self, tensors: &HashMap<String, Tensor>) -> Result<()> {
        load_vars(self.named_vars(), tensors)
    }

    /// The architecture written into checkpoint sidecars (`None`: not a [`TrackerNet`],
    /// such as a test policy; the sidecar then says `null`).
    fn architecture(&self) -> Option<TrackerNetConfig> {
        None
    }

    /// The variables alone, for an optimiser.
    fn vars(&self) -> Vec<Var> {
        self.named_vars().iter().map(|(_, v)| v.clone()).collect()
    }

    /// Number of trainable values.
    fn parameter_count(&self) -> usize {
        self.named_vars().iter().map(|(_, v)| v.elem_count()).sum()
    }
}

impl Actor for TrackerNet {
    fn input_shape(&self) -> (usize, usize, usize, usize) {
        let c = self.config();
        (c.frames, c.channels, c.image_size, c.image_size)
    }

    fn action_dim(&self) -> usize {
        self.config().action_dim
    }

    fn device(&self) -> &Device {
        TrackerNet::device(self)
    }

    fn forward(&self, obs: &Tensor, mode: BnMode) -> Result<NetOutput> {
        TrackerNet::forward(self, obs, mode)
    }

    fn log_std(&self) -> &Tensor {
        TrackerNet::log_std(self)
    }
}

impl Policy for TrackerNet {
    fn named_vars(&self) -> &[(String, Var)] {
        TrackerNet::named_vars(self)
    }

    fn state_tensors(&self) -> BTreeMap<String, Tensor> {
        TrackerNet::state_tensors(self)
    }

    fn architecture(&self) -> Option<TrackerNetConfig> {
        Some(*self.config())
    }

    fn load_state(&mut self, tensors: &HashMap<String, Tensor>) -> Result<()> {
        load_vars(self.named_vars(), tensors)?;
        let c = self.config().encoder_channels;
        let get = |n: &str| -> Result<Tensor> {
            match tensors.get(n) {
                Some(t) if t.dims() == [c] => Ok(t.to_device(self.device())?),
                _ => Err(Error::Shape {
                    what: "batch-norm buffer",
                    expected: format!("{n} [{c}]"),
                    got: "missing or misshapen".into(),
                }),
            }
        };
        let (m, v) = (
            get(crate::checkpoint::RUNNING_MEAN)?,
            get(crate::checkpoint::RUNNING_VAR)?,
        );
        self.batch_norm().set_running_stats(m, v);
        Ok(())
    }
}

/// Sets each variable from the tensor of the same name (all must be there, same shapes).
pub fn load_vars(vars: &[(String, Var)], tensors: &HashMap<String, Tensor>) -> Result<()> {
    for (name, var) in vars {
        let t = tensors.get(name).ok_or_else(|| Error::Shape {
            what: "state",
            expected: format!("a tensor named {name}"),
            got: "none".into(),
        })?;
        if t.dims() != var.dims() {
            return Err(Error::Shape {
                what: "state tensor",
                expected: format!("{name} {:?}", var.dims()),
                got: format!("{:?}", t.dims()),
            });
        }
        var.set(&t.to_device(var.device())?)?;
    }
    Ok(())
}
