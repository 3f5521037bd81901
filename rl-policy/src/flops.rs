//! [`Flops`]: the arithmetic of one pass of the network, to set a measured rate against
//! the machine's peak.

use crate::config::{TEMPORAL_KERNEL, TrackerNetConfig};

/// Floating-point operations of the network's convolutions and linear layers, a
/// multiply-add counted as 2, as a direct convolution does them (Conv4b in the frequency
/// domain does less). Elementwise work (batch norm, activations, the attention's pooling
/// and scaling) is not counted: about 1.2 M operations per default frame, 12% more.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Flops {
    /// One frame through the spatial encoder: Conv1a, the channel attention's MLP (twice:
    /// average and max), Conv3a, Conv3b.
    pub encoder_frame: u64,
    /// Conv1a's part of `encoder_frame` (the first layer: its input needs no gradient).
    pub first_layer: u64,
    /// One observation through the temporal encoder and the heads: Conv4a, Conv4b, Fc1,
    /// the actor and the critic.
    pub temporal: u64,
}

impl Flops {
    /// One forward pass of an observation that encodes `frames` new frames (the config's
    /// `frames` without frame sharing; about one in a rollout that caches them).
    pub fn forward(&self, frames: f64) -> f64 {
        frames * self.encoder_frame as f64 + self.temporal as f64
    }

    /// Forward and backward of a training sample that encodes `frames` frames: the backward
    /// pass computes each layer's weight gradient and its input gradient (the same work as
    /// its forward each), except the first layer's input gradient.
    pub fn training(&self, frames: f64) -> f64 {
        3.0 * self.forward(frames) - frames * self.first_layer as f64
    }
}

impl TrackerNetConfig {
    /// The network's [`Flops`].
    pub fn flops(&self) -> Flops {
        let px = (self.image_size * self.image_size) as u64;
        let c = self.encoder_channels as u64;
        let mac = |n: u64| 2 * n;
        let first_layer = mac(px * c * self.channels as u64 * 9);
        let attention = 2 * mac(2 * c * self.attention_hidden as u64);
        let encoder_frame = first_layer + attention + mac(px * 2 * 9) + mac(px * c * 9);
        let k2 = (TEMPORAL_KERNEL * TEMPORAL_KERNEL) as u64;
        let s4a = (self.conv4a_size() * self.conv4a_size()) as u64;
        let s4b = (self.w_size() * self.w_size()) as u64;
        let tc = self.temporal_channels as u64;
        let wc = self.w_channels as u64;
        let fd = self.feature_dim as u64;
        let [h1, h2] = self.actor_hidden.map(|h| h as u64);
        let temporal = mac(s4a * tc * self.concat_channels() as u64 * k2)
            + mac(s4b * wc * tc * k2)
            + mac(s4b * wc * fd)
            + mac(fd * h1 + h1 * h2 + h2 * self.action_dim as u64)
            + mac(fd * self.critic_hidden as u64 + self.critic_hidden as u64);
        Flops {
            encoder_frame,
            first_layer,
            temporal,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_default_network_counts_as_table_a1_by_hand() {
        let f = TrackerNetConfig::default().flops();
        // Conv1a: 64 x 64 pixels x 32 channels x 27 weights.
        assert_eq!(f.first_layer, 2 * 4096 * 32 * 27);
        // + the MLP (2 x 2 x 32 x 8), Conv3a (2 x 9 per pixel), Conv3b (32 x 9 per pixel).
        assert_eq!(
            f.encoder_frame,
            f.first_layer + 2 * 2 * 512 + 2 * 4096 * 18 + 2 * 4096 * 288
        );
        // Conv4a 19 x 19 x 32 x (5 x 64), Conv4b 12 x 12 x 16 x (32 x 64), Fc1 2304 x 128,
        // actor 128 x 64 + 64 x 64 + 64 x 2, critic 128 x 32 + 32.
        let temporal = 361 * 32 * 320 + 144 * 16 * 2048 + 2304 * 128 + 8192 + 4096 + 128 + 4128;
        assert_eq!(f.temporal, 2 * temporal);
        assert!(
            (f.forward(3.0) / 1e6 - 46.2).abs() < 0.1,
            "{}",
            f.forward(3.0)
        );
        assert!(f.training(1.0) < 3.0 * f.forward(1.0));
    }
}
