//! [`PpoConfig`]: Table 1's hyperparameters, and every choice the paper leaves open.

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

/// PPO with auxiliary losses. `Default` is the paper's Table 1; where the paper is silent
/// the value is CleanRL's `ppo_continuous_action.py` default, named as such.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PpoConfig {
    /// Horizon T: steps per actor per iteration (Table 1: 2048).
    pub num_steps: usize,
    /// Adam step size (Table 1: 5e-5).
    pub learning_rate: f64,
    /// Adam epsilon (CleanRL: 1e-5).
    pub adam_eps: f64,
    /// Linearly anneal the step size to 0 over `total_iterations` (CleanRL: on; off here
    /// because the paper states a constant step size).
    pub anneal_lr: bool,
    /// Epochs K over each rollout (Table 1: 2).
    pub update_epochs: usize,
    /// Minibatch size M (Table 1: 640).
    pub minibatch_size: usize,
    /// Discount gamma (Table 1: 0.99).
    pub gamma: f64,
    /// GAE lambda (Table 1: 0.98).
    pub gae_lambda: f64,
    /// Surrogate clipping epsilon (Table 1: 0.2).
    pub clip_coef: f64,
    /// Clip the value loss around the old values by `clip_coef` (CleanRL: on).
    pub clip_vloss: bool,
    /// Value-loss coefficient (CleanRL: 0.5; the paper's Eq. 20 leaves the value term
    /// implicit in L^Clip).
    pub vf_coef: f64,
    /// Entropy-bonus coefficient (the paper has none: 0).
    pub ent_coef: f64,
    /// Normalise advantages per minibatch (CleanRL: on).
    pub norm_adv: bool,
    /// Global gradient-norm clipping; `None` disables it (CleanRL: 0.5).
    pub max_grad_norm: Option<f64>,
    /// Stop the epoch loop when the approximate KL exceeds this (CleanRL: off).
    pub target_kl: Option<f64>,
    /// Auxiliary segmentation loss on/off (Fig. 5 ablation).
    pub aux_seg: bool,
    /// Auxiliary motion-in-depth loss on/off (Fig. 5 ablation).
    pub aux_dep: bool,
    /// C_Seg of Eq. 20 (Table 1: 1.0).
    pub seg_coef: f64,
    /// C_Dep of Eq. 20 (Table 1: 0.05).
    pub dep_coef: f64,
    /// Minibatches are shuffled contiguous chunks of this many steps of one actor (1:
    /// CleanRL's plain shuffle of single steps).
    pub chunk_len: usize,
    /// Batch-norm statistics during the update: `true` uses the minibatch's (PyTorch's
    /// `train()` mode, the default), `false` the running averages.
    pub bn_train_in_update: bool,
    /// Which channels of the map W the motion-in-depth label (Eq. 19) is regressed onto.
    /// The paper broadcasts the one-channel label onto every channel (`all`, the default);
    /// since W is also the actor-critic's only input, that pins all 16 channels to the
    /// label. `first` regresses channel 0 alone and leaves the others free (a deviation).
    pub dep_channels: DepChannels,
    /// Rewards are multiplied by this before GAE, so value targets (and the value loss)
    /// shrink by it (1: the paper's rewards). Advantages are normalised per minibatch, so
    /// the policy gradient does not depend on it; the value term's share of the clipped
    /// gradient does.
    pub reward_scale: f64,
    /// Every this many iterations, the first minibatch's gradient is also taken of each
    /// weighted loss term alone and their norms logged (`diag/term_grad_norms`); 0: never.
    /// Diagnostics only: the update itself is unchanged.
    pub grad_diagnostics_every: usize,
    /// Iterations between checkpoints (and the environment resets that make resumed runs
    /// exact; see the crate docs).
    pub checkpoint_every: usize,
    /// Iterations of the whole run.
    pub total_iterations: usize,
    /// Seed of the network, the sampling noise, the shuffles and the environments.
    pub seed: u64,
}

impl Default for PpoConfig {
    fn default() -> Self {
        Self {
            num_steps: 2048,
            learning_rate: 5e-5,
            adam_eps: 1e-5,
            anneal_lr: false,
            update_epochs: 2,
            minibatch_size: 640,
            gamma: 0.99,
            gae_lambda: 0.98,
            clip_coef: 0.2,
            clip_vloss: true,
            vf_coef: 0.5,
            ent_coef: 0.0,
            norm_adv: true,
            max_grad_norm: Some(0.5),
            target_kl: None,
            aux_seg: true,
            aux_dep: true,
            seg_coef: 1.0,
            dep_coef: 0.05,
            chunk_len: 1,
            bn_train_in_update: true,
            dep_channels: DepChannels::All,
            reward_scale: 1.0,
            grad_diagnostics_every: 0,
            checkpoint_every: 10,
            total_iterations: 500,
            seed: 1,
        }
    }
}

/// Where the motion-in-depth label of Eq. 19 is regressed (see [`PpoConfig::dep_channels`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DepChannels {
    /// The label broadcast onto every channel of W (the paper).
    #[default]
    All,
    /// The label on channel 0 of W alone (this project's deviation).
    First,
}

fn bad(field: &'static str, message: impl Into<String>) -> Error {
    Error::InvalidConfig {
        field,
        message: message.into(),
    }
}

impl PpoConfig {
    /// Reads a TOML file (unknown keys are errors; missing keys take the defaults).
    pub fn from_toml_str(s: &str) -> Result<Self> {
        let c: Self = toml::from_str(s).map_err(|e| Error::Config(e.to_string()))?;
        c.validate()?;
        Ok(c)
    }

    /// Checks every value.
    pub fn validate(&self) -> Result<()> {
        let pos = |field, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(bad(field, format!("must be finite and > 0, got {v}")))
            }
        };
        let unit = |field, v: f64| {
            if (0.0..=1.0).contains(&v) {
                Ok(())
            } else {
                Err(bad(field, format!("must be in [0, 1], got {v}")))
            }
        };
        let nonneg = |field, v: f64| {
            if v.is_finite() && v >= 0.0 {
                Ok(())
            } else {
                Err(bad(field, format!("must be finite and >= 0, got {v}")))
            }
        };
        pos("learning_rate", self.learning_rate)?;
        pos("adam_eps", self.adam_eps)?;
        pos("clip_coef", self.clip_coef)?;
        pos("reward_scale", self.reward_scale)?;
        unit("gamma", self.gamma)?;
        unit("gae_lambda", self.gae_lambda)?;
        nonneg("vf_coef", self.vf_coef)?;
        nonneg("ent_coef", self.ent_coef)?;
        nonneg("seg_coef", self.seg_coef)?;
        nonneg("dep_coef", self.dep_coef)?;
        if let Some(g) = self.max_grad_norm {
            pos("max_grad_norm", g)?;
        }
        if let Some(k) = self.target_kl {
            pos("target_kl", k)?;
        }
        for (field, v) in [
            ("num_steps", self.num_steps),
            ("update_epochs", self.update_epochs),
            ("minibatch_size", self.minibatch_size),
            ("chunk_len", self.chunk_len),
            ("checkpoint_every", self.checkpoint_every),
            ("total_iterations", self.total_iterations),
        ] {
            if v == 0 {
                return Err(bad(field, "must be at least 1"));
            }
        }
        if !self.num_steps.is_multiple_of(self.chunk_len) {
            return Err(bad("chunk_len", "must divide num_steps"));
        }
        if !self.minibatch_size.is_multiple_of(self.chunk_len) {
            return Err(bad("chunk_len", "must divide minibatch_size"));
        }
        Ok(())
    }
}
