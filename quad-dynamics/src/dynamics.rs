//! The [`Dynamics`] trait: what a simulated vehicle offers to controllers and environments.

use crate::error::Result;
use crate::math::Real;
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
}

impl<T: Dynamics + ?Sized> Dynamics for &mut T {
    fn state(&self) -> &State {
        (**self).state()
    }
    fn step(&mut self, cmd: &MotorCommand, dt: Real) -> Result<StepReport> {
        (**self).step(cmd, dt)
    }
}

impl<T: Dynamics + ?Sized> Dynamics for Box<T> {
    fn state(&self) -> &State {
        (**self).state()
    }
    fn step(&mut self, cmd: &MotorCommand, dt: Real) -> Result<StepReport> {
        (**self).step(cmd, dt)
    }
}
