#![doc = include_str!("../README.md")]
//!
//! # Modules
//!
//! - [`scenario`]: scenario files ([`Scenario`]), with the [`props`] of their scenes, the
//!   [`people`] besides the target and the per-episode [`lighting`];
//! - [`env`](mod@env): the [`TrackingEnv`];
//! - [`parts`]: the four swappable parts it composes ([`Parts`]);
//! - [`controller`]: the [`HighLevel`] controller trait and what it sees ([`Sensors`]);
//! - [`guard`]: a collision guard on the depth image ([`DepthGuard`]) for any controller;
//! - [`episode`]: episodes of a controller and their metrics;
//! - [`vec_env`]: the threaded [`TrackingVecEnv`] ([`ppo_aux::VecEnv`]);
//! - [`reward`]: Eq. 11 and 12;
//! - [`labels`]: the motion-in-depth label (Eq. 18, 19);
//! - [`spaces`]: observation and action spaces;
//! - [`oracle`]: the privileged oracle controller.

pub mod controller;
pub mod env;
pub mod episode;
pub mod error;
pub mod frame_stack;
pub mod ground_fill;
pub mod guard;
pub mod labels;
pub mod lighting;
pub mod oracle;
pub mod parts;
pub mod people;
pub mod props;
pub mod reward;
pub mod scenario;
pub mod spaces;
pub mod vec_env;

pub use controller::{ControlInput, HighLevel, Hover, Sensors};
pub use env::{EndReason, Observation, Step, StepInfo, TrackingEnv};
pub use episode::{EpisodeMetrics, Summary, run_episode};
pub use error::{Error, Result};
pub use frame_stack::FrameStack;
pub use ground_fill::{GroundFill, GroundPaint};
pub use guard::{DepthGuard, Guarded};
pub use lighting::{EpisodeLight, Lighting};
pub use oracle::Oracle;
pub use parts::Parts;
pub use people::{Crowd, Distractors, Look};
pub use props::{Prop, RandomProps};
pub use scenario::{ActionMode, OracleGains, Randomisation, Scenario};
pub use spaces::BoxSpace;
pub use vec_env::TrackingVecEnv;
/// The crates whose types appear in this crate's API (the parts, the network, the trainer).
pub use {cam_render, ppo_aux, quad_dynamics, quad_pid, rl_policy, target_walker};
