#![doc = include_str!("../README.md")]
//!
//! # Modules
//!
//! - [`vec_env`]: the [`VecEnv`] trait that environments implement for the trainer.

pub mod vec_env;

pub use vec_env::{EnvError, ObsSpec, VecEnv, VecStep};
