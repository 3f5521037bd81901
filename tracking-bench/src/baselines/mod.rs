//! The paper's three-stage baselines (Fig. 7): a passive tracker (KCF or MIL) gives the
//! target's box, a high-level PID turns the box into speed and yaw-rate commands, and the
//! same low-level cascade as the learned controller flies them.
//!
//! - [`tracker`]: the [`Tracker`] trait, [`Rect`] and [`ImageView`].
//! - [`fft2`]: 2-D FFTs on rustfft, planned once per size.
//! - [`color_names`]: the colour-names table of OpenCV's KCF, shipped as packed i16.
//! - [`kcf`]: [`Kcf`] (Henriques et al. 2015), OpenCV's defaults.
//! - [`mil`]: [`Mil`] (Babenko et al. 2011), OpenCV's defaults.
//! - [`sequence`]: synthetic and rendered sequences with ground truth, and the scores.
//! - [`simd`]: run-time choice of the instruction set for the trackers' inner loops.
//! - [`three_stage`]: the [`ThreeStageController`].
//!
//! They live in `tracking-bench` rather than a crate of their own because their only
//! consumer is the benchmark's comparison; the [`Tracker`] trait and both trackers depend
//! on nothing of the simulator, so they can move out unchanged if another user appears.

mod approx;
pub mod color_names;
pub mod fft2;
pub mod kcf;
pub mod mil;
pub mod sequence;
/// Instruction-set dispatch; its switch is a test fixture, not part of the API.
#[doc(hidden)]
pub mod simd;
pub mod three_stage;
pub mod tracker;

pub use kcf::{Kcf, KcfParams};
pub use mil::{Mil, MilParams};
pub use three_stage::{OnLost, ThreeStageController, ThreeStageGains};
pub use tracker::{ImageView, Rect, Tracker, TrackerError};
