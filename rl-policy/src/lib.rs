#![doc = include_str!("../README.md")]
//!
//! # Modules
//!
//! - [`config`]: [`TrackerNetConfig`], the sizes of Table A1 and the choices it leaves open.
//! - [`net`]: [`TrackerNet`], the reference network in candle's ops.
//! - [`fast`]: [`FastNet`], the same network on a fused CPU engine (one candle custom op).
//! - [`policy`]: the [`Actor`] (act) and [`Policy`] (train: variables, evaluate, checkpoint
//!   state) traits and their Gaussian head.
//! - [`gaussian`]: log-probability, entropy and clipping (Eq. 9-10).
//! - [`batch_norm`]: [`BatchNorm2d`] with train and eval modes.
//! - [`layers`]: [`Conv2d`] and [`Linear`].
//! - [`init`]: seeded orthogonal and fan-in initialisation.
//! - [`loss`]: the binary cross-entropy shared with `ppo-aux`.
//! - [`checkpoint`]: safetensors + JSON sidecar, atomic writes, typed load errors.
//! - [`obs`]: `u8` frame stacks to input tensors.

pub mod batch_norm;
pub mod checkpoint;
pub mod config;
pub mod error;
pub mod fast;
pub mod flops;
pub mod gaussian;
pub mod init;
pub mod layers;
pub mod loss;
pub mod net;
pub mod obs;
pub mod policy;
/// Bench fixtures (the stand-in training step of the speed comparison), not part of the API.
#[doc(hidden)]
pub mod train_step;

pub use batch_norm::{BatchNorm2d, BnMode};
/// candle, whose tensors and devices appear in this crate's API.
pub use candle_core;
pub use candle_core::{DType, Device, Tensor, Var};
pub use checkpoint::Sidecar;
pub use config::TrackerNetConfig;
pub use error::{Error, Result};
pub use fast::{FastNet, FastOptions, LoneSample};
pub use flops::Flops;
pub use layers::{Conv2d, Linear};
pub use net::{NetOutput, TrackerNet};
pub use obs::{obs_to_tensor, write_obs_f32};
pub use policy::{Acted, Actor, Evaluation, Policy, Sampling};

/// The device to build networks on: the CPU, or with the `cuda` feature the first CUDA
/// device when one answers.
pub fn default_device() -> Device {
    #[cfg(feature = "cuda")]
    if let Ok(d) = Device::new_cuda(0) {
        return d;
    }
    Device::Cpu
}
