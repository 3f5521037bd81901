//! The safety rules ([`Safety`]) and why the node holds ([`Hold`]).
//!
//! The node holds (zero speed, zero yaw rate) when:
//!
//! - no frame has arrived yet ([`Hold::NoFrame`]);
//! - a frame is older than [`Safety::max_image_age_s`] when it arrives ([`Hold::StaleFrame`]);
//! - no frame has arrived for [`Safety::max_gap_s`] ([`Hold::Gap`]); the next frame starts
//!   the frame history and the controller afresh, as at an episode's start;
//! - the forward pass fails or gives a non-finite command ([`Hold::ControllerFailed`]);
//! - the network's segmentation head sees fewer than [`Safety::min_target_pixels`] target
//!   pixels for [`Safety::lost_frames`] frames in a row ([`Hold::TargetLost`]); it flies
//!   again on the first frame that shows the person.

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

/// The thresholds of the safety rules.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Safety {
    /// A frame whose stamp is older than this when it arrives is not flown on, s.
    pub max_image_age_s: f64,
    /// With no frame for this long, the node holds and its next frame starts over, s.
    pub max_gap_s: f64,
    /// Frames in a row without the person before a hold (0: never hold for it).
    pub lost_frames: u32,
    /// Cells of the 64x64 segmentation map (Z > 0, i.e. sigmoid(Z) > 0.5, on the newest
    /// frame) below which the frame counts as not showing the person. While the shipped
    /// model tracks a person it marks a median of 56 and stays below 12 for at most 3
    /// frames in a row (the deployment chapter gives the command).
    pub min_target_pixels: u32,
}

impl Default for Safety {
    /// For the paper's 20 Hz camera (its 50 ms control period): a frame may be two periods
    /// old, the stream may miss four, and the person may be out of sight for half a second.
    fn default() -> Self {
        Self {
            max_image_age_s: 0.1,
            max_gap_s: 0.25,
            lost_frames: 10,
            min_target_pixels: 12,
        }
    }
}

impl Safety {
    /// Positive, finite times, or an error naming the setting.
    pub fn validate(&self) -> Result<()> {
        for (k, v) in [
            ("max_image_age_s", self.max_image_age_s),
            ("max_gap_s", self.max_gap_s),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(Error::Config(format!(
                    "safety.{k} = {v} (must be finite and > 0)"
                )));
            }
        }
        Ok(())
    }
}

/// Why the node sends a hold.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "hold", rename_all = "snake_case")]
pub enum Hold {
    /// No frame has arrived since the start (or since [`crate::TrackingNode::reset`]).
    NoFrame,
    /// The frame was this old on arrival, s.
    StaleFrame {
        /// Its age, s.
        age_s: f64,
    },
    /// No frame for this long, s.
    Gap {
        /// Time since the last frame, s.
        since_s: f64,
    },
    /// The controller failed or gave a non-finite command.
    ControllerFailed {
        /// What went wrong.
        reason: String,
    },
    /// The person has not been seen for this many frames.
    TargetLost {
        /// Frames in a row without the person.
        frames: u32,
    },
}

impl std::fmt::Display for Hold {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::NoFrame => write!(f, "hold: no frame yet"),
            Self::StaleFrame { age_s } => write!(f, "hold: frame {age_s:.3} s old on arrival"),
            Self::Gap { since_s } => write!(f, "hold: no frame for {since_s:.3} s"),
            Self::ControllerFailed { reason } => write!(f, "hold: controller failed: {reason}"),
            Self::TargetLost { frames } => {
                write!(f, "hold: no person seen for {frames} frames")
            }
        }
    }
}
