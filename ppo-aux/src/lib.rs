#![doc = include_str!("../README.md")]
//!
//! # Modules
//!
//! - [`vec_env`]: the [`VecEnv`] trait that environments implement for the trainer.
//! - [`config`]: [`PpoConfig`], Table 1's hyperparameters and the open choices.
//! - [`trainer`]: the [`Trainer`] trait and [`PpoTrainer`] (Algorithm 1).
//! - [`buffer`]: the [`RolloutBuffer`].
//! - [`distill`]: [`DistillTrainer`], DAgger imitation of an environment's teacher.
//! - [`gae`]: generalised advantage estimation (Eq. 6).
//! - [`losses`]: clipped surrogate (Eq. 5), value loss, L_Seg (Eq. 14), L_Dep (Eq. 19),
//!   approximate KL, clip fraction, explained variance.
//! - [`optim`]: [`Adam`] with inspectable moments, gradient-norm clipping.
//! - [`metrics`]: per-iteration metrics with CleanRL's names, JSONL and CSV.
//! - [`run`]: the run loop with checkpoints and a progress bar.

/// Test and bench fixtures (a toy blob-chasing task), not part of the API.
#[doc(hidden)]
pub mod blob;
pub mod buffer;
pub mod config;
pub mod distill;
pub mod error;
pub mod gae;
pub mod losses;
pub mod metrics;
pub mod optim;
mod priority;
pub mod run;
pub mod trainer;
pub mod vec_env;

pub use buffer::RolloutBuffer;
pub use config::{DepChannels, PpoConfig};
pub use distill::{DistillConfig, DistillTrainer};
pub use error::{Error, Result};
pub use metrics::IterationMetrics;
pub use optim::Adam;
pub use rl_policy;
/// candle and `rl-policy`, whose types appear in this crate's API.
pub use rl_policy::candle_core;
pub use run::{RunOptions, train};
pub use trainer::{PpoTrainer, Trainer, TrainerState};
pub use vec_env::{EnvError, ObsSpec, VecEnv, VecStep};
