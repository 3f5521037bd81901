//! [`VecEnv`]: a batch of environments stepped together, Gymnasium-style, with same-step
//! autoreset, final observations and the auxiliary labels of the paper's losses.
//!
//! Buffers are owned by the environment and borrowed by the caller ([`VecStep`]), so a
//! trainer copies each observation once, into its rollout buffer. Observations are `u8`
//! images, `frames x height x width x channels` per environment, environments contiguous.

/// The error an environment reports (a bad action, a failed render, a bad scenario).
#[derive(Debug, thiserror::Error)]
#[error("environment {env}: {message}")]
pub struct EnvError {
    /// Which environment of the batch (0 for batch-level problems).
    pub env: usize,
    /// What went wrong.
    pub message: String,
}

/// Shapes of one environment's observation and labels.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ObsSpec {
    /// Stacked frames per observation (the paper: 3, `[O_{t-2}, O_{t-1}, O_t]`).
    pub frames: usize,
    /// Image height, pixels.
    pub height: usize,
    /// Image width, pixels.
    pub width: usize,
    /// Channels per pixel (3 for RGB).
    pub channels: usize,
    /// Action dimension.
    pub action_dim: usize,
    /// Height and width of the motion-in-depth label map (the network's W map: 12 x 12).
    pub depth_label: (usize, usize),
}

impl ObsSpec {
    /// Bytes of one observation.
    pub fn obs_len(&self) -> usize {
        self.frames * self.height * self.width * self.channels
    }

    /// Bytes of one observation's target masks (one per stacked frame).
    pub fn mask_len(&self) -> usize {
        self.frames * self.height * self.width
    }

    /// Values of one motion-in-depth label map.
    pub fn depth_label_len(&self) -> usize {
        self.depth_label.0 * self.depth_label.1
    }
}

/// What one batched step (or reset) returns, borrowed from the environment's buffers.
/// Every slice holds the environments back to back.
#[derive(Debug, Clone, Copy)]
pub struct VecStep<'a> {
    /// The next observations (after an automatic reset, the new episode's first one).
    pub obs: &'a [u8],
    /// Rewards of the step (0 after a reset).
    pub rewards: &'a [f32],
    /// The episode ended in a terminal state (no bootstrapping).
    pub terminated: &'a [bool],
    /// The episode was cut by a time limit (bootstrap from the final observation).
    pub truncated: &'a [bool],
    /// For environments that ended this step, their last observation (valid where
    /// `terminated || truncated`; stale elsewhere).
    pub final_obs: &'a [u8],
    /// Target masks (0 or 1) of each frame of `obs` (the labels of Eq. 14).
    pub masks: &'a [u8],
    /// Log motion-in-depth map of `obs` over t-2 -> t (the label of Eq. 19: `log m`).
    pub log_motion_in_depth: &'a [f32],
}

/// A batch of environments for on-policy training.
///
/// Environment `i` of a batch reset with `seed` uses `seed + i`; results must not depend on
/// how many threads step the batch.
pub trait VecEnv {
    /// Number of environments.
    fn num_envs(&self) -> usize;

    /// Shapes of observations, actions and labels.
    fn spec(&self) -> ObsSpec;

    /// Resets every environment (environment `i` with `seed + i`).
    fn reset(&mut self, seed: u64) -> Result<VecStep<'_>, EnvError>;

    /// Steps every environment with its action (`num_envs * action_dim` values, normalised
    /// to [-1, 1]); environments whose episode ends reset in the same step.
    fn step(&mut self, actions: &[f32]) -> Result<VecStep<'_>, EnvError>;

    /// A privileged teacher's actions for the current observations (`num_envs *
    /// action_dim` values into `out`), for imitation ([`crate::distill`]). Call it once per
    /// step, after `reset` or `step`: a teacher with memory (a derivative term) advances
    /// with each call. Environments without a teacher return an error (the default).
    fn expert_actions(&mut self, out: &mut [f32]) -> Result<(), EnvError> {
        let _ = out;
        Err(EnvError {
            env: 0,
            message: "this environment has no expert to imitate".into(),
        })
    }
}
