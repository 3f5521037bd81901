#![doc = include_str!("../README.md")]
//!
//! # Modules
//!
//! - [`camera`]: the pinhole model and its mount on the body;
//! - [`scene`]: primitives, ground, sky and light;
//! - [`frame`]: the rendered frame and PNG export;
//! - [`cpu`]: the CPU ray caster;
//! - [`gpu`]: the wgpu backend (feature `wgpu`), batched;
//! - [`texture`]: the mipmapped ground texture.

pub mod camera;
pub mod cpu;
pub mod effects;
pub mod error;
pub mod frame;
pub mod gpu;
pub mod scene;
pub mod texture;

pub use glam;

pub use camera::{Backend, CameraConfig, CameraModel, CameraPose};
pub use cpu::CpuRenderer;
pub use effects::Effects;
pub use error::{Error, Result};
pub use frame::{BBox, Frame};
pub use gpu::WgpuRenderer;
pub use scene::{GroundTexture, Light, Primitive, Scene, Shape, Sky};

/// The camera `config.backend` names, boxed: [`CpuRenderer`] or [`WgpuRenderer`] (an
/// error without the `wgpu` feature or without an adapter).
pub fn renderer(config: CameraConfig, ground: GroundTexture) -> Result<Box<dyn Camera + Send>> {
    Ok(match config.backend {
        Backend::Cpu => Box::new(CpuRenderer::new(config, ground)?),
        Backend::Wgpu => Box::new(WgpuRenderer::new(config, ground)?),
    })
}

/// A camera that renders a [`Scene`] into a reusable [`Frame`].
pub trait Camera {
    /// The camera model (intrinsics and mount).
    fn model(&self) -> &CameraModel;

    /// Renders `scene` from `pose` into `frame` (whose size must match the model's), filling
    /// RGB, mask, depth and the target's statistics.
    fn render(&mut self, scene: &Scene, pose: &CameraPose, frame: &mut Frame) -> Result<()>;

    /// A frame of the right size.
    fn new_frame(&self) -> Frame {
        Frame::new(self.model().config.width, self.model().config.height)
    }

    /// Replaces the ground texture (per-episode lighting and ground randomisation). A
    /// camera of your own that draws a fixed ground says so with an error.
    fn set_ground(&mut self, ground: GroundTexture) -> Result<()> {
        let _ = ground;
        Err(Error::Invalid {
            name: "ground",
            reason: "this camera cannot change its ground texture".into(),
        })
    }
}

impl<T: Camera + ?Sized> Camera for &mut T {
    fn model(&self) -> &CameraModel {
        (**self).model()
    }
    fn render(&mut self, scene: &Scene, pose: &CameraPose, frame: &mut Frame) -> Result<()> {
        (**self).render(scene, pose, frame)
    }
    fn new_frame(&self) -> Frame {
        (**self).new_frame()
    }
    fn set_ground(&mut self, ground: GroundTexture) -> Result<()> {
        (**self).set_ground(ground)
    }
}

impl<T: Camera + ?Sized> Camera for Box<T> {
    fn model(&self) -> &CameraModel {
        (**self).model()
    }
    fn render(&mut self, scene: &Scene, pose: &CameraPose, frame: &mut Frame) -> Result<()> {
        (**self).render(scene, pose, frame)
    }
    fn new_frame(&self) -> Frame {
        (**self).new_frame()
    }
    fn set_ground(&mut self, ground: GroundTexture) -> Result<()> {
        (**self).set_ground(ground)
    }
}
