//! [`GroundFill`]: the ground of a frame painted one colour or turned grey, found from the
//! depth image.
//!
//! A pixel is ground when the point its depth puts in the world lies lower than
//! [`GroundFill::min_height`] above the ground plane, with the camera placed by the
//! attitude and altitude estimates (as the [`crate::DepthGuard`] does). What stands on the
//! ground (people, trunks, posts, boxes) and the sky keep their colours. The paper's network
//! reads RGB only; with a fill the ground's texture (grass, tiles of any colour) no longer
//! reaches it, and its colours cannot be taken for a person's clothes. With
//! [`GroundPaint::Luminance`] the ground keeps its brightness (its texture still moves
//! under the vehicle) and loses only its hue.

use cam_render::{CameraModel, CameraPose, Frame};
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

/// How [`GroundFill`] paints a ground pixel.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum GroundPaint {
    /// One colour, [`GroundFill::colour`], for every ground pixel.
    #[default]
    Flat,
    /// The pixel's own luma (ITU-R BT.601 weights) in all three channels: the ground's
    /// texture and shading stay, its colours go.
    Luminance,
}

/// Paints the ground of the frames a network reads with one colour, or turns it grey.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GroundFill {
    /// Points lower than this above the ground plane are ground, m. It also absorbs the
    /// error of keying older frames with the newest attitude (the rotation over two
    /// control steps).
    pub min_height: f32,
    /// Beyond this horizontal distance the height allowed grows in proportion (a small
    /// attitude error moves far ground points further up or down), m.
    pub near_range: f32,
    /// The colour the ground gets with [`GroundPaint::Flat`] (sRGB).
    pub colour: [u8; 3],
    /// How a ground pixel is painted.
    pub paint: GroundPaint,
}

impl Default for GroundFill {
    fn default() -> Self {
        Self {
            min_height: 0.3,
            near_range: 6.0,
            colour: [128, 128, 128],
            paint: GroundPaint::Flat,
        }
    }
}

impl GroundFill {
    /// Checks that the heights are finite and positive.
    pub fn validate(&self) -> Result<()> {
        if !(self.min_height.is_finite() && self.min_height > 0.0) {
            return Err(Error::Config(format!(
                "ground.min_height: must be > 0, got {}",
                self.min_height
            )));
        }
        if !(self.near_range.is_finite() && self.near_range > 0.0) {
            return Err(Error::Config(format!(
                "ground.near_range: must be > 0, got {}",
                self.near_range
            )));
        }
        Ok(())
    }

    /// Writes `frame`'s RGB into `out` (`width * height * 3` bytes) with its ground
    /// pixels painted, the camera at `pose` above the ground plane `z = 0`
    /// ([`crate::Sensors::camera_pose`]). Depths outside the camera's `(near, far)` (the
    /// sky) are kept.
    pub fn write(&self, camera: &CameraModel, pose: &CameraPose, frame: &Frame, out: &mut [u8]) {
        out.copy_from_slice(&frame.rgb);
        // The ray through (u, v) is affine in the pixel coordinates; only its vertical and
        // horizontal parts are needed.
        let (o, d00) = camera.pixel_ray(pose, 0.0, 0.0);
        let du = camera.pixel_ray(pose, 1.0, 0.0).1 - d00;
        let dv = camera.pixel_ray(pose, 0.0, 1.0).1 - d00;
        let (near, far) = (camera.config.near, camera.config.far);
        let w = frame.width as usize;
        for (y, row) in frame.depth.chunks_exact(w).enumerate() {
            let v = y as f32 + 0.5;
            for (x, &d) in row.iter().enumerate() {
                if !(d > near && d < far) {
                    continue;
                }
                let u = x as f32 + 0.5;
                let p = o + (d00 + du * u + dv * v) * d;
                // Below `min_height` a point is ground at any range (the allowed height
                // only grows); the range is needed for the few points above it.
                let ground = p.z < self.min_height
                    || p.z < self.min_height * (p.x.hypot(p.y) / self.near_range).max(1.0);
                if ground {
                    let px = &mut out[3 * (y * w + x)..3 * (y * w + x) + 3];
                    match self.paint {
                        GroundPaint::Flat => px.copy_from_slice(&self.colour),
                        GroundPaint::Luminance => px.fill(luma(px)),
                    }
                }
            }
        }
    }
}

/// BT.601 luma of an sRGB pixel, in integer arithmetic (weights 77, 150, 29 of 256).
fn luma(px: &[u8]) -> u8 {
    let y = 77 * u32::from(px[0]) + 150 * u32::from(px[1]) + 29 * u32::from(px[2]);
    // At most 255 * 256 + 128 before the shift: the result fits a byte.
    ((y + 128) >> 8) as u8
}
