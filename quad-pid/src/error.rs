//! The crate's error type.

/// Everything that can go wrong in `quad-pid`.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A gain or limit is invalid (negative, NaN, or `min >= max`).
    #[error("invalid gain `{name}`: {reason}")]
    InvalidGain {
        /// The gain's name.
        name: String,
        /// Why it was rejected.
        reason: String,
    },
    /// A setpoint holds a NaN or an infinite value; usually an upstream policy diverged.
    #[error("setpoint `{field}` is not finite ({value})")]
    NonFiniteSetpoint {
        /// The field.
        field: &'static str,
        /// The offending value.
        value: f64,
    },
    /// The state estimate holds a NaN or an infinite value.
    #[error("state estimate `{field}` is not finite")]
    NonFiniteEstimate {
        /// The field.
        field: &'static str,
    },
    /// The time step is not finite and positive.
    #[error("time step must be finite and positive, got {0}")]
    InvalidTimeStep(f64),
    /// A gains file could not be parsed.
    #[error("cannot parse gains: {0}")]
    Parse(String),
    /// An error from the vehicle model (for example invalid parameters).
    #[error(transparent)]
    Dynamics(#[from] quad_dynamics::Error),
}

/// Shorthand for results of this crate.
pub type Result<T, E = Error> = std::result::Result<T, E>;
