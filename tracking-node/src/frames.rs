//! A folder of frames as the node's input: PNG files in name order, each frame stamped
//! by its index times the frame period (the format `tracking-bench make-sequence` writes).

use std::path::{Path, PathBuf};

use crate::error::{Error, Result};

/// The PNG files of `dir`, sorted by name: an error for a missing folder or one without
/// any.
pub fn list(dir: &Path) -> Result<Vec<PathBuf>> {
    let rd =
        std::fs::read_dir(dir).map_err(|e| Error::io(format!("reading {}", dir.display()), e))?;
    let mut v: Vec<PathBuf> = rd
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x.eq_ignore_ascii_case("png")))
        .collect();
    v.sort();
    if v.is_empty() {
        return Err(Error::Config(format!("no PNG frames in {}", dir.display())));
    }
    Ok(v)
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
