//! [`Preprocessor`]: from a camera image of any size to the network's input, with the
//! geometry the model was trained for.
//!
//! The assumptions, which a deployment must meet (the node cannot correct them):
//!
//! - a pinhole camera with square pixels and its principal point at the image centre
//!   (a rectified image: `image_rect_color` in ROS 2 terms);
//! - mounted where the training camera was: looking forward, tilted down by the training
//!   camera's pitch (30 degrees in the paper), about 2 m above the ground in flight;
//! - a horizontal field of view at least as wide as the training camera's (60 degrees for
//!   the paper's 64x64 camera, whose pixels are square): the node crops the centre of the
//!   source image to the training field of view, then area-averages it to 64x64;
//! - sRGB colour; `bgr8` and `bgra8` are reordered to RGB, alpha is dropped.

use cam_render::{CameraConfig, Frame};

use crate::error::{Error, Result};
use crate::image::ImageRef;

/// For one output row or column: the first source index and the weight of each source
/// index from there on (a box filter with fractional edges).
#[derive(Debug, Clone, PartialEq)]
struct Taps {
    start: usize,
    weights: Vec<f32>,
}

/// The box filter from the source interval `[lo, lo + n * scale)` onto `n` outputs, on a
/// source of `size` samples (taps past its ends are dropped).
fn taps(lo: f64, scale: f64, n: usize, size: usize) -> Vec<Taps> {
    (0..n)
        .map(|i| {
            let a = lo + i as f64 * scale;
            let b = a + scale;
            let end = (b.ceil().max(1.0) as usize).min(size);
            let start = (a.floor().max(0.0) as usize).min(end - 1);
            let weights = (start..end)
                .map(|s| {
                    let cover = (b.min(s as f64 + 1.0) - a.max(s as f64)).max(0.0);
                    (cover / scale) as f32
                })
                .collect();
            Taps { start, weights }
        })
        .collect()
}

/// The column and row filters of one source size.
type Filters = ((u32, u32), Vec<Taps>, Vec<Taps>);

/// Crops and resamples camera images to the training camera's size and field of view.
#[derive(Debug, Clone)]
pub struct Preprocessor {
    out_w: usize,
    out_h: usize,
    model_hfov_deg: f64,
    source_hfov_deg: Option<f64>,
    /// The filters for the last source size seen.
    cached: Option<Filters>,
    row_buf: Vec<f32>,
}

impl Preprocessor {
    /// For a network trained on `camera`, fed by a camera of horizontal field of view
    /// `source_hfov_deg` (`None`: the source shows exactly the training field of view,
    /// so the image is only resized).
    pub fn new(camera: &CameraConfig, source_hfov_deg: Option<f64>) -> Result<Self> {
        camera
            .validate()
            .map_err(|e| Error::Config(format!("camera: {e}")))?;
        if let Some(f) = source_hfov_deg
            && !(f.is_finite() && f > 0.0 && f < 180.0)
        {
            return Err(Error::Config(format!(
                "source_hfov_deg = {f} (must be in (0, 180))"
            )));
        }
        let (w, h) = (camera.width as f64, camera.height as f64);
        let half_v = (camera.vfov_deg as f64).to_radians() / 2.0;
        let model_hfov_deg = 2.0 * (half_v.tan() * w / h).atan().to_degrees();
        if let Some(f) = source_hfov_deg
            && f + 1e-9 < model_hfov_deg
        {
            return Err(Error::Config(format!(
                "source_hfov_deg = {f} is narrower than the model's {model_hfov_deg:.2} degrees: \
                 the node cannot show the network what it was trained to see"
            )));
        }
        Ok(Self {
            out_w: camera.width as usize,
            out_h: camera.height as usize,
            model_hfov_deg,
            source_hfov_deg,
            cached: None,
            row_buf: Vec::new(),
        })
    }

    /// The training camera's horizontal field of view, degrees.
    pub fn model_hfov_deg(&self) -> f64 {
        self.model_hfov_deg
    }

    /// The source region used, `(x0, y0, width, height)` in source pixels (fractional).
    pub fn crop(&self, width: u32, height: u32) -> Result<[f64; 4]> {
        let (w, h) = (width as f64, height as f64);
        let cw = match self.source_hfov_deg {
            None => w,
            Some(f) => {
                w * (self.model_hfov_deg.to_radians() / 2.0).tan() / (f.to_radians() / 2.0).tan()
            }
        };
        let ch = cw * self.out_h as f64 / self.out_w as f64;
        if ch > h * (1.0 + 1e-9) {
            return Err(Error::Image(format!(
                "a {width}x{height} image is too short for the model's {}x{} aspect at this field of view \
                 (needs {ch:.1} rows)",
                self.out_w, self.out_h
            )));
        }
        Ok([(w - cw) / 2.0, (h - ch) / 2.0, cw, ch])
    }

    /// Writes `image`'s training view into `out`'s RGB (its other fields are left as they
    /// are). An image that cannot be read is an error and `out` is untouched.
    pub fn run(&mut self, image: &ImageRef<'_>, out: &mut Frame) -> Result<()> {
        image.validate()?;
        if out.width as usize != self.out_w || out.height as usize != self.out_h {
            return Err(Error::Config(format!(
                "output frame is {}x{}, the model's input {}x{}",
                out.width, out.height, self.out_w, self.out_h
            )));
        }
        let key = (image.width, image.height);
        let (_, cols, rows) = match self.cached.take() {
            Some(f) if f.0 == key => self.cached.insert(f),
            _ => {
                let [x0, y0, cw, ch] = self.crop(image.width, image.height)?;
                let size = |n: u32| n as usize;
                let cols = taps(x0, cw / self.out_w as f64, self.out_w, size(image.width));
                let rows = taps(y0, ch / self.out_h as f64, self.out_h, size(image.height));
                self.cached.insert((key, cols, rows))
            }
        };
        let ch = image.encoding.channels();
        let [ro, go, bo] = image.encoding.rgb_offsets();
        let step = image.step as usize;
        let w = image.width as usize;
        let row_buf = &mut self.row_buf;
        row_buf.resize(self.out_w * 3, 0.0);
        for (oy, ty) in rows.iter().enumerate() {
            row_buf.fill(0.0);
            for (k, &wy) in ty.weights.iter().enumerate() {
                let sy = ty.start + k;
                let src = &image.data[sy * step..sy * step + w * ch];
                for (ox, tx) in cols.iter().enumerate() {
                    let mut acc = [0.0f32; 3];
                    let px = &src[tx.start * ch..(tx.start + tx.weights.len()) * ch];
                    for (p, &wx) in px.chunks_exact(ch).zip(&tx.weights) {
                        acc[0] += wx * p[ro] as f32;
                        acc[1] += wx * p[go] as f32;
                        acc[2] += wx * p[bo] as f32;
                    }
                    for c in 0..3 {
                        row_buf[ox * 3 + c] += wy * acc[c];
                    }
                }
            }
            let dst = &mut out.rgb[oy * self.out_w * 3..(oy + 1) * self.out_w * 3];
            for (d, v) in dst.iter_mut().zip(row_buf.iter()) {
                *d = v.round().clamp(0.0, 255.0) as u8;
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::image::Encoding;

    #[test]
    fn taps_of_an_integer_factor_are_equal_weights() {
        let t = taps(0.0, 2.0, 3, 6);
        assert_eq!(t[1].start, 2);
        assert_eq!(t[1].weights, vec![0.5, 0.5]);
    }

    #[test]
    fn an_image_of_the_models_size_is_copied_exactly() {
        let cam = CameraConfig::default();
        let mut p = Preprocessor::new(&cam, None).unwrap();
        let data: Vec<u8> = (0..64 * 64 * 3).map(|i| (i * 7 % 251) as u8).collect();
        let mut out = Frame::new(64, 64);
        p.run(&ImageRef::packed(64, 64, Encoding::Rgb8, &data), &mut out)
            .unwrap();
        assert_eq!(out.rgb, data);
    }

    #[test]
    fn a_narrower_source_is_refused() {
        let cam = CameraConfig::default();
        assert!(matches!(
            Preprocessor::new(&cam, Some(40.0)),
            Err(Error::Config(_))
        ));
    }
}
