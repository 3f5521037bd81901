//! [`Tracker`]: a passive single-object tracker, with its image and box types.

use serde::{Deserialize, Serialize};

/// A borrowed RGB image, 3 bytes per pixel, row-major, top row first.
#[derive(Debug, Clone, Copy)]
pub struct ImageView<'a> {
    /// Width, pixels.
    pub width: usize,
    /// Height, pixels.
    pub height: usize,
    /// `width * height * 3` bytes.
    pub rgb: &'a [u8],
}

impl<'a> ImageView<'a> {
    /// A view, or `None` when the buffer does not hold `width * height * 3` bytes.
    pub fn new(width: usize, height: usize, rgb: &'a [u8]) -> Option<Self> {
        (width > 0 && height > 0 && rgb.len() == width * height * 3).then_some(Self {
            width,
            height,
            rgb,
        })
    }

    /// The pixel at `(x, y)` with coordinates clamped to the image (border replication).
    #[inline]
    pub fn pixel_clamped(&self, x: isize, y: isize) -> [u8; 3] {
        let x = x.clamp(0, self.width as isize - 1) as usize;
        let y = y.clamp(0, self.height as isize - 1) as usize;
        let i = (y * self.width + x) * 3;
        [self.rgb[i], self.rgb[i + 1], self.rgb[i + 2]]
    }
}

/// An axis-aligned box, pixels: top-left corner and size.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Rect {
    /// Left edge.
    pub x: f64,
    /// Top edge.
    pub y: f64,
    /// Width.
    pub w: f64,
    /// Height.
    pub h: f64,
}

impl Rect {
    /// A box from its corner and size.
    pub fn new(x: f64, y: f64, w: f64, h: f64) -> Self {
        Self { x, y, w, h }
    }

    /// Centre.
    pub fn center(&self) -> (f64, f64) {
        (self.x + 0.5 * self.w, self.y + 0.5 * self.h)
    }

    /// Intersection over union (0 when either box is empty).
    pub fn iou(&self, o: &Rect) -> f64 {
        let ix = (self.x + self.w).min(o.x + o.w) - self.x.max(o.x);
        let iy = (self.y + self.h).min(o.y + o.h) - self.y.max(o.y);
        let inter = ix.max(0.0) * iy.max(0.0);
        let union = self.w * self.h + o.w * o.h - inter;
        if union > 0.0 { inter / union } else { 0.0 }
    }

    /// Distance between the centres.
    pub fn center_error(&self, o: &Rect) -> f64 {
        let (a, b) = (self.center(), o.center());
        ((a.0 - b.0).powi(2) + (a.1 - b.1).powi(2)).sqrt()
    }

    /// Whether the box has a finite position and a positive finite size.
    pub fn is_valid(&self) -> bool {
        [self.x, self.y, self.w, self.h]
            .iter()
            .all(|v| v.is_finite())
            && self.w > 0.0
            && self.h > 0.0
    }
}

impl From<cam_render::BBox> for Rect {
    fn from(b: cam_render::BBox) -> Self {
        Rect::new(b.x as f64, b.y as f64, b.w as f64, b.h as f64)
    }
}

/// Why a tracker could not start.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TrackerError {
    /// The initial box is empty, non-finite or outside the image.
    #[error("invalid initial box {0:?} for a {1}x{2} image")]
    BadBox(Rect, usize, usize),
    /// No feature of the tracker's kind fits a box this small (width, height, pixels).
    #[error("a {0}x{1} box is too small for the tracker's features")]
    BoxTooSmall(usize, usize),
}

/// A passive single-object tracker: initialised with a box on one frame, it follows the
/// object through the next frames.
pub trait Tracker {
    /// Starts tracking the object in `bbox` of `frame`.
    fn init(&mut self, frame: ImageView<'_>, bbox: Rect) -> Result<(), TrackerError>;

    /// The object's box in the next frame and the tracker's confidence, or `None` when the
    /// tracker declares the object lost.
    fn update(&mut self, frame: ImageView<'_>) -> Option<(Rect, f64)>;

    /// A short name (`kcf`, `mil`).
    fn name(&self) -> &'static str;
}

/// Checks an initial box against an image.
pub(crate) fn check_box(frame: &ImageView<'_>, b: Rect) -> Result<(), TrackerError> {
    let inside =
        b.x + b.w > 0.0 && b.y + b.h > 0.0 && b.x < frame.width as f64 && b.y < frame.height as f64;
    if b.is_valid() && b.w >= 1.0 && b.h >= 1.0 && inside {
        Ok(())
    } else {
        Err(TrackerError::BadBox(b, frame.width, frame.height))
    }
}

impl<T: Tracker + ?Sized> Tracker for Box<T> {
    fn init(&mut self, frame: ImageView<'_>, bbox: Rect) -> Result<(), TrackerError> {
        (**self).init(frame, bbox)
    }
    fn update(&mut self, frame: ImageView<'_>) -> Option<(Rect, f64)> {
        (**self).update(frame)
    }
    fn name(&self) -> &'static str {
        (**self).name()
    }
}

impl<T: Tracker + ?Sized> Tracker for &mut T {
    fn init(&mut self, frame: ImageView<'_>, bbox: Rect) -> Result<(), TrackerError> {
        (**self).init(frame, bbox)
    }
    fn update(&mut self, frame: ImageView<'_>) -> Option<(Rect, f64)> {
        (**self).update(frame)
    }
    fn name(&self) -> &'static str {
        (**self).name()
    }
}
