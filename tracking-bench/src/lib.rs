#![doc = include_str!("../README.md")]
//!
//! # Modules
//!
//! - [`scenario`]: scenario files;
//! - [`env`](mod@env): the [`TrackingEnv`];
//! - [`parts`]: the four swappable parts it composes ([`Parts`]);
//! - [`vec_env`]: the threaded [`TrackingVecEnv`] ([`ppo_aux::VecEnv`]);
//! - [`reward`]: Eq. 11 and 12;
//! - [`labels`]: the motion-in-depth label (Eq. 18, 19);
//! - [`spaces`]: observation and action spaces;
//! - [`oracle`]: the oracle controller;
//! - [`rollout`]: episodes, metrics and recordings;
//! - [`compare`]: Fig. 8, every controller under the four randomness conditions;
//! - [`visualise`]: Figs. 9-13 from one episode;
//! - [`eval`]: the evaluation protocol (seed splits, batched episodes, intervals);
//! - [`ablate`]: Fig. 5's ablations at a fixed budget.

pub mod ablate;
pub mod baselines;
pub mod compare;
pub mod distractors;
pub mod env;
pub mod error;
pub mod eval;
pub mod labels;
pub mod oracle;
pub mod parts;
pub mod reward;
pub mod rollout;
pub mod scenario;
pub mod spaces;
pub mod train;
pub mod vec_env;
pub mod visualise;

pub use env::{EndReason, Observation, Step, StepInfo, TrackingEnv};
pub use error::{Error, Result};
pub use oracle::{Oracle, OracleGains};
pub use parts::Parts;
pub use scenario::{ActionMode, Randomisation, Scenario};
pub use spaces::BoxSpace;
pub use vec_env::TrackingVecEnv;
/// The crates whose types appear in this crate's API (the parts, the network, the trainer).
pub use {cam_render, ppo_aux, quad_dynamics, quad_pid, rl_policy, target_walker};
