//! Helpers shared by the fast engine's test files: random weights, observation batches
//! and comparisons.
//!
//! Each test file uses some of them, so none is dead code in the files that do not.
#![allow(dead_code)]

use std::collections::HashMap;

use candle_core::{Device, Tensor, Var};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rl_policy::checkpoint::{RUNNING_MEAN, RUNNING_VAR};
use rl_policy::*;

/// Every parameter random (biases and batch-norm affine included, so no term is zero), and
/// random running statistics.
pub fn random_state(cfg: &TrackerNetConfig, seed: u64) -> HashMap<String, Tensor> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut m = HashMap::new();
    for (name, shape) in cfg.parameter_shapes() {
        let n: usize = shape.iter().product();
        let fan_in = if shape.len() > 1 { n / shape[0] } else { 4 };
        let scale = if name == "enc.bn.weight" {
            0.0
        } else {
            1.5 / (fan_in as f32).sqrt()
        };
        let base = if name == "enc.bn.weight" { 1.0 } else { 0.0 };
        // Conv1a's bias keeps every channel alive on every frame: a channel that is zero
        // over a whole frame ties its max-pool, where candle's max sends the gradient to
        // every tied pixel and PyTorch's adaptive_max_pool2d (and the fast engine) to one.
        let base = if name == "enc.conv1a.bias" { 0.8 } else { base };
        let v: Vec<f32> = (0..n)
            .map(|_| {
                let jitter = if name == "enc.bn.weight" {
                    rng.random_range(-0.3..0.3f32)
                } else {
                    0.0
                };
                base + scale * rng.random_range(-1.0..1.0f32) + jitter
            })
            .collect();
        m.insert(name, Tensor::from_vec(v, shape, &Device::Cpu).unwrap());
    }
    // Conv1a's bias keeps every channel alive on every frame: at least the sum of the
    // filter's negative weights (inputs are in [0, 1]), so no channel is zero over a whole
    // frame, whatever the draw. A smaller margin (0.8 alone) let seed 185 of the
    // architecture property (two input channels) kill a channel, and the tied max-pool
    // gave batch norm's gradients of 4.3 against the reference's 78.9.
    let w = m["enc.conv1a.weight"].clone();
    let bias: Vec<f32> = w
        .flatten_from(1)
        .unwrap()
        .to_vec2::<f32>()
        .unwrap()
        .iter()
        .zip(m["enc.conv1a.bias"].to_vec1::<f32>().unwrap())
        .map(|(row, b)| b + row.iter().filter(|v| **v < 0.0).map(|v| -v).sum::<f32>())
        .collect();
    let n = bias.len();
    m.insert(
        "enc.conv1a.bias".into(),
        Tensor::from_vec(bias, n, &Device::Cpu).unwrap(),
    );
    // Running statistics near the unit scale: with tiny variances the attention's sigmoids
    // saturate, where `1 - sigmoid` keeps few significant bits and two correct
    // implementations that sum in different orders disagree by ~1e-2.
    let c = cfg.encoder_channels;
    let rm: Vec<f32> = (0..c).map(|_| rng.random_range(0.0..0.3f32)).collect();
    let rv: Vec<f32> = (0..c).map(|_| rng.random_range(0.5..1.5f32)).collect();
    m.insert(
        RUNNING_MEAN.into(),
        Tensor::from_vec(rm, c, &Device::Cpu).unwrap(),
    );
    m.insert(
        RUNNING_VAR.into(),
        Tensor::from_vec(rv, c, &Device::Cpu).unwrap(),
    );
    m
}

/// `b` observations made of consecutive frames of one stream (as a rollout chunk is), or
/// of independent frames.
pub fn obs(cfg: &TrackerNetConfig, b: usize, consecutive: bool, seed: u64) -> Tensor {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let n = cfg.channels * cfg.image_size * cfg.image_size;
    let f = cfg.frames;
    let stream_len = if consecutive { b + f - 1 } else { b * f };
    let frames: Vec<Vec<f32>> = (0..stream_len)
        .map(|_| (0..n).map(|_| rng.random::<f32>()).collect())
        .collect();
    let mut v = Vec::with_capacity(b * f * n);
    for s in 0..b {
        for k in 0..f {
            let i = if consecutive { s + k } else { s * f + k };
            v.extend_from_slice(&frames[i]);
        }
    }
    Tensor::from_vec(
        v,
        (b, f, cfg.channels, cfg.image_size, cfg.image_size),
        &Device::Cpu,
    )
    .unwrap()
}

pub fn vals(t: &Tensor) -> Vec<f32> {
    t.flatten_all().unwrap().to_vec1().unwrap()
}

/// The fast engine's flat parameter variable.
pub fn flat_params(f: &FastNet) -> Var {
    f.named_vars()
        .iter()
        .find(|(k, _)| k == "params")
        .unwrap()
        .1
        .clone()
}

/// `|a - b|_inf / max(|b|_inf, floor)`.
pub fn rel(a: &[f32], b: &[f32], floor: f32) -> f32 {
    assert_eq!(a.len(), b.len());
    let d = a
        .iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f32::max);
    let m = b.iter().map(|y| y.abs()).fold(0.0, f32::max).max(floor);
    d / m
}

/// A small architecture (32-pixel frames, a few channels) for tests that train or save.
pub fn small() -> TrackerNetConfig {
    TrackerNetConfig {
        image_size: 32,
        encoder_channels: 4,
        attention_hidden: 2,
        temporal_channels: 4,
        w_channels: 2,
        feature_dim: 8,
        actor_hidden: [8, 6],
        critic_hidden: 4,
        ..TrackerNetConfig::default()
    }
}
