//! The wgpu backend: the CPU backend's ray caster as a compute shader, rendering a batch of
//! cameras in one submission into one atlas buffer with one readback.
//!
//! Without the `wgpu` cargo feature, [`WgpuRenderer::new`] returns
//! [`Error::BackendUnavailable`](crate::Error::BackendUnavailable).

#[cfg(feature = "wgpu")]
mod imp;

#[cfg(feature = "wgpu")]
pub use imp::WgpuRenderer;

#[cfg(not(feature = "wgpu"))]
mod unavailable {
    use crate::Camera;
    use crate::camera::{CameraConfig, CameraModel, CameraPose};
    use crate::error::{Error, Result};
    use crate::frame::Frame;
    use crate::scene::{GroundTexture, Scene};

    /// The GPU backend; this build has no `wgpu` feature, so it cannot be constructed.
    #[derive(Debug)]
    pub struct WgpuRenderer {
        model: CameraModel,
    }

    impl WgpuRenderer {
        /// Always [`Error::BackendUnavailable`]: rebuild with `--features wgpu`.
        pub fn new(_config: CameraConfig, _ground: GroundTexture) -> Result<Self> {
            Err(Error::BackendUnavailable(
                "cam-render was compiled without the `wgpu` feature",
            ))
        }

        /// Never reached (the renderer cannot be built without the feature).
        pub fn render_batch(
            &mut self,
            _views: &[(&Scene, CameraPose)],
            _frames: &mut [Frame],
        ) -> Result<()> {
            Err(Error::BackendUnavailable(
                "cam-render was compiled without the `wgpu` feature",
            ))
        }
    }

    impl Camera for WgpuRenderer {
        fn model(&self) -> &CameraModel {
            &self.model
        }
        fn render(&mut self, _scene: &Scene, _pose: &CameraPose, _frame: &mut Frame) -> Result<()> {
            Err(Error::BackendUnavailable(
                "cam-render was compiled without the `wgpu` feature",
            ))
        }
    }
}

#[cfg(not(feature = "wgpu"))]
pub use unavailable::WgpuRenderer;
