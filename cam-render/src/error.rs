//! The crate's error type.

/// Everything that can go wrong in `cam-render`.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A camera or scene setting is out of range.
    #[error("invalid `{name}`: {reason}")]
    Invalid {
        /// The setting.
        name: &'static str,
        /// Why it was rejected.
        reason: String,
    },
    /// A frame's size does not match the camera's resolution.
    #[error("frame is {got_w}x{got_h}, the camera renders {want_w}x{want_h}")]
    FrameSize {
        /// The frame's width.
        got_w: u32,
        /// The frame's height.
        got_h: u32,
        /// The camera's width.
        want_w: u32,
        /// The camera's height.
        want_h: u32,
    },
    /// A pose or primitive holds a NaN or an infinite value.
    #[error("`{0}` is not finite")]
    NonFinite(&'static str),
    /// The requested backend is not compiled in (for example `WgpuRenderer` without the
    /// `wgpu` cargo feature).
    #[error("backend unavailable: {0}")]
    BackendUnavailable(&'static str),
    /// The GPU backend failed: no adapter, device lost, readback failed.
    #[error("GPU backend: {0}")]
    Gpu(String),
    /// Writing an image failed.
    #[error("cannot write {path}: {message}")]
    Image {
        /// The file.
        path: std::path::PathBuf,
        /// The encoder's or the file system's message.
        message: String,
    },
}

/// Shorthand for results of this crate.
pub type Result<T, E = Error> = std::result::Result<T, E>;
