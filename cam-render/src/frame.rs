//! [`Frame`]: the rendered RGB image, target mask and depth, and PNG export.

use std::path::Path;

use crate::error::{Error, Result};

/// A pixel-aligned box: top-left corner and size, pixels.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct BBox {
    /// Left column.
    pub x: u32,
    /// Top row.
    pub y: u32,
    /// Width.
    pub w: u32,
    /// Height.
    pub h: u32,
}

impl BBox {
    /// Centre, pixels.
    pub fn center(&self) -> (f32, f32) {
        (
            self.x as f32 + 0.5 * self.w as f32,
            self.y as f32 + 0.5 * self.h as f32,
        )
    }

    /// Intersection over union with another box.
    pub fn iou(&self, other: &BBox) -> f32 {
        let x0 = self.x.max(other.x);
        let y0 = self.y.max(other.y);
        let x1 = (self.x + self.w).min(other.x + other.w);
        let y1 = (self.y + self.h).min(other.y + other.h);
        let inter = x1.saturating_sub(x0) as f32 * y1.saturating_sub(y0) as f32;
        let union = (self.w * self.h + other.w * other.h) as f32 - inter;
        if union > 0.0 { inter / union } else { 0.0 }
    }
}

/// One rendered frame. Buffers are row-major, top row first; reuse a frame across renders
/// to allocate nothing per frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Frame {
    /// Width, pixels.
    pub width: u32,
    /// Height, pixels.
    pub height: u32,
    /// sRGB colour, 3 bytes per pixel.
    pub rgb: Vec<u8>,
    /// 1 where the target is the nearest surface, 0 elsewhere.
    pub mask: Vec<u8>,
    /// Depth along the optical axis, m (the camera's `far` for the sky).
    pub depth: Vec<f32>,
    /// The target's pixel bounding box, if any pixel shows it.
    pub bbox: Option<BBox>,
    /// Number of target pixels.
    pub target_pixels: u32,
    /// Number of pixels the target would cover with every other primitive removed (its
    /// projected, unoccluded size: `1 - target_pixels / unoccluded_pixels` is the share
    /// hidden by occluders).
    pub unoccluded_pixels: u32,
}

impl Frame {
    /// A blank frame.
    pub fn new(width: u32, height: u32) -> Self {
        let n = (width * height) as usize;
        Self {
            width,
            height,
            rgb: vec![0; 3 * n],
            mask: vec![0; n],
            depth: vec![0.0; n],
            bbox: None,
            target_pixels: 0,
            unoccluded_pixels: 0,
        }
    }

    /// Recomputes [`Frame::bbox`] and [`Frame::target_pixels`] from the mask.
    pub fn update_target_stats(&mut self) {
        let (w, h) = (self.width as usize, self.height as usize);
        self.update_target_stats_in(Some((0, w - 1, 0, h - 1)));
    }

    /// [`Frame::update_target_stats`] knowing that the mask is zero outside the inclusive
    /// rectangle `(i0, i1, j0, j1)` (`None`: everywhere).
    pub(crate) fn update_target_stats_in(&mut self, rect: Option<(usize, usize, usize, usize)>) {
        let w = self.width as usize;
        let (mut x0, mut y0, mut x1, mut y1) = (usize::MAX, usize::MAX, 0, 0);
        let mut count = 0u32;
        let Some((i0, i1, j0, j1)) = rect else {
            self.target_pixels = 0;
            self.bbox = None;
            return;
        };
        for y in j0..=j1 {
            let row = &self.mask[y * w + i0..=y * w + i1];
            if let Some(first) = row.iter().position(|&m| m != 0) {
                let first = first + i0;
                let last = i1 - row.iter().rev().position(|&m| m != 0).unwrap_or(0);
                count += row.iter().map(|&m| m as u32).sum::<u32>();
                x0 = x0.min(first);
                x1 = x1.max(last);
                y0 = y0.min(y);
                y1 = y;
            }
        }
        self.target_pixels = count;
        self.bbox = (count > 0).then(|| BBox {
            x: x0 as u32,
            y: y0 as u32,
            w: (x1 - x0 + 1) as u32,
            h: (y1 - y0 + 1) as u32,
        });
    }

    /// The target's mean and minimum depth, m.
    pub fn target_depth(&self) -> Option<(f32, f32)> {
        let mut sum = 0.0;
        let mut min = f32::INFINITY;
        let mut n = 0;
        for (m, d) in self.mask.iter().zip(&self.depth) {
            if *m != 0 {
                sum += *d;
                min = min.min(*d);
                n += 1;
            }
        }
        (n > 0).then(|| (sum / n as f32, min))
    }

    /// Writes the RGB image as PNG.
    pub fn save_rgb_png(&self, path: impl AsRef<Path>) -> Result<()> {
        save(path.as_ref(), self.width, self.height, self.rgb.clone())
    }

    /// Writes a contact sheet `RGB | mask | depth` (depth in grey, near is bright, up to
    /// `max_depth` metres), upscaled by `scale`, as PNG.
    pub fn save_contact_sheet(
        &self,
        path: impl AsRef<Path>,
        max_depth: f32,
        scale: u32,
    ) -> Result<()> {
        let (w, h, s) = (self.width, self.height, scale.max(1));
        let (cw, ch) = (3 * w * s, h * s);
        let mut out = vec![0u8; (3 * cw * ch) as usize];
        for y in 0..ch {
            for x in 0..cw {
                let panel = x / (w * s);
                let (px, py) = ((x % (w * s)) / s, y / s);
                let i = (py * w + px) as usize;
                let c = match panel {
                    0 => [self.rgb[3 * i], self.rgb[3 * i + 1], self.rgb[3 * i + 2]],
                    1 => [self.mask[i] * 255; 3],
                    _ => {
                        let v = (255.0 * (1.0 - (self.depth[i] / max_depth).clamp(0.0, 1.0))) as u8;
                        [v; 3]
                    }
                };
                let o = 3 * (y * cw + x) as usize;
                out[o..o + 3].copy_from_slice(&c);
            }
        }
        save(path.as_ref(), cw, ch, out)
    }
}

fn save(path: &Path, w: u32, h: u32, data: Vec<u8>) -> Result<()> {
    let err = |message: String| Error::Image {
        path: path.to_path_buf(),
        message,
    };
    let img = image::RgbImage::from_raw(w, h, data)
        .ok_or_else(|| err("buffer size does not match".into()))?;
    img.save(path).map_err(|e| err(e.to_string()))
}
