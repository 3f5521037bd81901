//! The [`Controller`] trait and the high-level [`Setpoint`] it tracks.

use quad_dynamics::MotorCommand;
use quad_dynamics::math::Real;
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::estimate::StateEstimate;

/// The command of the high level (the paper's Eq. 21 output) plus the altitude to hold.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Setpoint {
    /// Forward speed along the heading, V_fb, m/s.
    pub forward_speed: Real,
    /// Lateral speed (to the left), m/s. The paper's framework keeps it at 0.
    pub lateral_speed: Real,
    /// Yaw rate about world z, V_yaw, rad/s; positive turns left.
    pub yaw_rate: Real,
    /// Altitude above the ground, m.
    pub altitude: Real,
}

impl Default for Setpoint {
    /// Hover at the paper's 2 m.
    fn default() -> Self {
        Self {
            forward_speed: 0.0,
            lateral_speed: 0.0,
            yaw_rate: 0.0,
            altitude: 2.0,
        }
    }
}

impl Setpoint {
    /// A setpoint from the paper's two commands at 2 m altitude.
    pub fn new(forward_speed: Real, yaw_rate: Real) -> Self {
        Self {
            forward_speed,
            yaw_rate,
            ..Self::default()
        }
    }

    /// Checks that every field is finite.
    pub fn validate(&self) -> Result<()> {
        for (field, value) in [
            ("forward_speed", self.forward_speed),
            ("lateral_speed", self.lateral_speed),
            ("yaw_rate", self.yaw_rate),
            ("altitude", self.altitude),
        ] {
            if !value.is_finite() {
                return Err(Error::NonFiniteSetpoint { field, value });
            }
        }
        Ok(())
    }
}

/// A low-level controller: from a state estimate and a setpoint to rotor-speed commands.
pub trait Controller {
    /// One control update over `dt` seconds. A non-finite setpoint, estimate or `dt` is a
    /// typed error and leaves the controller's state unchanged.
    fn update(
        &mut self,
        estimate: &StateEstimate,
        setpoint: &Setpoint,
        dt: Real,
    ) -> Result<MotorCommand>;

    /// Forgets integrators and filters (call at episode start).
    fn reset(&mut self);
}

impl<T: Controller + ?Sized> Controller for &mut T {
    fn update(
        &mut self,
        estimate: &StateEstimate,
        setpoint: &Setpoint,
        dt: Real,
    ) -> Result<MotorCommand> {
        (**self).update(estimate, setpoint, dt)
    }
    fn reset(&mut self) {
        (**self).reset()
    }
}

impl<T: Controller + ?Sized> Controller for Box<T> {
    fn update(
        &mut self,
        estimate: &StateEstimate,
        setpoint: &Setpoint,
        dt: Real,
    ) -> Result<MotorCommand> {
        (**self).update(estimate, setpoint, dt)
    }
    fn reset(&mut self) {
        (**self).reset()
    }
}
