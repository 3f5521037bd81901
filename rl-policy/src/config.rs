//! [`TrackerNetConfig`]: the channel counts and sizes of Table A1, with the choices the
//! table leaves open.

use serde::{Deserialize, Serialize};

use crate::error::{Result, invalid};

/// Architecture of [`TrackerNet`](crate::TrackerNet). `Default` is the paper's hierarchical
/// controller (Table A1) with the channel choices of the crate documentation (shared by the
/// PyTorch module `python/uav_active_tracking/torch_net.py`), 356,623 weights plus the 2 log-standard-deviations of the Gaussian head.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TrackerNetConfig {
    /// Frames per observation (`O_{t-2}, O_{t-1}, O_t`): 3.
    pub frames: usize,
    /// Channels per frame (RGB): 3.
    pub channels: usize,
    /// Frame height and width, pixels: 64.
    pub image_size: usize,
    /// Channels of Conv1a and the CBAM block (Table A1 leaves it open): 32.
    pub encoder_channels: usize,
    /// Hidden width of the channel-attention MLP Conv2a/Conv2b (CBAM's reduction 4): 8.
    pub attention_hidden: usize,
    /// Output channels of Conv4a (open in Table A1): 32.
    pub temporal_channels: usize,
    /// Channels of the map W from Conv4b (open in Table A1): 16.
    pub w_channels: usize,
    /// Width of Fc1 (Table A1: 128).
    pub feature_dim: usize,
    /// Widths of the actor's hidden layers FC2a, FC2b (Table A1: 64, 64).
    pub actor_hidden: [usize; 2],
    /// Width of the critic's hidden layer FC3a (Table A1: 32).
    pub critic_hidden: usize,
    /// Action dimension: 2 for the hierarchical controller `[V_fb, V_yaw]`, 4 for the
    /// end-to-end ablation (one command per motor).
    pub action_dim: usize,
    /// Initial log standard deviation of the Gaussian head (Eq. 9; CleanRL: 0).
    pub init_log_std: f64,
}

impl Default for TrackerNetConfig {
    fn default() -> Self {
        Self {
            frames: 3,
            channels: 3,
            image_size: 64,
            encoder_channels: 32,
            attention_hidden: 8,
            temporal_channels: 32,
            w_channels: 16,
            feature_dim: 128,
            actor_hidden: [64, 64],
            critic_hidden: 32,
            action_dim: 2,
            init_log_std: 0.0,
        }
    }
}

/// Kernel size of Conv4a and Conv4b (Table A1).
pub const TEMPORAL_KERNEL: usize = 8;
/// Stride of Conv4a (Table A1).
pub const TEMPORAL_STRIDE: usize = 3;

impl TrackerNetConfig {
    /// The end-to-end ablation: the same perception with four motor outputs.
    pub fn end_to_end() -> Self {
        Self {
            action_dim: 4,
            ..Self::default()
        }
    }

    /// Checks the sizes.
    pub fn validate(&self) -> Result<()> {
        if self.frames < 2 || self.frames > 64 {
            return Err(invalid(
                "frames",
                "must be in 2..=64 (2 at least for the differences)",
            ));
        }
        for (field, v) in [
            ("channels", self.channels),
            ("encoder_channels", self.encoder_channels),
            ("attention_hidden", self.attention_hidden),
            ("temporal_channels", self.temporal_channels),
            ("w_channels", self.w_channels),
            ("feature_dim", self.feature_dim),
            (
                "actor_hidden",
                self.actor_hidden[0].min(self.actor_hidden[1]),
            ),
            ("critic_hidden", self.critic_hidden),
            ("action_dim", self.action_dim),
        ] {
            if v == 0 || v > 4096 {
                return Err(invalid(field, format!("must be in 1..=4096, got {v}")));
            }
        }
        // Conv4a's output must be at least Conv4b's kernel: (n - 8) / 3 + 1 >= 8.
        let min = TEMPORAL_KERNEL + TEMPORAL_STRIDE * (TEMPORAL_KERNEL - 1);
        if self.image_size < min || self.image_size > 1024 {
            return Err(invalid(
                "image_size",
                format!("must be in {min}..=1024, got {}", self.image_size),
            ));
        }
        if !(self.init_log_std.is_finite() && self.init_log_std.abs() < 10.0) {
            return Err(invalid("init_log_std", "must be finite, |x| < 10"));
        }
        Ok(())
    }

    /// Channels into Conv4a: the frames' maps and their successive differences (Concat of
    /// Table A1): `2 * frames - 1`.
    pub fn concat_channels(&self) -> usize {
        2 * self.frames - 1
    }

    /// Side of Conv4a's output: `(image_size - 8) / 3 + 1` (19 for 64).
    pub fn conv4a_size(&self) -> usize {
        (self.image_size - TEMPORAL_KERNEL) / TEMPORAL_STRIDE + 1
    }

    /// Side of the map W (Conv4b's output): 12 for 64-pixel frames.
    pub fn w_size(&self) -> usize {
        self.conv4a_size() - TEMPORAL_KERNEL + 1
    }

    /// Shapes of every parameter tensor, by its stable name, in sorted order.
    pub fn parameter_shapes(&self) -> Vec<(String, Vec<usize>)> {
        let c = self.encoder_channels;
        let k = TEMPORAL_KERNEL;
        let flat = self.w_channels * self.w_size() * self.w_size();
        let mut v: Vec<(String, Vec<usize>)> = vec![
            ("enc.conv1a.weight".into(), vec![c, self.channels, 3, 3]),
            ("enc.conv1a.bias".into(), vec![c]),
            ("enc.bn.weight".into(), vec![c]),
            ("enc.bn.bias".into(), vec![c]),
            (
                "enc.ca.fc1.weight".into(),
                vec![self.attention_hidden, c, 1, 1],
            ),
            ("enc.ca.fc1.bias".into(), vec![self.attention_hidden]),
            (
                "enc.ca.fc2.weight".into(),
                vec![c, self.attention_hidden, 1, 1],
            ),
            ("enc.ca.fc2.bias".into(), vec![c]),
            ("enc.sa.conv.weight".into(), vec![1, 2, 3, 3]),
            ("enc.sa.conv.bias".into(), vec![1]),
            ("enc.conv3b.weight".into(), vec![1, c, 3, 3]),
            ("enc.conv3b.bias".into(), vec![1]),
            (
                "conv4a.weight".into(),
                vec![self.temporal_channels, self.concat_channels(), k, k],
            ),
            ("conv4a.bias".into(), vec![self.temporal_channels]),
            (
                "conv4b.weight".into(),
                vec![self.w_channels, self.temporal_channels, k, k],
            ),
            ("conv4b.bias".into(), vec![self.w_channels]),
            ("fc1.weight".into(), vec![self.feature_dim, flat]),
            ("fc1.bias".into(), vec![self.feature_dim]),
            (
                "actor.0.weight".into(),
                vec![self.actor_hidden[0], self.feature_dim],
            ),
            ("actor.0.bias".into(), vec![self.actor_hidden[0]]),
            (
                "actor.2.weight".into(),
                vec![self.actor_hidden[1], self.actor_hidden[0]],
            ),
            ("actor.2.bias".into(), vec![self.actor_hidden[1]]),
            (
                "actor.4.weight".into(),
                vec![self.action_dim, self.actor_hidden[1]],
            ),
            ("actor.4.bias".into(), vec![self.action_dim]),
            (
                "critic.0.weight".into(),
                vec![self.critic_hidden, self.feature_dim],
            ),
            ("critic.0.bias".into(), vec![self.critic_hidden]),
            ("critic.2.weight".into(), vec![1, self.critic_hidden]),
            ("critic.2.bias".into(), vec![1]),
            ("log_std".into(), vec![self.action_dim]),
        ];
        v.sort_by(|a, b| a.0.cmp(&b.0));
        v
    }

    /// Trainable parameters (weights, biases and the log-std), counted from the shapes.
    pub fn parameter_count(&self) -> usize {
        self.parameter_shapes()
            .iter()
            .map(|(_, s)| s.iter().product::<usize>())
            .sum()
    }
}
