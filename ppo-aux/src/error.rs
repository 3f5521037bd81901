//! The crate's error type.

use crate::vec_env::EnvError;

/// What can stop training.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A configuration value is out of range.
    #[error("invalid config `{field}`: {message}")]
    InvalidConfig {
        /// The offending key.
        field: &'static str,
        /// Why.
        message: String,
    },
    /// The config file does not parse (or has unknown keys).
    #[error("config: {0}")]
    Config(String),
    /// The environment and the policy disagree on shapes.
    #[error("shape mismatch: {0}")]
    Shape(String),
    /// A loss or gradient became NaN or infinite; the last good checkpoint is kept.
    #[error(
        "non-finite {what} at iteration {iteration}; training stopped, last good checkpoint kept"
    )]
    NonFinite {
        /// Which quantity.
        what: String,
        /// Iteration it happened in.
        iteration: usize,
    },
    /// A checkpoint is missing, damaged or of another run.
    #[error("checkpoint: {0}")]
    Checkpoint(String),
    /// `--resume` with a configuration that differs from the checkpoint's.
    #[error(
        "{path}: the run's configuration differs from the checkpoint's ({}); resume with the checkpoint's settings or start a new run",
        fields.join("; ")
    )]
    ResumeConfig {
        /// The checkpoint.
        path: String,
        /// Each differing setting, with both values.
        fields: Vec<String>,
    },
    /// The environment failed.
    #[error(transparent)]
    Env(#[from] EnvError),
    /// The policy failed.
    #[error(transparent)]
    Policy(#[from] rl_policy::Error),
    /// A tensor operation failed.
    #[error("candle: {0}")]
    Candle(#[from] candle_core::Error),
    /// Writing metrics or checkpoints failed.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The error.
        source: std::io::Error,
    },
}

/// Result with this crate's [`Error`].
pub type Result<T> = std::result::Result<T, Error>;
