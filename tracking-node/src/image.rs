//! [`ImageRef`]: a camera image as it arrives (a ROS 2 `sensor_msgs/msg/Image`, a decoded
//! file), checked before any pixel is read.

use crate::error::{Error, Result};

/// Pixel layouts the node reads, by their ROS 2 `encoding` strings.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Encoding {
    /// `rgb8`: red, green, blue, one byte each.
    Rgb8,
    /// `bgr8`: blue, green, red (OpenCV's order).
    Bgr8,
    /// `rgba8`: as `rgb8` with an alpha byte, ignored.
    Rgba8,
    /// `bgra8`: as `bgr8` with an alpha byte, ignored.
    Bgra8,
}

impl Encoding {
    /// Bytes per pixel.
    pub fn channels(self) -> usize {
        match self {
            Self::Rgb8 | Self::Bgr8 => 3,
            Self::Rgba8 | Self::Bgra8 => 4,
        }
    }

    /// The byte offsets of red, green and blue within a pixel.
    pub fn rgb_offsets(self) -> [usize; 3] {
        match self {
            Self::Rgb8 | Self::Rgba8 => [0, 1, 2],
            Self::Bgr8 | Self::Bgra8 => [2, 1, 0],
        }
    }

    /// The ROS 2 name (`rgb8`, ...).
    pub fn name(self) -> &'static str {
        match self {
            Self::Rgb8 => "rgb8",
            Self::Bgr8 => "bgr8",
            Self::Rgba8 => "rgba8",
            Self::Bgra8 => "bgra8",
        }
    }
}

impl std::str::FromStr for Encoding {
    type Err = Error;

    /// A ROS 2 encoding string; any other (`mono8`, `16UC1`, `yuv422`, ...) is an error
    /// naming the ones read.
    fn from_str(s: &str) -> Result<Self> {
        match s {
            "rgb8" => Ok(Self::Rgb8),
            "bgr8" => Ok(Self::Bgr8),
            "rgba8" => Ok(Self::Rgba8),
            "bgra8" => Ok(Self::Bgra8),
            _ => Err(Error::Image(format!(
                "encoding `{s}` is not read (one of rgb8, bgr8, rgba8, bgra8)"
            ))),
        }
    }
}

/// A borrowed camera image: `height` rows of `step` bytes, the first `width * channels` of
/// each holding pixels.
#[derive(Debug, Clone, Copy)]
pub struct ImageRef<'a> {
    /// Columns.
    pub width: u32,
    /// Rows.
    pub height: u32,
    /// Bytes from one row's start to the next's (at least `width * channels`).
    pub step: u32,
    /// The pixel layout.
    pub encoding: Encoding,
    /// The bytes, `step * height` of them at least.
    pub data: &'a [u8],
}

impl<'a> ImageRef<'a> {
    /// A tightly packed image (`step = width * channels`).
    pub fn packed(width: u32, height: u32, encoding: Encoding, data: &'a [u8]) -> Self {
        Self {
            width,
            height,
            step: width * encoding.channels() as u32,
            encoding,
            data,
        }
    }

    /// Checks the sizes against the buffer: a typed error for an empty image, a stride
    /// shorter than a row, or too few bytes.
    pub fn validate(&self) -> Result<()> {
        if self.width == 0 || self.height == 0 {
            return Err(Error::Image(format!(
                "{}x{} has no pixels",
                self.width, self.height
            )));
        }
        let row = self.width as u64 * self.encoding.channels() as u64;
        if (self.step as u64) < row {
            return Err(Error::Image(format!(
                "step {} is shorter than a row of {} {} pixels ({row} bytes)",
                self.step,
                self.width,
                self.encoding.name()
            )));
        }
        let need = self.step as u64 * (self.height as u64 - 1) + row;
        if (self.data.len() as u64) < need {
            return Err(Error::Image(format!(
                "{} bytes for {}x{} {} with step {} (needs {need})",
                self.data.len(),
                self.width,
                self.height,
                self.encoding.name(),
                self.step
            )));
        }
        Ok(())
    }
}
