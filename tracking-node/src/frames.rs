//! A folder of frames as the node's input: PNG files in natural name order, each frame stamped
//! by its index times the frame period (the format `tracking-bench make-sequence` writes).

use std::path::{Path, PathBuf};

use crate::error::{Error, Result};

/// The PNG files of `dir` in natural order of their names (`f_2` before `f_10`, as
/// `tracking-bench track` reads them): an error for a missing folder or one without any.
pub fn list(dir: &Path) -> Result<Vec<PathBuf>> {
    Ok(tracking_baselines::sequence::png_files(dir)?)
}

/// A frame file decoded to RGB: `(width, height, bytes)`; a typed error for a file that is
/// not a readable image.
pub fn read_rgb(path: &Path) -> Result<(u32, u32, Vec<u8>)> {
    let img = image::open(path)
        .map_err(|e| Error::Image(format!("{}: {e}", path.display())))?
        .to_rgb8();
    let (w, h) = img.dimensions();
    Ok((w, h, img.into_raw()))
}
