#![doc = include_str!("../README.md")]
//!
//! # Modules
//!
//! - [`pid`]: the reusable [`Pid`];
//! - [`controller`]: the [`Controller`] trait and the [`Setpoint`];
//! - [`estimate`]: the [`StateEstimate`] and the sensor-based [`SensorEstimator`];
//! - [`cascaded`]: the [`CascadedController`] and its derived gains;
//! - [`mixer`]: control allocation with saturation priorities;
//! - [`response`]: step-response metrics.

pub mod cascaded;
pub mod controller;
pub mod error;
pub mod estimate;
pub mod mixer;
pub mod pid;
pub mod response;

pub use cascaded::{CascadeTrace, CascadedController, CascadedGains};
pub use controller::{Controller, Setpoint};
pub use error::{Error, Result};
pub use estimate::{SensorEstimator, SensorEstimatorConfig, StateEstimate};
pub use mixer::{Mixer, Wrench};
pub use pid::{AntiWindup, Pid, PidGains};
/// `quad-dynamics`, whose vehicle, state and command types appear in this crate's API.
pub use quad_dynamics;
pub use response::StepMetrics;
