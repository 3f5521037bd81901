//! Replay of reference trajectories recorded with RotorPy, for validation.
//!
//! The file format is that of `rotorpy_reference_traj.json`: an `initial_state`, the
//! sampling period `dt_s`, the `aero` flag and `samples`, each with the motor command held
//! over the interval that ends at the sample (`cmd_motor_speeds`, `null` for the first) and
//! the state after it (`x`, `v`, `q_xyzw` scalar-last body-to-world, `w_body`,
//! `rotor_speeds`).

use std::path::Path;

use serde::Deserialize;

use crate::dynamics::Dynamics;
use crate::error::{Error, Result};
use crate::math::{Quat, Real, UnitQuat, Vec3};
use crate::params::QuadParams;
use crate::quadrotor::{GroundContact, Quadrotor, SimConfig};
use crate::state::{MotorCommand, State};

/// A state as written in the reference file.
#[derive(Debug, Clone, Deserialize)]
pub struct RefState {
    /// Position, m.
    pub x: [Real; 3],
    /// Velocity, m/s.
    pub v: [Real; 3],
    /// Attitude quaternion, scalar last.
    pub q_xyzw: [Real; 4],
    /// Body rates, rad/s.
    pub w_body: [Real; 3],
    /// Rotor speeds, rad/s.
    pub rotor_speeds: [Real; 4],
}

impl RefState {
    /// Converts to a simulator state (the quaternion is normalised).
    pub fn to_state(&self) -> State {
        let [qx, qy, qz, qw] = self.q_xyzw;
        State {
            position: Vec3::from(self.x),
            velocity: Vec3::from(self.v),
            attitude: UnitQuat::new_normalize(Quat::new(qw, qx, qy, qz)),
            body_rates: Vec3::from(self.w_body),
            rotor_speeds: self.rotor_speeds,
        }
    }
}

/// One sample of the reference.
#[derive(Debug, Clone, Deserialize)]
pub struct RefSample {
    /// Time, s.
    pub t: Real,
    /// The rotor-speed command held over the interval that ends here (`None` at t = 0).
    pub cmd_motor_speeds: Option<[Real; 4]>,
    /// The state at `t`.
    #[serde(flatten)]
    pub state: RefState,
}

/// A reference trajectory file.
#[derive(Debug, Clone, Deserialize)]
pub struct ReferenceTrajectory {
    /// Sampling period, s.
    pub dt_s: Real,
    /// Whether the aerodynamic model was on when the reference was recorded.
    pub aero: bool,
    /// The state at t = 0.
    pub initial_state: RefState,
    /// The samples, the first one at t = 0.
    pub samples: Vec<RefSample>,
}

/// The result of a replay.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReplayErrors {
    /// Largest position error over the run, m.
    pub max_pos_err_m: Real,
    /// Largest attitude error (angle of the relative rotation) over the run, rad.
    pub max_att_err_rad: Real,
    /// Largest body-rate error, rad/s.
    pub max_rate_err_rad_s: Real,
    /// Largest rotor-speed error, rad/s.
    pub max_rotor_err_rad_s: Real,
    /// Number of samples compared.
    pub samples: usize,
}

impl ReferenceTrajectory {
    /// Parses a reference from JSON text.
    pub fn from_json_str(text: &str) -> Result<Self> {
        let t: Self = serde_json::from_str(text).map_err(|e| Error::Parse {
            what: "reference trajectory (JSON)".into(),
            message: e.to_string(),
        })?;
        if !(t.dt_s.is_finite() && t.dt_s > 0.0) {
            return Err(Error::Parse {
                what: "reference trajectory".into(),
                message: format!("dt_s must be positive, got {}", t.dt_s),
            });
        }
        if t.samples.is_empty() {
            return Err(Error::Parse {
                what: "reference trajectory".into(),
                message: "no samples".into(),
            });
        }
        Ok(t)
    }

    /// Reads a reference file.
    pub fn from_path(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|source| Error::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Self::from_json_str(&text).map_err(|e| match e {
            Error::Parse { message, .. } => Error::Parse {
                what: path.display().to_string(),
                message,
            },
            other => other,
        })
    }

    /// Replays the command sequence on `params` with integration substep `substep` (ground
    /// off, aerodynamics as the file says) and compares every sample.
    pub fn replay(&self, params: &QuadParams, substep: Real) -> Result<ReplayErrors> {
        let config = SimConfig {
            substep,
            aero: self.aero,
            ground: GroundContact {
                enabled: false,
                ..GroundContact::default()
            },
            ..SimConfig::default()
        };
        let mut quad = Quadrotor::new(params.clone(), config)?;
        quad.reset(self.initial_state.to_state())?;
        let mut e = ReplayErrors {
            max_pos_err_m: 0.0,
            max_att_err_rad: 0.0,
            max_rate_err_rad_s: 0.0,
            max_rotor_err_rad_s: 0.0,
            samples: 0,
        };
        for sample in &self.samples {
            if let Some(cmd) = sample.cmd_motor_speeds {
                quad.step(&MotorCommand::new(cmd), self.dt_s)?;
            }
            let r = sample.state.to_state();
            let s = quad.state();
            e.max_pos_err_m = e.max_pos_err_m.max((s.position - r.position).norm());
            e.max_att_err_rad = e.max_att_err_rad.max(s.attitude.angle_to(&r.attitude));
            e.max_rate_err_rad_s = e
                .max_rate_err_rad_s
                .max((s.body_rates - r.body_rates).norm());
            for i in 0..4 {
                e.max_rotor_err_rad_s = e
                    .max_rotor_err_rad_s
                    .max((s.rotor_speeds[i] - r.rotor_speeds[i]).abs());
            }
            e.samples += 1;
        }
        Ok(e)
    }
}
