//! The crate's error type.

use std::path::PathBuf;

/// Everything that can go wrong in `quad-dynamics`.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A vehicle parameter is out of its valid range (for example a non-positive mass, a
    /// singular or non-symmetric inertia tensor, or a speed limit with `min > max`).
    #[error("invalid parameter `{name}`: {reason}")]
    InvalidParameter {
        /// The parameter's name, as in the TOML file.
        name: String,
        /// Why it was rejected.
        reason: String,
    },
    /// A simulator setting is invalid (for example a non-positive substep).
    #[error("invalid simulation setting `{name}`: {reason}")]
    InvalidConfig {
        /// The setting's name.
        name: &'static str,
        /// Why it was rejected.
        reason: String,
    },
    /// A motor command holds a NaN or an infinite value. Usually an upstream controller
    /// diverged; finite out-of-range commands are clamped instead.
    #[error("motor command {index} is not finite ({value})")]
    NonFiniteCommand {
        /// Which rotor (0-based).
        index: usize,
        /// The offending value.
        value: f64,
    },
    /// A time step is not finite or not positive.
    #[error("time step must be finite and positive, got {0}")]
    InvalidTimeStep(f64),
    /// A state given to the simulator holds a NaN or an infinite value, or a zero quaternion.
    #[error("state is not valid: {0}")]
    InvalidState(String),
    /// A parameter or trajectory file could not be parsed.
    #[error("cannot parse {what}: {message}")]
    Parse {
        /// What was being parsed (a file path or a format name).
        what: String,
        /// The parser's message.
        message: String,
    },
    /// A file could not be read.
    #[error("cannot read {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
}

/// Shorthand for results of this crate.
pub type Result<T, E = Error> = std::result::Result<T, E>;
