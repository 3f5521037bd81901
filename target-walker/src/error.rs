//! The crate's error type.

/// Everything that can go wrong in `target-walker`.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A path needs at least two waypoints.
    #[error("a path needs at least 2 waypoints, got {0}")]
    TooFewWaypoints(usize),
    /// Two consecutive waypoints coincide (the path would have a cusp).
    #[error("waypoint {0} coincides with the next one")]
    DuplicateWaypoint(usize),
    /// A number is NaN or infinite.
    #[error("`{0}` is not finite")]
    NonFinite(String),
    /// A setting is out of range.
    #[error("invalid `{name}`: {reason}")]
    Invalid {
        /// The setting's name.
        name: String,
        /// Why it was rejected.
        reason: String,
    },
    /// A configuration file could not be parsed.
    #[error("cannot parse {what}: {message}")]
    Parse {
        /// What was parsed (a path or a format).
        what: String,
        /// The parser's message.
        message: String,
    },
    /// A file could not be read.
    #[error("cannot read {path}: {source}")]
    Io {
        /// The file.
        path: std::path::PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
}

/// Shorthand for results of this crate.
pub type Result<T, E = Error> = std::result::Result<T, E>;

pub(crate) fn invalid(name: &str, reason: impl Into<String>) -> Error {
    Error::Invalid {
        name: name.into(),
        reason: reason.into(),
    }
}
