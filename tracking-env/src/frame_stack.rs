//! [`FrameStack`]: which frames an observation hands a network, and what is in them.

use serde::{Deserialize, Serialize};

use crate::controller::Sensors;
use crate::error::{Error, Result};
use crate::ground_fill::GroundFill;

/// Which frames a network's input stacks, oldest first: the paper's last three frames, or
/// the episode's first frame before them as a template of the person to follow (the way a
/// user picks a person on a screen). Every [`crate::Observation`] carries both; the stack
/// picks what [`crate::TrackingVecEnv`] writes and what a controller feeds its network.
/// With [`FrameStack::ground`] every frame of the stack has its ground painted one colour
/// ([`GroundFill`], keyed on the depth image with the newest attitude and altitude).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FrameStack {
    /// Put the episode's first frame before `[O_{t-2}, O_{t-1}, O_t]`.
    #[serde(default)]
    pub template: bool,
    /// Paint the ground of every frame one colour (the paper: no).
    #[serde(default)]
    pub ground: Option<GroundFill>,
}

impl FrameStack {
    /// The paper's input: the last three frames.
    pub const PAPER: Self = Self {
        template: false,
        ground: None,
    };

    /// The last three frames after the episode's first.
    pub const TEMPLATE: Self = Self {
        template: true,
        ground: None,
    };

    /// Checks the ground fill's settings, when there is one.
    pub fn validate(&self) -> Result<()> {
        self.ground.as_ref().map_or(Ok(()), GroundFill::validate)
    }

    /// Writes the RGB images of this stack for `sensors`, oldest first
    /// (`self.frames() * h * w * 3` bytes): as
    /// [`crate::Observation::write_rgb_stacked`], each frame's ground painted when
    /// [`FrameStack::ground`] is set (every frame keyed with the newest attitude and
    /// altitude estimates: older frames are off by the vehicle's rotation since they were
    /// taken, which [`GroundFill::min_height`] absorbs).
    pub fn write_rgb(&self, sensors: &Sensors<'_>, out: &mut [u8]) {
        let Some(fill) = &self.ground else {
            sensors.obs.write_rgb_stacked(*self, out);
            return;
        };
        let pose = sensors.camera_pose();
        let n = sensors.obs.frames[0].rgb.len();
        for (f, o) in sensors.obs.stacked(*self).zip(out.chunks_mut(n)) {
            fill.write(sensors.camera, &pose, f, o);
        }
    }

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
