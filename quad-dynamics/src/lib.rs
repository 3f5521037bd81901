#![doc = include_str!("../README.md")]
//!
//! # Modules
//!
//! - [`params`]: vehicle parameters, presets and loaders;
//! - [`state`]: the state and the motor command;
//! - [`dynamics`]: the [`Dynamics`] trait;
//! - [`quadrotor`]: the rigid-body model and its integrator;
//! - [`sensors`]: IMU and downward range sensor;
//! - [`reference`](mod@reference): replay of RotorPy trajectory files.

pub mod dynamics;
pub mod error;
pub mod math;
pub mod params;
pub mod quadrotor;
pub mod reference;
pub mod sensors;
pub mod state;
#[cfg(feature = "testing")]
pub mod testing;

pub use nalgebra;
pub use parry3d_f64 as parry3d;

pub use dynamics::{Dynamics, StepReport};
pub use error::{Error, Result};
pub use params::{AeroParams, QuadParams, Rotor};
pub use quadrotor::{GroundContact, Integrator, Quadrotor, SimConfig, StateDerivative};
pub use state::{MotorCommand, State};

/// The most used items in one import.
pub mod prelude {
    pub use crate::dynamics::{Dynamics, StepReport};
    pub use crate::math::{Real, UnitQuat, Vec3};
    pub use crate::params::QuadParams;
    pub use crate::quadrotor::{Quadrotor, SimConfig};
    pub use crate::sensors::{Imu, ImuConfig, RangeScene, RangeSensor, RangeSensorConfig};
    pub use crate::state::{MotorCommand, State};
}
