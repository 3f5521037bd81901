//! [`FrameHistory`]: the last three preprocessed frames, kept the way the simulator keeps
//! them (at a start, or after a gap, the first frame fills all three and is kept as the
//! template).

use cam_render::Frame;
use tracking_env::Observation;

/// The three frames the network sees, oldest first, and the first since the history
/// started over.
#[derive(Debug, Clone)]
pub struct FrameHistory {
    frames: [Frame; 3],
    first: Frame,
    newest: usize,
    filled: bool,
}

impl FrameHistory {
    /// An empty history of `width x height` frames.
    pub fn new(width: u32, height: u32) -> Self {
        Self {
            frames: std::array::from_fn(|_| Frame::new(width, height)),
            first: Frame::new(width, height),
            newest: 2,
            filled: false,
        }
    }

    /// Whether a frame has been pushed since the last [`FrameHistory::clear`].
    pub fn is_filled(&self) -> bool {
        self.filled
    }

    /// Forgets every frame: the next push starts over.
    pub fn clear(&mut self) {
        self.filled = false;
    }

    /// Adds `frame` as the newest; into an empty history it goes three times and becomes
    /// the template (as the environment's first observation). Returns whether the history
    /// started over.
    pub fn push(&mut self, frame: &Frame) -> bool {
        if self.filled {
            self.newest = (self.newest + 1) % 3;
            self.frames[self.newest].clone_from(frame);
            false
        } else {
            for f in &mut self.frames {
                f.clone_from(frame);
            }
            self.first.clone_from(frame);
            self.newest = 2;
            self.filled = true;
            true
        }
    }

    /// The newest frame.
    pub fn newest(&self) -> &Frame {
        &self.frames[self.newest]
    }

    /// The three frames as the controllers see them, oldest first.
    pub fn observation(&self) -> Observation<'_> {
        let i = self.newest;
        Observation {
            frames: [
                &self.frames[(i + 1) % 3],
                &self.frames[(i + 2) % 3],
                &self.frames[i],
            ],
            first: &self.first,
        }
    }
}
