#![doc = include_str!("../README.md")]
//!
//! # Modules
//!
//! - [`spline`]: clamped B-splines;
//! - [`path`]: arc-length paths and random path generation;
//! - [`speed`]: speed profiles;
//! - [`appearance`]: body-part colours;
//! - [`body`]: the articulated body of posed primitives;
//! - [`walker`]: the [`TargetMotion`] trait and the [`Walker`].

pub mod appearance;
pub mod body;
pub mod error;
pub mod path;
pub mod speed;
pub mod spline;
pub mod walker;

pub use glam;

pub use appearance::{Appearance, BodyPart, Palette};
pub use body::{BodyConfig, PRIMITIVES, Primitive, Shape};
pub use error::{Error, Result};
pub use path::{HairpinPathConfig, Path, RandomPathConfig};
pub use speed::{SpeedProfile, SpeedState};
pub use spline::BSpline;
pub use walker::{PathSpec, TargetMotion, TargetState, Walker, WalkerConfig};
