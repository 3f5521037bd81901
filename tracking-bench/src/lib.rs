#![doc = include_str!("../README.md")]
//!
//! # Modules
//!
//! - [`train`]: training configurations and runs (PPO with the auxiliary losses, DAgger);
//! - [`curve`]: learning-curve plots of a run's metrics;
//! - [`eval`]: the evaluation protocol (seed splits, batched episodes, intervals);
//! - [`compare`]: Fig. 8, every controller under the four randomness conditions;
//! - [`visualise`]: Figs. 9-13 from one episode;
//! - [`ablate`]: Fig. 5's ablations at a fixed budget;
//! - [`suite`]: the realistic benchmark suite, scored by SR, TR and CR;
//! - [`rollout`]: recordings of episodes as pictures;
//! - [`average`]: a model as the mean of a run's checkpoints, batch norm re-estimated.
//!
//! The environment is [`tracking_env`]'s, the controllers [`tracking_baselines`]'.

pub mod ablate;
pub mod average;
mod bars;
pub mod compare;
pub mod curve;
pub mod eval;
pub mod rollout;
pub mod suite;
pub mod train;
pub mod visualise;

/// The environment's error type, which every fallible function here returns.
pub use tracking_env::error;
pub use tracking_env::error::{Error, Result};
/// The crates this one composes.
pub use {tracking_baselines, tracking_env};
