//! [`Parts`]: the four swappable parts a [`TrackingEnv`](crate::TrackingEnv) composes (the
//! vehicle's dynamics, its low-level controller, the target's motion, the camera), and the
//! glue that turns a posed person into render primitives.

use cam_render::glam::{DVec3, Mat3};
use cam_render::{Camera, GroundTexture, Primitive, Shape};
use quad_dynamics::{Dynamics, QuadParams, Quadrotor, SimConfig};
use quad_pid::{CascadedController, Controller};
use target_walker::{TargetMotion, Walker};

use crate::error::Result;
use crate::scenario::Scenario;

/// The parts of an environment, boxed so that any implementation of each trait plugs in.
/// [`Parts::paper`] builds the paper's (the common case: [`TrackingEnv::new`]).
///
/// [`TrackingEnv::new`]: crate::TrackingEnv::new
pub struct Parts {
    /// The vehicle (the paper: the rigid-body quadrotor of `quad-dynamics`).
    pub dynamics: Box<dyn Dynamics + Send>,
    /// The low-level controller that flies the speed commands (the paper: the cascaded
    /// PID of `quad-pid`); unused in motor mode.
    pub controller: Box<dyn Controller + Send>,
    /// The tracked target (the paper: the walking person of `target-walker`).
    pub target: Box<dyn TargetMotion + Send>,
    /// The onboard camera (the scenario's `camera.backend`: the CPU or the wgpu renderer).
    pub camera: Box<dyn Camera + Send>,
}

impl std::fmt::Debug for Parts {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Parts").finish_non_exhaustive()
    }
}

impl Parts {
    /// The paper's parts for `scenario`: its vehicle preset and substep, the cascaded PID
    /// tuned for that vehicle, the walker of its `walker` section, its camera.
    pub fn paper(scenario: &Scenario) -> Result<Self> {
        let params = QuadParams::preset(&scenario.vehicle)?;
        let sim = SimConfig {
            substep: scenario.substep,
            ..SimConfig::default()
        };
        Ok(Self {
            dynamics: Box::new(Quadrotor::new(params.clone(), sim)?),
            controller: Box::new(CascadedController::new(&params)?),
            target: Box::new(Walker::new(scenario.effective_walker())?),
            camera: cam_render::renderer(scenario.camera, GroundTexture::default())?,
        })
    }
}

/// The posed parts of a person of `target-walker` as render primitives (marked as the
/// target by [`cam_render::Scene::set_target`]).
pub fn body_primitives(parts: &[target_walker::Primitive]) -> impl Iterator<Item = Primitive> + '_ {
    let v = |x: DVec3| x.as_vec3();
    parts.iter().map(move |p| Primitive {
        shape: match p.shape {
            target_walker::Shape::Sphere { center, radius } => Shape::Sphere {
                center: v(center),
                radius: radius as f32,
            },
            target_walker::Shape::Capsule { a, b, radius } => Shape::Capsule {
                a: v(a),
                b: v(b),
                radius: radius as f32,
            },
            target_walker::Shape::Cuboid {
                center,
                half_extents,
                rotation,
            } => Shape::Cuboid {
                center: v(center),
                half_extents: v(half_extents),
                rotation: Mat3::from_quat(rotation.as_quat()),
            },
        },
        color: p.color,
        target: true,
    })
}
