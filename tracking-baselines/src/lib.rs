#![doc = include_str!("../README.md")]
//!
//! # Modules
//!
//! - [`registry`]: [`ControllerSpec`], every controller by name;
//! - [`tracker`]: the [`Tracker`] trait, [`Rect`] and [`ImageView`];
//! - [`kcf`]: [`Kcf`] (Henriques et al. 2015), OpenCV's defaults;
//! - [`mil`]: [`Mil`] (Babenko et al. 2011), OpenCV's defaults;
//! - [`three_stage`]: the [`ThreeStageController`] (tracker box -> high-level PID);
//! - [`learned`]: the [`LearnedController`] of a trained network, and the shipped models;
//! - [`sequence`]: synthetic and rendered sequences with ground truth, and the scores;
//! - [`fft2`]: 2-D FFTs on rustfft, planned once per size;
//! - [`color_names`]: the colour-names table of OpenCV's KCF, shipped as packed i16;
//! - [`simd`]: run-time choice of the instruction set for the trackers' inner loops.

mod approx;
pub mod color_names;
pub mod fft2;
pub mod kcf;
pub mod learned;
pub mod mil;
pub mod registry;
pub mod sequence;
/// Instruction-set dispatch; its switch is a test fixture, not part of the API.
#[doc(hidden)]
pub mod simd;
pub mod three_stage;
pub mod tracker;

pub use kcf::{Kcf, KcfParams};
pub use learned::LearnedController;
pub use mil::{Mil, MilParams};
pub use registry::ControllerSpec;
pub use three_stage::{OnLost, ThreeStageController, ThreeStageGains};
pub use tracker::{ImageView, Rect, Tracker, TrackerError};
/// The environment crate, whose types appear in this crate's API.
pub use tracking_env;
