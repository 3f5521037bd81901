//! The crate's error type.

/// Everything that can go wrong in `tracking-node`. A frame-level error (a bad image, a
/// stamp out of order) leaves the node's state as it was: the caller logs it and goes on.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// An invalid setting; the message names it.
    #[error("invalid setting {0}")]
    Config(String),
    /// An image the node cannot read (encoding, size, row stride, buffer length).
    #[error("bad image: {0}")]
    Image(String),
    /// A frame's stamp is not after the previous frame's (a duplicate or out of order).
    #[error("frame stamp {stamp} s is not after the previous one ({previous} s): frame dropped")]
    StampNotIncreasing {
        /// The new frame's stamp, s.
        stamp: f64,
        /// The last accepted frame's stamp, s.
        previous: f64,
    },
    /// A malformed MAVLink packet; the message says what is wrong with it.
    #[error("malformed MAVLink packet: {0}")]
    Mavlink(String),
    /// Reading or writing a file or socket failed.
    #[error("{what}: {source}")]
    Io {
        /// What was being done.
        what: String,
        /// The cause.
        source: std::io::Error,
    },
    /// The environment or a controller failed (a missing or damaged model among them).
    #[error(transparent)]
    Env(#[from] tracking_env::Error),
    /// The network failed.
    #[error(transparent)]
    Policy(#[from] rl_policy::Error),
    /// The ROS 2 middleware failed.
    #[error("ROS 2: {0}")]
    Ros2(String),
}

impl Error {
    pub(crate) fn io(what: impl Into<String>, source: std::io::Error) -> Self {
        Self::Io {
            what: what.into(),
            source,
        }
    }
}

impl From<candle_core::Error> for Error {
    fn from(e: candle_core::Error) -> Self {
        Self::Policy(rl_policy::Error::from(e))
    }
}

/// Shorthand for results of this crate.
pub type Result<T, E = Error> = std::result::Result<T, E>;
