//! [`FrameStack`]: which frames an observation hands a network.

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

/// Which frames a network's input stacks, oldest first: the paper's last three frames, or
/// the episode's first frame before them as a template of the person to follow (the way a
/// user picks a person on a screen). Every [`crate::Observation`] carries both; the stack
/// picks what [`crate::TrackingVecEnv`] writes and what a controller feeds its network.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FrameStack {
    /// Put the episode's first frame before `[O_{t-2}, O_{t-1}, O_t]`.
    #[serde(default)]
    pub template: bool,
}

impl FrameStack {
    /// The paper's input: the last three frames.
    pub const PAPER: Self = Self { template: false };

    /// The last three frames after the episode's first.
    pub const TEMPLATE: Self = Self { template: true };

    /// Frames in the stack: 3, or 4 with the template.
    pub fn frames(&self) -> usize {
        3 + usize::from(self.template)
    }

    /// Checks that a network reading `frames` frames per observation takes this stack.
    pub fn check_frames(&self, frames: usize) -> Result<()> {
        if frames == self.frames() {
            Ok(())
        } else {
            Err(Error::Config(format!(
                "the network reads {frames} frames, the frame stack {self:?} gives {}",
                self.frames()
            )))
        }
    }
}
