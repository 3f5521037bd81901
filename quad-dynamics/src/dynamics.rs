//! The [`Dynamics`] trait: what a simulated vehicle offers to controllers and environments.

use crate::error::Result;
use crate::math::{Real, Vec3};
use crate::params::QuadParams;
use crate::state::{MotorCommand, State};

/// Contact and crash information of one [`Dynamics::step`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct StepReport {
    /// The vehicle touched the ground during the step.
    pub on_ground: bool,
    /// The vehicle hit the ground too hard or too tilted during this step, or had crashed
    /// before (the flag latches until the state is reset).
    pub crashed: bool,
}

/// A simulated multirotor: a state that a motor command advances in time.
///
/// Implementations hold their own state; the command is held constant over the step.
pub trait Dynamics {
    /// The current state.
    fn state(&self) -> &State;

    /// Advances the state by `dt` seconds under `cmd`, split into the implementation's
    /// fixed substeps. A NaN or infinite command or a bad `dt` is an error and leaves the
    /// state untouched; finite out-of-range commands are clamped.
    fn step(&mut self, cmd: &MotorCommand, dt: Real) -> Result<StepReport>;

    /// Replaces the state (validated) and forgets the crash flag: an episode's start.
    fn reset(&mut self, state: State) -> Result<()>;

    /// The vehicle's physical parameters (mass, rotors, gravity): what controllers are
    /// tuned for and what maps normalised thrusts to rotor speeds.
    fn params(&self) -> &QuadParams;

    /// Linear acceleration of the centre of mass, world frame, m/s^2, at the current state
    /// under the last command (an accelerometer reads it minus gravity).
    fn acceleration(&self) -> Vec3;

    /// Whether the vehicle has crashed since the last reset.
    fn crashed(&self) -> bool;
}

impl<T: Dynamics + ?Sized> Dynamics for &mut T {
    fn state(&self) -> &State {
        (**self).state()
    }
    fn step(&mut self, cmd: &MotorCommand, dt: Real) -> Result<StepReport> {
        (**self).step(cmd, dt)
    }
    fn reset(&mut self, state: State) -> Result<()> {
        (**self).reset(state)
    }
    fn params(&self) -> &QuadParams {
        (**self).params()
    }
    fn acceleration(&self) -> Vec3 {
        (**self).acceleration()
    }
    fn crashed(&self) -> bool {
        (**self).crashed()
    }
}

impl<T: Dynamics + ?Sized> Dynamics for Box<T> {
    fn state(&self) -> &State {
        (**self).state()
    }
    fn step(&mut self, cmd: &MotorCommand, dt: Real) -> Result<StepReport> {
        (**self).step(cmd, dt)
    }
    fn reset(&mut self, state: State) -> Result<()> {
        (**self).reset(state)
    }
    fn params(&self) -> &QuadParams {
        (**self).params()
    }
    fn acceleration(&self) -> Vec3 {
        (**self).acceleration()
    }
    fn crashed(&self) -> bool {
        (**self).crashed()
    }
}
