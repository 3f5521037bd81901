//! The vehicle's state and the motor command.

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::math::{Quat, Real, UnitQuat, Vec3};
use crate::params::QuadParams;

/// Full rigid-body and motor state.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct State {
    /// Position of the centre of mass, world frame ENU, m.
    pub position: Vec3,
    /// Velocity of the centre of mass, world frame, m/s.
    pub velocity: Vec3,
    /// Attitude: the body-to-world rotation (body frame FLU).
    pub attitude: UnitQuat,
    /// Angular velocity of the body expressed in the body frame, rad/s.
    pub body_rates: Vec3,
    /// Actual rotor speeds, rad/s (integrated through the motor lag).
    pub rotor_speeds: [Real; 4],
}

impl Default for State {
    fn default() -> Self {
        Self {
            position: Vec3::zeros(),
            velocity: Vec3::zeros(),
            attitude: UnitQuat::identity(),
            body_rates: Vec3::zeros(),
            rotor_speeds: [0.0; 4],
        }
    }
}

impl State {
    /// A vehicle at rest at `position`, level, with its rotors spinning at hover speed.
    pub fn hover(params: &QuadParams, position: Vec3) -> Self {
        let w = params.hover_rotor_speed();
        Self {
            position,
            rotor_speeds: [w; 4],
            ..Self::default()
        }
    }

    /// Same as [`State::hover`] with a heading (yaw about world z, rad).
    pub fn hover_with_yaw(params: &QuadParams, position: Vec3, yaw: Real) -> Self {
        Self {
            attitude: UnitQuat::from_axis_angle(&Vec3::z_axis(), yaw),
            ..Self::hover(params, position)
        }
    }

    /// Checks that every component is finite and the quaternion is not degenerate.
    pub fn validate(&self) -> Result<()> {
        let q: &Quat = self.attitude.quaternion();
        let finite = self.position.iter().all(|v| v.is_finite())
            && self.velocity.iter().all(|v| v.is_finite())
            && self.body_rates.iter().all(|v| v.is_finite())
            && self.rotor_speeds.iter().all(|v| v.is_finite())
            && q.coords.iter().all(|v| v.is_finite());
        if !finite {
            return Err(Error::InvalidState("a component is NaN or infinite".into()));
        }
        if (q.norm() - 1.0).abs() > 1e-6 {
            return Err(Error::InvalidState(format!(
                "attitude quaternion has norm {}",
                q.norm()
            )));
        }
        Ok(())
    }

    /// Kinetic energy (translational plus rotational), J.
    pub fn kinetic_energy(&self, params: &QuadParams) -> Real {
        0.5 * params.mass * self.velocity.norm_squared()
            + 0.5 * self.body_rates.dot(&(params.inertia() * self.body_rates))
    }

    /// Angular momentum of the body about its centre of mass, world frame, kg m^2/s.
    pub fn angular_momentum_world(&self, params: &QuadParams) -> Vec3 {
        self.attitude * (params.inertia() * self.body_rates)
    }
}

/// A command of the four rotor speeds, rad/s, held constant over a step (zero-order hold).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct MotorCommand {
    /// Commanded rotor speeds, rad/s, in the order of [`QuadParams::rotors`].
    pub rotor_speeds: [Real; 4],
}

impl MotorCommand {
    /// A command from rotor speeds, rad/s.
    pub const fn new(rotor_speeds: [Real; 4]) -> Self {
        Self { rotor_speeds }
    }

    /// All four rotors at the same speed, rad/s.
    pub const fn uniform(speed: Real) -> Self {
        Self {
            rotor_speeds: [speed; 4],
        }
    }

    /// The hover command of a vehicle.
    pub fn hover(params: &QuadParams) -> Self {
        Self::uniform(params.hover_rotor_speed())
    }

    /// A command from normalised thrusts `u` in `[0, 1]` (0: `rotor_speed_min`, 1: full
    /// thrust), mapping linearly in thrust: `w = sqrt(w_min^2 + u (w_max^2 - w_min^2))`.
    /// Out-of-range values are clamped; a NaN is an error.
    pub fn from_normalized_thrust(params: &QuadParams, u: [Real; 4]) -> Result<Self> {
        let (lo, hi) = (
            params.rotor_speed_min.powi(2),
            params.rotor_speed_max.powi(2),
        );
        let mut w = [0.0; 4];
        for (i, (&ui, wi)) in u.iter().zip(w.iter_mut()).enumerate() {
            if !ui.is_finite() {
                return Err(Error::NonFiniteCommand {
                    index: i,
                    value: ui,
                });
            }
            *wi = (lo + ui.clamp(0.0, 1.0) * (hi - lo)).sqrt();
        }
        Ok(Self { rotor_speeds: w })
    }

    /// Validates (every value finite) and clamps to the vehicle's speed limits.
    pub fn clamped(&self, params: &QuadParams) -> Result<[Real; 4]> {
        let mut out = [0.0; 4];
        for (i, (&w, o)) in self.rotor_speeds.iter().zip(out.iter_mut()).enumerate() {
            if !w.is_finite() {
                return Err(Error::NonFiniteCommand { index: i, value: w });
            }
            *o = w.clamp(params.rotor_speed_min, params.rotor_speed_max);
        }
        Ok(out)
    }
}
