//! [`RolloutBuffer`]: T steps of N actors, time-major, observations stored once as `u8`.

use crate::vec_env::ObsSpec;

/// One iteration's experience. Row `t * num_envs + i` is actor `i` at step `t`.
#[derive(Debug, Clone)]
pub struct RolloutBuffer {
    /// Steps per actor.
    pub num_steps: usize,
    /// Actors.
    pub num_envs: usize,
    /// Shapes.
    pub spec: ObsSpec,
    /// Observations, `u8`, `obs_len` bytes per row.
    pub obs: Vec<u8>,
    /// Target masks of the observation's frames, `mask_len` per row.
    pub masks: Vec<u8>,
    /// Log motion-in-depth labels, `depth_label_len` per row.
    pub log_mid: Vec<f32>,
    /// Unclipped sampled actions, `action_dim` per row.
    pub actions: Vec<f32>,
    /// Log-probabilities of the actions under the rollout policy.
    pub log_probs: Vec<f32>,
    /// `V(s_t)` under the rollout policy.
    pub values: Vec<f32>,
    /// Rewards.
    pub rewards: Vec<f32>,
    /// Value of the state after the step (see [`gae`](crate::gae::gae)).
    pub next_values: Vec<f32>,
    /// The step ended its episode in a terminal state.
    pub terminated: Vec<bool>,
    /// The step ended its episode (terminated or truncated).
    pub ended: Vec<bool>,
    /// Advantages (after [`RolloutBuffer::compute_advantages`]).
    pub advantages: Vec<f32>,
    /// Returns (after [`RolloutBuffer::compute_advantages`]).
    pub returns: Vec<f32>,
}

impl RolloutBuffer {
    /// An empty buffer of the right size (allocated once, reused every iteration).
    pub fn new(num_steps: usize, num_envs: usize, spec: ObsSpec) -> Self {
        let rows = num_steps * num_envs;
        Self {
            num_steps,
            num_envs,
            spec,
            obs: vec![0; rows * spec.obs_len()],
            masks: vec![0; rows * spec.mask_len()],
            log_mid: vec![0.0; rows * spec.depth_label_len()],
            actions: vec![0.0; rows * spec.action_dim],
            log_probs: vec![0.0; rows],
            values: vec![0.0; rows],
            rewards: vec![0.0; rows],
            next_values: vec![0.0; rows],
            terminated: vec![false; rows],
            ended: vec![false; rows],
            advantages: vec![0.0; rows],
            returns: vec![0.0; rows],
        }
    }

    /// Rows in the buffer.
    pub fn len(&self) -> usize {
        self.num_steps * self.num_envs
    }

    /// Whether the buffer has no rows.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Bytes held (the memory figure of an iteration).
    pub fn bytes(&self) -> usize {
        self.obs.len()
            + self.masks.len()
            + 4 * (self.log_mid.len() + self.actions.len())
            + self.len() * (4 * 7 + 2)
    }

    /// GAE (Eq. 6) per actor, into `advantages` and `returns`.
    pub fn compute_advantages(&mut self, gamma: f64, lambda: f64) {
        let (t_len, n) = (self.num_steps, self.num_envs);
        let col = |v: &[f32], i: usize| -> Vec<f32> { (0..t_len).map(|t| v[t * n + i]).collect() };
        let colb =
            |v: &[bool], i: usize| -> Vec<bool> { (0..t_len).map(|t| v[t * n + i]).collect() };
        for i in 0..n {
            let (adv, ret) = crate::gae::gae(
                &col(&self.rewards, i),
                &col(&self.values, i),
                &col(&self.next_values, i),
                &colb(&self.terminated, i),
                &colb(&self.ended, i),
                gamma,
                lambda,
            );
            for t in 0..t_len {
                self.advantages[t * n + i] = adv[t];
                self.returns[t * n + i] = ret[t];
            }
        }
    }
}
