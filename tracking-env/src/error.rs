//! The crate's error type.

/// Everything that can go wrong in `tracking-env`.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A scenario file is malformed; the message names the key.
    #[error("scenario {file}: {message}")]
    Scenario {
        /// The file.
        file: String,
        /// The parser's or validator's message.
        message: String,
    },
    /// An invalid setting.
    #[error("invalid setting {0}")]
    Config(String),
    /// An action holds NaN or has the wrong length.
    #[error("invalid action: {0}")]
    Action(String),
    /// The vehicle model failed.
    #[error(transparent)]
    Dynamics(#[from] quad_dynamics::Error),
    /// The low-level controller failed.
    #[error(transparent)]
    Control(#[from] quad_pid::Error),
    /// The target failed.
    #[error(transparent)]
    Walker(#[from] target_walker::Error),
    /// Rendering failed.
    #[error(transparent)]
    Render(#[from] cam_render::Error),
    /// Training failed (a NaN, a bad checkpoint, an environment error).
    #[error(transparent)]
    Training(#[from] ppo_aux::Error),
    /// The network failed (a bad checkpoint, a shape mismatch).
    #[error(transparent)]
    Policy(#[from] rl_policy::Error),
    /// Writing results failed.
    #[error("cannot write {path}: {message}")]
    Output {
        /// The file.
        path: String,
        /// The reason.
        message: String,
    },
}

/// Shorthand for results of this crate.
pub type Result<T, E = Error> = std::result::Result<T, E>;
