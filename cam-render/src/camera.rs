//! The pinhole camera model: intrinsics, mount on the body, world <-> pixel conversions.
//!
//! Camera frame: x right, y down, z forward (the optical axis). Pixel `(u, v)` has its
//! centre at `(i + 0.5, j + 0.5)` for column `i`, row `j`; `(0, 0)` is the top-left corner.
//! Depth is the distance along the optical axis (z in the camera frame), metres.

use glam::{Mat3, Quat, Vec3};
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

/// Intrinsics and mount of the onboard camera.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CameraConfig {
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
    /// Vertical field of view, degrees. 60 degrees keeps a 1.7 m person whole in view from
    /// 2 to 4 m at 2 m altitude with the camera pitched 30 degrees down.
    pub vfov_deg: f32,
    /// Mount pitch below the body's forward axis, degrees (the paper: 30).
    pub pitch_down_deg: f32,
    /// Camera centre on the body (FLU), m.
    pub offset: [f32; 3],
    /// Nearest rendered depth, m.
    pub near: f32,
    /// Farthest rendered depth, m; the sky reads this depth.
    pub far: f32,
    /// Samples per pixel along each axis (1: none; 2: 2x2 supersampling for anti-aliasing).
    pub supersample: u32,
    /// Which renderer draws the frames (see [`crate::renderer`]).
    pub backend: Backend,
}

/// The implementation behind a [`crate::Camera`] built by [`crate::renderer`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Backend {
    /// [`crate::CpuRenderer`]: the reference rasteriser, deterministic on every machine.
    #[default]
    Cpu,
    /// [`crate::WgpuRenderer`] (the `wgpu` feature; Vulkan or GL, a software adapter
    /// included): the same image to within anti-aliasing of edges.
    Wgpu,
}

impl Default for CameraConfig {
    fn default() -> Self {
        Self {
            width: 64,
            height: 64,
            vfov_deg: 60.0,
            pitch_down_deg: 30.0,
            offset: [0.1, 0.0, 0.0],
            near: 0.05,
            far: 100.0,
            supersample: 1,
            backend: Backend::Cpu,
        }
    }
}

impl CameraConfig {
    /// Checks the settings.
    pub fn validate(&self) -> Result<()> {
        let bad = |name, reason: String| Err(Error::Invalid { name, reason });
        if self.width == 0 || self.height == 0 || self.width > 4096 || self.height > 4096 {
            return bad(
                "camera.width/height",
                format!("must be in 1..=4096, got {}x{}", self.width, self.height),
            );
        }
        if !(self.vfov_deg.is_finite() && self.vfov_deg > 1.0 && self.vfov_deg < 170.0) {
            return bad(
                "camera.vfov_deg",
                format!("must be in (1, 170), got {}", self.vfov_deg),
            );
        }
        if !(self.pitch_down_deg.is_finite() && self.pitch_down_deg.abs() <= 90.0) {
            return bad(
                "camera.pitch_down_deg",
                format!("must be in [-90, 90], got {}", self.pitch_down_deg),
            );
        }
        if !self.offset.iter().all(|v| v.is_finite()) {
            return bad("camera.offset", "must be finite".into());
        }
        if !(self.near.is_finite()
            && self.near > 0.0
            && self.far.is_finite()
            && self.far > self.near)
        {
            return bad(
                "camera.near/far",
                format!("need 0 < near < far, got {} and {}", self.near, self.far),
            );
        }
        if !(1..=4).contains(&self.supersample) {
            return bad(
                "camera.supersample",
                format!("must be in 1..=4, got {}", self.supersample),
            );
        }
        Ok(())
    }
}

/// A camera's pose in the world: its centre and its camera-to-world rotation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CameraPose {
    /// Camera centre, world frame, m.
    pub position: Vec3,
    /// Camera-to-world rotation (columns: camera x right, y down, z forward in world axes).
    pub rotation: Mat3,
}

impl CameraPose {
    /// Checks that the pose is finite.
    pub fn validate(&self) -> Result<()> {
        if self.position.is_finite() && self.rotation.is_finite() {
            Ok(())
        } else {
            Err(Error::NonFinite("camera pose"))
        }
    }
}

/// The pinhole model of a [`CameraConfig`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CameraModel {
    /// The configuration.
    pub config: CameraConfig,
    /// Focal length, pixels.
    pub focal: f32,
    /// Principal point, pixels.
    pub center: [f32; 2],
    /// Camera-to-body rotation of the mount.
    pub mount: Mat3,
}

impl CameraModel {
    /// The model of a validated configuration.
    pub fn new(config: CameraConfig) -> Result<Self> {
        config.validate()?;
        let focal = 0.5 * config.height as f32 / (0.5 * config.vfov_deg.to_radians()).tan();
        let (s, c) = config.pitch_down_deg.to_radians().sin_cos();
        // Columns: camera x (right), y (down), z (forward) in body FLU axes.
        let mount = Mat3::from_cols(
            Vec3::new(0.0, -1.0, 0.0),
            Vec3::new(-s, 0.0, -c),
            Vec3::new(c, 0.0, -s),
        );
        Ok(Self {
            config,
            focal,
            center: [0.5 * config.width as f32, 0.5 * config.height as f32],
            mount,
        })
    }

    /// Horizontal field of view, degrees.
    pub fn hfov_deg(&self) -> f32 {
        2.0 * (0.5 * self.config.width as f32 / self.focal)
            .atan()
            .to_degrees()
    }

    /// The camera's pose for a body at `position` with body-to-world attitude `attitude`.
    pub fn pose(&self, position: Vec3, attitude: Quat) -> CameraPose {
        let body = Mat3::from_quat(attitude);
        CameraPose {
            position: position + body * Vec3::from(self.config.offset),
            rotation: body * self.mount,
        }
    }

    /// [`CameraModel::pose`] from f64 inputs (the dynamics' precision).
    pub fn pose_f64(&self, position: [f64; 3], attitude_wxyz: [f64; 4]) -> CameraPose {
        let [w, x, y, z] = attitude_wxyz.map(|v| v as f32);
        self.pose(
            Vec3::new(position[0] as f32, position[1] as f32, position[2] as f32),
            Quat::from_xyzw(x, y, z, w).normalize(),
        )
    }

    /// Projects a world point: pixel coordinates `(u, v)` and depth, or `None` behind the
    /// near plane. The pixel may lie outside the image.
    pub fn project(&self, pose: &CameraPose, world: Vec3) -> Option<(f32, f32, f32)> {
        let p = pose.rotation.transpose() * (world - pose.position);
        if p.z < self.config.near {
            return None;
        }
        Some((
            self.center[0] + self.focal * p.x / p.z,
            self.center[1] + self.focal * p.y / p.z,
            p.z,
        ))
    }

    /// The ray through pixel coordinates `(u, v)`: origin and direction scaled so that the
    /// ray parameter is the depth (`origin + depth * dir`).
    pub fn pixel_ray(&self, pose: &CameraPose, u: f32, v: f32) -> (Vec3, Vec3) {
        let d = Vec3::new(
            (u - self.center[0]) / self.focal,
            (v - self.center[1]) / self.focal,
            1.0,
        );
        (pose.position, pose.rotation * d)
    }

    /// The world point at pixel `(u, v)` and `depth`.
    pub fn unproject(&self, pose: &CameraPose, u: f32, v: f32, depth: f32) -> Vec3 {
        let (o, d) = self.pixel_ray(pose, u, v);
        o + d * depth
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_optical_axis_is_pitched_down() {
        let m = CameraModel::new(CameraConfig::default()).unwrap();
        let pose = m.pose(Vec3::new(0.0, 0.0, 2.0), Quat::IDENTITY);
        let fwd = pose.rotation * Vec3::Z;
        assert!((fwd.z + 0.5).abs() < 1e-6, "{fwd}");
        assert!(fwd.x > 0.8);
        // The principal point sees the axis; a point to the left projects left of centre.
        let (u, v, d) = m.project(&pose, pose.position + fwd * 3.0).unwrap();
        assert!((u - 32.0).abs() < 1e-4 && (v - 32.0).abs() < 1e-4 && (d - 3.0).abs() < 1e-5);
        let (u, _, _) = m
            .project(&pose, pose.position + fwd * 3.0 + Vec3::Y)
            .unwrap();
        assert!(u < 32.0);
        assert!((m.hfov_deg() - 60.0).abs() < 1e-3);
    }

    #[test]
    fn project_and_unproject_are_inverse() {
        let m = CameraModel::new(CameraConfig::default()).unwrap();
        let pose = m.pose(Vec3::new(1.0, 2.0, 2.0), Quat::from_rotation_z(0.7));
        let w = m.unproject(&pose, 10.5, 50.25, 3.5);
        let (u, v, d) = m.project(&pose, w).unwrap();
        assert!((u - 10.5).abs() < 1e-3 && (v - 50.25).abs() < 1e-3 && (d - 3.5).abs() < 1e-4);
    }

    #[test]
    fn bad_configs_are_rejected() {
        for c in [
            CameraConfig {
                width: 0,
                ..CameraConfig::default()
            },
            CameraConfig {
                vfov_deg: f32::NAN,
                ..CameraConfig::default()
            },
            CameraConfig {
                near: 1.0,
                far: 0.5,
                ..CameraConfig::default()
            },
            CameraConfig {
                supersample: 9,
                ..CameraConfig::default()
            },
        ] {
            assert!(CameraModel::new(c).is_err());
        }
    }
}
