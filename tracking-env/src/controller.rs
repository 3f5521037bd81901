//! [`HighLevel`]: the controller that turns what the vehicle senses into the normalised
//! speed and yaw-rate command, and what it is given each step ([`ControlInput`]).
//!
//! A camera-only controller sees [`Sensors`]: the three frames, the camera model, the
//! attitude and altitude estimates. Only a controller that says it is privileged
//! ([`HighLevel::privileged`], the oracle and teachers) is also handed the simulator's
//! true relative state ([`StepInfo`]), so a controller cannot read the truth by accident,
//! and every controller runs the same way under [`TrackingEnv`], the vector env and
//! Python.

use cam_render::CameraModel;
use cam_render::glam::{Quat, Vec3};
use quad_dynamics::math::UnitQuat;

use crate::env::{Observation, StepInfo, TrackingEnv};
use crate::error::{Error, Result};
use crate::oracle::Oracle;

/// What the vehicle's own sensors give a high-level controller at one step.
#[derive(Debug, Clone, Copy)]
pub struct Sensors<'a> {
    /// The last three frames, oldest first. The first frame's `bbox` is the person a user
    /// picks on a screen (trackers initialise on it); a camera-only controller reads the
    /// RGB images only.
    pub obs: Observation<'a>,
    /// The camera's intrinsics and mount.
    pub camera: &'a CameraModel,
    /// The attitude estimate (the simulator's attitude; an IMU's estimate on a vehicle).
    pub attitude: UnitQuat,
    /// The altitude estimate above the ground, m (the simulator's; a range sensor on a
    /// vehicle).
    pub altitude: f64,
    /// Control steps since the episode's start.
    pub step: u32,
    /// Values per action (2 in the velocity mode, 4 in the motor mode).
    pub action_dim: usize,
}

impl Sensors<'_> {
    /// The newest frame.
    pub fn frame(&self) -> &cam_render::Frame {
        self.obs.frames[2]
    }

    /// The camera's pose from the attitude and altitude estimates, the vehicle
    /// horizontally at the origin: what puts a depth pixel in the world relative to it.
    pub fn camera_pose(&self) -> cam_render::CameraPose {
        let q = self.attitude.quaternion();
        let attitude = Quat::from_xyzw(q.i as f32, q.j as f32, q.k as f32, q.w as f32);
        self.camera.pose(
            Vec3::new(0.0, 0.0, self.altitude as f32),
            attitude.normalize(),
        )
    }
}

/// A high-level controller's input at one step: the sensors, and the true state for
/// privileged controllers only.
#[derive(Debug, Clone, Copy)]
pub struct ControlInput<'a> {
    /// What the vehicle senses.
    pub sensors: Sensors<'a>,
    /// The simulator's true relative state; `Some` only for a controller whose
    /// [`HighLevel::privileged`] is true.
    pub privileged: Option<&'a StepInfo>,
}

/// A high-level controller: from what the vehicle senses to the normalised action.
pub trait HighLevel {
    /// Whether the controller needs the simulator's true state (the oracle, a teacher);
    /// such a controller cannot fly a real vehicle.
    fn privileged(&self) -> bool {
        false
    }
    /// Called at every episode start, with the first observation.
    fn reset(&mut self, input: &ControlInput<'_>);
    /// The action for the current step; an error (a failed forward pass, say) ends the
    /// episode with it rather than substituting a command.
    fn act(&mut self, input: &ControlInput<'_>) -> Result<Vec<f32>>;
}

impl<T: HighLevel + ?Sized> HighLevel for &mut T {
    fn privileged(&self) -> bool {
        (**self).privileged()
    }
    fn reset(&mut self, input: &ControlInput<'_>) {
        (**self).reset(input)
    }
    fn act(&mut self, input: &ControlInput<'_>) -> Result<Vec<f32>> {
        (**self).act(input)
    }
}

impl<T: HighLevel + ?Sized> HighLevel for Box<T> {
    fn privileged(&self) -> bool {
        (**self).privileged()
    }
    fn reset(&mut self, input: &ControlInput<'_>) {
        (**self).reset(input)
    }
    fn act(&mut self, input: &ControlInput<'_>) -> Result<Vec<f32>> {
        (**self).act(input)
    }
}

impl TrackingEnv {
    /// What the vehicle senses now.
    pub fn sensors(&self) -> Sensors<'_> {
        Sensors {
            obs: self.observation(),
            camera: self.camera_model(),
            attitude: self.attitude(),
            altitude: self.info().altitude,
            step: self.info().step,
            action_dim: self.action_dim(),
        }
    }

    /// The input of `ctrl` now: the sensors, and the true state if it is privileged.
    pub fn control_input(&self, ctrl: &(impl HighLevel + ?Sized)) -> ControlInput<'_> {
        ControlInput {
            sensors: self.sensors(),
            privileged: ctrl.privileged().then(|| self.info()),
        }
    }
}

/// Zero commands every step: in the velocity action mode the quadrotor holds its position
/// and heading while the person walks away. The floor any tracker has to beat.
#[derive(Debug, Clone, Copy, Default)]
pub struct Hover;

impl HighLevel for Hover {
    fn reset(&mut self, _input: &ControlInput<'_>) {}
    fn act(&mut self, input: &ControlInput<'_>) -> Result<Vec<f32>> {
        Ok(vec![0.0; input.sensors.action_dim])
    }
}

impl HighLevel for Oracle {
    fn privileged(&self) -> bool {
        true
    }
    fn reset(&mut self, _input: &ControlInput<'_>) {
        Oracle::reset(self);
    }
    fn act(&mut self, input: &ControlInput<'_>) -> Result<Vec<f32>> {
        let info = input.privileged.ok_or_else(|| {
            Error::Config("the oracle flies on the true state; none was given".into())
        })?;
        Ok(Oracle::act(self, info).to_vec())
    }
}
