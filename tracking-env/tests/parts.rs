//! The environment's four parts swap: each replacement is the one that runs, and the
//! scenario's camera backend picks the renderer.

use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};

use cam_render::{
    Backend, Camera, CameraModel, CameraPose, CpuRenderer, Frame, GroundTexture, Scene,
};
use quad_dynamics::math::{Real, Vec3};
use quad_dynamics::{Dynamics, MotorCommand, QuadParams, Quadrotor, SimConfig, State, StepReport};
use quad_pid::{CascadedController, Controller, Setpoint, StateEstimate};
use target_walker::{TargetMotion, TargetState, Walker};
use tracking_env::HighLevel;
use tracking_env::episode::run_episode;
use tracking_env::{Oracle, Parts, Scenario, TrackingEnv};

/// Wraps a part and counts the calls that show it is used.
struct Counted<T> {
    inner: T,
    calls: Arc<AtomicUsize>,
}

impl<T: Dynamics> Dynamics for Counted<T> {
    fn state(&self) -> &State {
        self.inner.state()
    }
    fn step(&mut self, cmd: &MotorCommand, dt: Real) -> quad_dynamics::Result<StepReport> {
        self.calls.fetch_add(1, Ordering::Relaxed);
        self.inner.step(cmd, dt)
    }
    fn reset(&mut self, state: State) -> quad_dynamics::Result<()> {
        self.inner.reset(state)
    }
    fn params(&self) -> &QuadParams {
        self.inner.params()
    }
    fn acceleration(&self) -> Vec3 {
        self.inner.acceleration()
    }
    fn crashed(&self) -> bool {
        self.inner.crashed()
    }
}

impl<T: Controller> Controller for Counted<T> {
    fn update(
        &mut self,
        estimate: &StateEstimate,
        setpoint: &Setpoint,
        dt: Real,
    ) -> quad_pid::Result<MotorCommand> {
        self.calls.fetch_add(1, Ordering::Relaxed);
        self.inner.update(estimate, setpoint, dt)
    }
    fn reset(&mut self) {
        self.inner.reset()
    }
}

impl<T: TargetMotion> TargetMotion for Counted<T> {
    fn reset(&mut self, seed: u64) -> target_walker::Result<()> {
        self.inner.reset(seed)
    }
    fn step(&mut self, dt: f64) -> target_walker::Result<()> {
        self.calls.fetch_add(1, Ordering::Relaxed);
        self.inner.step(dt)
    }
    fn state(&self) -> &TargetState {
        self.inner.state()
    }
}

impl<T: Camera> Camera for Counted<T> {
    fn model(&self) -> &CameraModel {
        self.inner.model()
    }
    fn render(
        &mut self,
        scene: &Scene,
        pose: &CameraPose,
        frame: &mut Frame,
    ) -> cam_render::Result<()> {
        self.calls.fetch_add(1, Ordering::Relaxed);
        self.inner.render(scene, pose, frame)
    }
}

fn counted<T>(inner: T) -> (Counted<T>, Arc<AtomicUsize>) {
    let calls = Arc::new(AtomicUsize::new(0));
    (
        Counted {
            inner,
            calls: calls.clone(),
        },
        calls,
    )
}

fn oracle_episode(env: &mut TrackingEnv, seed: u64) -> tracking_env::episode::EpisodeMetrics {
    let sc = env.scenario().clone();
    let mut o = Oracle::for_scenario(&sc);
    run_episode(env, &mut o as &mut dyn HighLevel, 0, seed, None).unwrap()
}

#[test]
fn every_part_is_the_one_that_runs_and_the_paper_parts_match_new() {
    let sc = Scenario {
        step_limit: 40,
        ..Scenario::default()
    };
    let params = QuadParams::preset(&sc.vehicle).unwrap();
    let sim = SimConfig {
        substep: sc.substep,
        ..SimConfig::default()
    };
    let (dynamics, nd) = counted(Quadrotor::new(params.clone(), sim).unwrap());
    let (controller, nc) = counted(CascadedController::new(&params).unwrap());
    let (target, nt) = counted(Walker::new(sc.effective_walker()).unwrap());
    let (camera, nr) = counted(CpuRenderer::new(sc.camera, GroundTexture::default()).unwrap());
    let parts = Parts {
        dynamics: Box::new(dynamics),
        controller: Box::new(controller),
        target: Box::new(target),
        camera: Box::new(camera),
    };
    let mut swapped = TrackingEnv::with_parts(sc.clone(), parts).unwrap();
    let a = oracle_episode(&mut swapped, 3);
    let steps = a.steps as usize;
    assert!(steps > 0);
    assert_eq!(
        nt.load(Ordering::Relaxed),
        steps,
        "one target step per control step"
    );
    assert_eq!(
        nr.load(Ordering::Relaxed),
        steps + 1,
        "one frame per step and the reset's"
    );
    let substeps = (sc.control_period / sc.substep - 1e-9).ceil() as usize;
    assert_eq!(nd.load(Ordering::Relaxed), steps * substeps);
    assert_eq!(nc.load(Ordering::Relaxed), steps * substeps);
    // The same parts, unwrapped, are `TrackingEnv::new`'s: the same episode.
    let b = oracle_episode(&mut TrackingEnv::new(sc).unwrap(), 3);
    assert_eq!((a.steps, a.episode_return), (b.steps, b.episode_return));
}

#[test]
fn a_camera_of_another_size_is_refused() {
    let sc = Scenario::default();
    let mut parts = Parts::paper(&sc).unwrap();
    let small = cam_render::CameraConfig {
        width: 32,
        height: 32,
        ..sc.camera
    };
    parts.camera = Box::new(CpuRenderer::new(small, GroundTexture::default()).unwrap());
    let e = TrackingEnv::with_parts(sc, parts).unwrap_err();
    assert!(e.to_string().contains("32x32"), "{e}");
}

/// The wgpu backend, chosen in the scenario, flies the same episode as the CPU one: the
/// oracle steers on the true state, so only the frames could differ, and they agree to
/// within the anti-aliasing of edges.
#[cfg(feature = "wgpu")]
#[test]
fn the_scenario_picks_the_wgpu_backend() {
    let cpu = Scenario {
        step_limit: 30,
        ..Scenario::default()
    };
    let mut gpu = cpu.clone();
    gpu.camera.backend = Backend::Wgpu;
    let mut a = TrackingEnv::new(cpu).unwrap();
    let mut b = match TrackingEnv::new(gpu) {
        Ok(e) => e,
        Err(e) => panic!("no wgpu adapter (CI installs Mesa's software drivers): {e}"),
    };
    let (ea, eb) = (oracle_episode(&mut a, 5), oracle_episode(&mut b, 5));
    assert_eq!(ea.steps, eb.steps);
    let (fa, fb) = (a.frame(), b.frame());
    let diff = fa
        .rgb
        .iter()
        .zip(&fb.rgb)
        .map(|(x, y)| (*x as f64 - *y as f64).abs())
        .sum::<f64>()
        / fa.rgb.len() as f64;
    assert!(diff < 4.0, "mean absolute RGB difference {diff}");
    let mask = fa.mask.iter().zip(&fb.mask).filter(|(x, y)| x != y).count();
    assert!(mask * 20 < fa.mask.len(), "{mask} mask pixels differ");
}

#[cfg(not(feature = "wgpu"))]
#[test]
fn the_wgpu_backend_without_the_feature_is_a_typed_error() {
    let mut sc = Scenario::default();
    sc.camera.backend = Backend::Wgpu;
    let e = TrackingEnv::new(sc).unwrap_err();
    assert!(e.to_string().contains("wgpu"), "{e}");
}
