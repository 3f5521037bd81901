//! Onboard sensors: an IMU ([`Imu`]) and a downward range sensor ([`RangeSensor`]).
//!
//! Sensors take an explicit seed; the same seed and the same sequence of states give the
//! same readings bit for bit.

mod imu;
mod range;

pub use imu::{Imu, ImuConfig, ImuReading};
pub use range::{RangeScene, RangeSensor, RangeSensorConfig};
