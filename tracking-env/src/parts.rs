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
        let PaperParts {
            quad,
            ctrl,
            target,
            camera,
        } = paper_parts(scenario)?;
        Ok(Self {
            dynamics: Box::new(quad),
            controller: Box::new(ctrl),
            target,
            camera,
        })
    }
}

/// The paper's parts, the vehicle and controller unboxed.
struct PaperParts {
    quad: Quadrotor,
    ctrl: CascadedController,
    target: Box<dyn TargetMotion + Send>,
    camera: Box<dyn Camera + Send>,
}

/// The paper's parts for `scenario`.
fn paper_parts(scenario: &Scenario) -> Result<PaperParts> {
    let params = QuadParams::preset(&scenario.vehicle)?;
    let sim = SimConfig {
        substep: scenario.substep,
        ..SimConfig::default()
    };
    Ok(PaperParts {
        quad: Quadrotor::new(params.clone(), sim)?,
        ctrl: CascadedController::new(&params)?,
        target: Box::new(Walker::new(scenario.effective_walker())?),
        camera: cam_render::renderer(scenario.camera, GroundTexture::default())?,
    })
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

/// The vehicle an environment flies: the paper's quadrotor called directly (its substep
/// loop inlines), any other through its box. The large variant is the point: it is the
/// common one, held inline, one per environment.
#[allow(clippy::large_enum_variant)]
pub(crate) enum Vehicle {
    Paper(Quadrotor),
    Other(Box<dyn Dynamics + Send>),
}

macro_rules! either {
    ($self:ident, $x:ident => $e:expr) => {
        match $self {
            Self::Paper($x) => $e,
            Self::Other($x) => $e,
        }
    };
}

impl Dynamics for Vehicle {
    fn state(&self) -> &quad_dynamics::State {
        either!(self, d => d.state())
    }
    fn step(
        &mut self,
        cmd: &quad_dynamics::MotorCommand,
        dt: quad_dynamics::math::Real,
    ) -> quad_dynamics::Result<quad_dynamics::StepReport> {
        either!(self, d => d.step(cmd, dt))
    }
    fn reset(&mut self, state: quad_dynamics::State) -> quad_dynamics::Result<()> {
        either!(self, d => d.reset(state))
    }
    fn params(&self) -> &QuadParams {
        either!(self, d => d.params())
    }
    fn acceleration(&self) -> quad_dynamics::math::Vec3 {
        either!(self, d => d.acceleration())
    }
    fn crashed(&self) -> bool {
        either!(self, d => d.crashed())
    }
}

/// The low-level controller, likewise.
#[allow(clippy::large_enum_variant)]
pub(crate) enum LowLevel {
    Paper(CascadedController),
    Other(Box<dyn Controller + Send>),
}

impl Controller for LowLevel {
    fn update(
        &mut self,
        estimate: &quad_pid::StateEstimate,
        setpoint: &quad_pid::Setpoint,
        dt: quad_dynamics::math::Real,
    ) -> quad_pid::Result<quad_dynamics::MotorCommand> {
        either!(self, c => c.update(estimate, setpoint, dt))
    }
    fn reset(&mut self) {
        either!(self, c => c.reset())
    }
}

/// The paper's parts with the vehicle and controller inline.
pub(crate) type InlineParts = (
    Vehicle,
    LowLevel,
    Box<dyn TargetMotion + Send>,
    Box<dyn Camera + Send>,
);

impl Parts {
    /// The paper's vehicle and controller as the environment's fast path, with the
    /// paper's target and camera.
    pub(crate) fn paper_inline(scenario: &Scenario) -> Result<InlineParts> {
        let p = paper_parts(scenario)?;
        Ok((
            Vehicle::Paper(p.quad),
            LowLevel::Paper(p.ctrl),
            p.target,
            p.camera,
        ))
    }
}
