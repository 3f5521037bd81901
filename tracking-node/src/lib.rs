#![doc = include_str!("../README.md")]
//!
//! # Modules
//!
//! - [`node`]: the [`TrackingNode`] pipeline and its [`NodeConfig`];
//! - [`image`](mod@image) and [`preprocess`]: camera images in, the network's input out;
//! - [`history`]: the three frames the controllers see;
//! - [`limits`] and [`safety`]: the bounds on every command and the rules that hold;
//! - [`mavlink`] and [`autopilot`]: MAVLink 2 framing and the UDP link to PX4/ArduPilot;
//! - [`ros2`] (feature `ros2`): `sensor_msgs/Image` in, `geometry_msgs/Twist` out;
//! - [`sim`]: the node flying the simulator in closed loop;
//! - [`frames`]: a folder of PNG frames as input.

pub mod autopilot;
pub mod error;
pub mod frames;
pub mod history;
pub mod image;
pub mod limits;
pub mod mavlink;
pub mod node;
pub mod preprocess;
#[cfg(feature = "ros2")]
pub mod ros2;
pub mod safety;
pub mod sim;

pub use autopilot::{MavlinkConfig, MavlinkLink, VelocityFrame};
pub use error::{Error, Result};
pub use image::{Encoding, ImageRef};
pub use limits::{Command, Limiter, Limits};
pub use node::{Decision, NodeConfig, TrackingNode};
pub use preprocess::Preprocessor;
pub use safety::{Hold, Safety};
pub use sim::{NodeInSim, Presentation};
