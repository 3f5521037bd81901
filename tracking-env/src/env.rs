//! [`TrackingEnv`]: the paper's V-REP task made fast and reproducible (Sec. 3.2, 3.4, 4.1.1).

use cam_render::glam::{Quat, Vec3};
use cam_render::{Camera, CameraModel, CameraPose, Frame, Light, Scene, Sky};
use quad_dynamics::math::{Real, UnitQuat, Vec3 as DVec3N, yaw_of};
use quad_dynamics::sensors::RangeScene;
use quad_dynamics::{Dynamics, MotorCommand, State};
use quad_pid::{Controller, SensorEstimator, Setpoint};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;
use target_walker::TargetMotion;
use target_walker::glam::DVec2;

use crate::error::{Error, Result};
use crate::frame_stack::FrameStack;
use crate::labels::log_motion_in_depth;
use crate::lighting::EpisodeLight;
use crate::parts::{Parts, body_primitives};
use crate::people::Crowd;
use crate::props::Prop;
use crate::reward::{polar, reward};
use crate::scenario::{ActionMode, Scenario};

/// Height of the label map of the motion in depth (the network's W map).
pub const DEPTH_LABEL: (usize, usize) = (12, 12);

/// Why an episode ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum EndReason {
    /// No target pixel in the frame, or the target's centre projects outside the image.
    OutOfView,
    /// The distance left the allowed band.
    Distance,
    /// The target reached the end of its path (a success).
    TargetFinished,
    /// The vehicle crashed.
    Crash,
    /// The step limit (truncation).
    StepLimit,
    /// The target was lost (out of view or out of the band) for more than the scenario's
    /// `lost_patience_steps` consecutive steps.
    Lost,
    /// The quadrotor came within `collision_radius` of a person or into a prop (with
    /// `end_on_collision`).
    Collision,
}

/// Per-step information.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct StepInfo {
    /// Control steps since the reset.
    pub step: u32,
    /// Distance to the target in the horizontal body frame, m (Eq. 11).
    pub rho: f64,
    /// Bearing of the target, rad, positive to the left (Eq. 11).
    pub phi: f64,
    /// Target pixels in the newest frame (its visible pixels).
    pub target_pixels: u32,
    /// The pixels the target would cover with nothing in front of it (its projected size;
    /// `target_pixels < unoccluded_pixels` means it is partly occluded).
    pub unoccluded_pixels: u32,
    /// Altitude, m.
    pub altitude: f64,
    /// The target is tracked: visible, its centre in the image, the distance in the band.
    pub tracked: bool,
    /// Consecutive steps the target has not been tracked (0 when it is).
    pub lost_steps: u32,
    /// A distractor's centre projects nearer the image centre than the target's (a step
    /// spent following another person when the controller centres what it follows).
    pub distractor_centred: bool,
    /// Horizontal distance from the quadrotor to the nearest person (the target included), m.
    pub nearest_person: f64,
    /// The nearest person other than the target in the horizontal body frame: distance
    /// (m) and bearing (rad, positive to the left); `None` with nobody else in the scene.
    /// Privileged, like `rho` and `phi`: for the oracle and for scoring.
    pub nearest_other: Option<(f64, f64)>,
    /// The quadrotor collides: within `collision_radius` of a person, inside a prop, or
    /// crashed.
    pub collision: bool,
    /// Why the episode ended, if it did.
    pub end: Option<EndReason>,
}

/// The observation: the last three frames, oldest first (the frame after a reset is
/// repeated), and the episode's first frame.
#[derive(Debug, Clone, Copy)]
pub struct Observation<'a> {
    /// `[O_{t-2}, O_{t-1}, O_t]`.
    pub frames: [&'a Frame; 3],
    /// `O_0`, the frame the episode started with, the person to follow in view (the
    /// template of [`FrameStack::TEMPLATE`]).
    pub first: &'a Frame,
}

impl<'a> Observation<'a> {
    /// The frames of `stack`, oldest first.
    pub fn stacked(&self, stack: FrameStack) -> impl Iterator<Item = &'a Frame> + use<'a> {
        let first = stack.template.then_some(self.first);
        first.into_iter().chain(self.frames)
    }

    /// Writes the three RGB images, oldest first, into `out` (`3 * h * w * 3` bytes).
    pub fn write_rgb(&self, out: &mut [u8]) {
        self.write_rgb_stacked(FrameStack::PAPER, out);
    }

    /// Writes the three masks, oldest first.
    pub fn write_masks(&self, out: &mut [u8]) {
        self.write_masks_stacked(FrameStack::PAPER, out);
    }

    /// Writes the RGB images of `stack`, oldest first (`stack.frames() * h * w * 3` bytes).
    pub fn write_rgb_stacked(&self, stack: FrameStack, out: &mut [u8]) {
        let n = self.first.rgb.len();
        for (k, f) in self.stacked(stack).enumerate() {
            out[k * n..(k + 1) * n].copy_from_slice(&f.rgb);
        }
    }

    /// Writes the masks of `stack`, oldest first.
    pub fn write_masks_stacked(&self, stack: FrameStack, out: &mut [u8]) {
        let n = self.first.mask.len();
        for (k, f) in self.stacked(stack).enumerate() {
            out[k * n..(k + 1) * n].copy_from_slice(&f.mask);
        }
    }

    /// Writes the log motion-in-depth label (Eq. 18, 19) of t-2 -> t.
    pub fn write_log_motion_in_depth(&self, out: &mut [f32]) {
        log_motion_in_depth(
            self.frames[0],
            self.frames[2],
            DEPTH_LABEL.0,
            DEPTH_LABEL.1,
            out,
        );
    }
}

/// The result of [`TrackingEnv::step`]. The environment does not reset itself: after a
/// terminal step `obs` is the final observation (the vectorised env resets and keeps it
/// as `final_obs`).
#[derive(Debug, Clone, Copy)]
pub struct Step<'a> {
    /// The new observation.
    pub obs: Observation<'a>,
    /// Eq. 12.
    pub reward: f64,
    /// The episode ended in a terminal state.
    pub terminated: bool,
    /// The step limit cut the episode.
    pub truncated: bool,
    /// Diagnostics.
    pub info: StepInfo,
}

/// The active-tracking environment: a quadrotor with its low-level PID, a walking person,
/// the onboard camera.
///
/// Its four [`Parts`] are boxed traits: [`TrackingEnv::new`] builds the paper's,
/// [`TrackingEnv::with_parts`] takes any.
pub struct TrackingEnv {
    scenario: Scenario,
    quad: Box<dyn Dynamics + Send>,
    ctrl: Box<dyn Controller + Send>,
    estimator: SensorEstimator,
    range_scene: RangeScene,
    walker: Box<dyn TargetMotion + Send>,
    camera: Box<dyn Camera + Send>,
    scene: Scene,
    /// Number of the scene's static primitives (the props), before the people.
    n_static: usize,
    /// The props drawn for this episode (`random_props`).
    drawn_props: Vec<Prop>,
    /// The light, sky and ground this episode drew, with a scenario's `[lighting]`.
    light: Option<EpisodeLight>,
    /// The distractors, if the scenario has any.
    crowd: Option<Crowd>,
    /// Camera effects of the episode: exposure gain, scratch buffer, noise seed.
    gain: f32,
    effect_buf: Vec<u8>,
    seed: u64,
    /// Ring of the last three frames; `newest` indexes O_t.
    frames: [Frame; 3],
    /// The episode's first frame.
    first: Frame,
    newest: usize,
    step: u32,
    lost_steps: u32,
    done: bool,
    last_info: StepInfo,
}

impl std::fmt::Debug for TrackingEnv {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("TrackingEnv")
            .field("scenario", &self.scenario.name)
            .field("step", &self.step)
            .finish()
    }
}

impl TrackingEnv {
    /// An environment for `scenario` with the paper's parts ([`Parts::paper`]); call
    /// [`TrackingEnv::reset`] before stepping.
    pub fn new(scenario: Scenario) -> Result<Self> {
        scenario.validate()?;
        let parts = Parts::paper(&scenario)?;
        Self::with_parts(scenario, parts)
    }

    /// An environment for `scenario` flown with `parts` (the scenario still sets the
    /// control period, the action mode and scaling, the sensors, the props, the reward and
    /// the termination tests). The camera's image size must be the scenario's.
    pub fn with_parts(scenario: Scenario, parts: Parts) -> Result<Self> {
        scenario.validate()?;
        let Parts {
            dynamics,
            controller,
            target,
            camera,
        } = parts;
        Self::assemble(scenario, dynamics, controller, target, camera)
    }

    fn assemble(
        scenario: Scenario,
        quad: Box<dyn Dynamics + Send>,
        ctrl: Box<dyn Controller + Send>,
        walker: Box<dyn TargetMotion + Send>,
        camera: Box<dyn Camera + Send>,
    ) -> Result<Self> {
        let c = camera.model().config;
        if (c.width, c.height) != (scenario.camera.width, scenario.camera.height) {
            return Err(Error::Config(format!(
                "the camera renders {}x{} frames, the scenario's observations are {}x{}",
                c.width, c.height, scenario.camera.width, scenario.camera.height
            )));
        }
        let estimator = SensorEstimator::new(scenario.sensors, 0)?;
        let mut scene = Scene::default();
        add_props(&mut scene, &scenario.props);
        let frame = camera.new_frame();
        let crowd = match &scenario.distractors {
            Some(d) => Some(Crowd::new(d.clone(), &scenario.effective_walker())?),
            None => None,
        };
        Ok(Self {
            n_static: scene.primitives.len(),
            drawn_props: Vec::new(),
            light: None,
            crowd,
            gain: 1.0,
            effect_buf: Vec::new(),
            seed: 0,
            lost_steps: 0,
            quad,
            ctrl,
            estimator,
            range_scene: RangeScene::default(),
            walker,
            camera,
            scene,
            first: frame.clone(),
            frames: [frame.clone(), frame.clone(), frame],
            newest: 0,
            step: 0,
            done: true,
            last_info: StepInfo::default(),
            scenario,
        })
    }

    /// The scenario.
    pub fn scenario(&self) -> &Scenario {
        &self.scenario
    }

    /// The action dimension.
    pub fn action_dim(&self) -> usize {
        self.scenario.action.dim()
    }

    /// The observation space: `3 x height x width x 3` bytes in [0, 255].
    pub fn observation_space(&self) -> crate::BoxSpace {
        let c = &self.scenario.camera;
        crate::BoxSpace {
            low: 0.0,
            high: 255.0,
            shape: vec![3, c.height as usize, c.width as usize, 3],
        }
    }

    /// The action space: normalised commands in [-1, 1] (values outside are clipped, Eq. 10).
    pub fn action_space(&self) -> crate::BoxSpace {
        crate::BoxSpace {
            low: -1.0,
            high: 1.0,
            shape: vec![self.action_dim()],
        }
    }

    /// The camera model.
    pub fn camera_model(&self) -> &CameraModel {
        self.camera.model()
    }

    /// The vehicle's state.
    pub fn quad_state(&self) -> &State {
        self.quad.state()
    }

    /// The vehicle.
    pub fn dynamics(&self) -> &dyn Dynamics {
        self.quad.as_ref()
    }

    /// The target.
    pub fn target(&self) -> &dyn TargetMotion {
        self.walker.as_ref()
    }

    /// The newest frame.
    pub fn frame(&self) -> &Frame {
        &self.frames[self.newest]
    }

    /// The last step's information.
    pub fn info(&self) -> &StepInfo {
        &self.last_info
    }

    /// Whether the episode has ended (step after [`TrackingEnv::reset`] only).
    pub fn done(&self) -> bool {
        self.done
    }

    /// The light, sky and ground the current episode drew (a scenario with `[lighting]`;
    /// `None` without one, where the scene keeps its defaults).
    pub fn episode_light(&self) -> Option<&EpisodeLight> {
        self.light.as_ref()
    }

    /// The current observation.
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

    /// Starts an episode: the target at its path's start, the quadrotor hovering at the
    /// scenario's altitude `start_distance` (+- its jitter) behind it along its walking direction,
    /// facing it.
    pub fn reset(&mut self, seed: u64) -> Result<(Observation<'_>, StepInfo)> {
        self.walker.reset(seed)?;
        if let Some(r) = &self.scenario.random_props {
            let drawn = r.sample(&self.scenario.effective_walker(), seed)?;
            self.scene.primitives.clear();
            add_props(&mut self.scene, &self.scenario.props);
            add_props(&mut self.scene, &drawn);
            self.n_static = self.scene.primitives.len();
            self.drawn_props = drawn;
        }
        self.seed = seed;
        // The draws the paper's scenes do not make come from their own generator, so that
        // a scenario without them sees the same episodes as before they existed.
        let extras = self.scenario.lighting.is_some()
            || self.scenario.effects.any()
            || self.scenario.start_bearing_max_deg > 0.0
            || self.scenario.start_distance_jitter > 0.0;
        let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x0119_4e7c_a3e7_a5b1);
        self.light = None;
        if let Some(l) = &self.scenario.lighting {
            let e = l.sample(&mut rng);
            self.scene.light = e.light;
            self.scene.sky = e.sky;
            if let Some(g) = e.ground {
                self.camera.set_ground(g)?;
            }
            self.light = Some(e);
        } else {
            self.scene.light = Light::default();
            self.scene.sky = Sky::default();
        }
        self.gain = self.scenario.effects.gain(rng.random());
        let bearing = if extras {
            self.scenario.start_bearing_max_deg.to_radians() * (2.0 * rng.random::<f64>() - 1.0)
        } else {
            0.0
        };
        let jitter = self.scenario.start_distance_jitter;
        let distance = if jitter > 0.0 {
            self.scenario.start_distance + jitter * (2.0 * rng.random::<f64>() - 1.0)
        } else {
            self.scenario.start_distance
        };
        if let Some(c) = &mut self.crowd {
            c.reset(seed, &self.scenario.effective_walker(), self.walker.state())?;
        }
        self.estimator = SensorEstimator::new(self.scenario.sensors, seed ^ 0x5eed)?;
        let t = self.walker.state();
        let (h, p) = (t.heading, t.position);
        let start = DVec3N::new(
            p.x - distance * h.cos(),
            p.y - distance * h.sin(),
            self.scenario.altitude,
        );
        let hover = State::hover_with_yaw(self.quad.params(), start, h + bearing);
        self.quad.reset(hover)?;
        self.ctrl.reset();
        self.step = 0;
        self.lost_steps = 0;
        self.done = false;
        self.render_into(self.newest)?;
        // Repeat the first frame so the observation holds three, and keep it.
        self.first.clone_from(&self.frames[self.newest]);
        let first = &self.first;
        for k in 0..3 {
            if k != self.newest {
                self.frames[k].clone_from(first);
            }
        }
        let (rho, phi) = self.target_polar();
        let [lo, hi] = self.scenario.distance_band;
        let tracked =
            first.target_pixels > 0 && self.target_centre_in_view() && (lo..=hi).contains(&rho);
        let (nearest_person, nearest_other, collision) = self.proximity();
        self.last_info = StepInfo {
            step: 0,
            rho,
            phi,
            target_pixels: first.target_pixels,
            unoccluded_pixels: first.unoccluded_pixels,
            altitude: start.z,
            tracked,
            lost_steps: 0,
            distractor_centred: self.distractor_centred(),
            nearest_person,
            nearest_other,
            collision,
            end: None,
        };
        Ok((self.observation(), self.last_info))
    }

    /// The target's distance and bearing in the horizontal body frame (Eq. 11).
    pub fn target_polar(&self) -> (f64, f64) {
        let t = self.walker.state().position;
        self.body_polar(t.x, t.y)
    }

    /// A world point's horizontal distance and bearing in the body frame.
    fn body_polar(&self, x: f64, y: f64) -> (f64, f64) {
        let s = self.quad.state();
        let yaw = yaw_of(&s.attitude);
        let (dx, dy) = (x - s.position.x, y - s.position.y);
        let (sy, cy) = yaw.sin_cos();
        polar(cy * dx + sy * dy, -sy * dx + cy * dy)
    }

    fn camera_pose(&self) -> CameraPose {
        let s = self.quad.state();
        let q = s.attitude.quaternion();
        let p = s.position;
        self.camera.model().pose(
            Vec3::new(p.x as f32, p.y as f32, p.z as f32),
            Quat::from_xyzw(q.i as f32, q.j as f32, q.k as f32, q.w as f32).normalize(),
        )
    }

    fn render_into(&mut self, slot: usize) -> Result<()> {
        // The props, then the distractors (not the target), then the target.
        self.scene.primitives.truncate(self.n_static);
        if let Some(c) = &self.crowd {
            for parts in c.parts() {
                self.scene.primitives.extend(
                    body_primitives(parts).map(|p| cam_render::Primitive { target: false, ..p }),
                );
            }
        }
        self.scene
            .primitives
            .extend(body_primitives(&self.walker.state().parts));
        let pose = self.camera_pose();
        let frame = &mut self.frames[slot];
        self.camera.render(&self.scene, &pose, frame)?;
        let fx = &self.scenario.effects;
        if fx.any() {
            let w = self.quad.state().body_rates;
            let focal = self.camera.model().focal;
            let blur = fx.blur(w.z as f32, -w.y as f32, focal);
            let noise_seed = self.seed.wrapping_mul(0x9e37_79b9_7f4a_7c15) ^ u64::from(self.step);
            fx.apply(frame, self.gain, blur, noise_seed, &mut self.effect_buf);
        }
        Ok(())
    }

    /// The horizontal distance to the nearest person, the nearest other person (as
    /// [`StepInfo::nearest_other`]) and whether the vehicle collides.
    fn proximity(&self) -> (f64, Option<(f64, f64)>, bool) {
        let q = self.quad.state().position;
        let qp = DVec2::new(q.x, q.y);
        let t = self.walker.state().position;
        let target = (DVec2::new(t.x, t.y) - qp).length();
        let other = self.crowd.as_ref().and_then(|c| {
            c.people()
                .map(|p| ((p.truncate() - qp).length(), p))
                .min_by(|a, b| a.0.total_cmp(&b.0))
                .map(|(d, p)| (d, self.body_polar(p.x, p.y).1))
        });
        let nearest = other.map_or(target, |(d, _)| target.min(d));
        let in_prop = self.prop_hit(qp, q.z);
        (
            nearest,
            other,
            nearest < self.scenario.collision_radius || in_prop || self.quad.crashed(),
        )
    }

    /// Whether the vehicle (0.25 m arms) is inside one of the scene's props.
    fn prop_hit(&self, p: DVec2, z: f64) -> bool {
        self.scenario.props.iter().any(|pr| pr.contains(p, z, 0.25))
            || self.drawn_props.iter().any(|pr| pr.contains(p, z, 0.25))
    }

    /// Whether a distractor's centre projects nearer the image centre than the target's.
    fn distractor_centred(&self) -> bool {
        let Some(c) = &self.crowd else {
            return false;
        };
        let model = self.camera.model();
        let pose = self.camera_pose();
        let (w, h) = (model.config.width as f32, model.config.height as f32);
        let off_centre = |p: Vec3| -> Option<f32> {
            let (u, v, _) = model.project(&pose, p)?;
            ((0.0..w).contains(&u) && (0.0..h).contains(&v))
                .then(|| (u - 0.5 * w).hypot(v - 0.5 * h))
        };
        let target = off_centre(self.walker.centre().as_vec3()).unwrap_or(f32::INFINITY);
        c.people()
            .filter_map(|p| off_centre(p.as_vec3()))
            .any(|d| d < target)
    }

    /// Applies a normalised action for one control period: Eq. 21 scaling (or motor
    /// thrusts), the low-level controller and the dynamics in substeps, the target's step,
    /// a new frame; then the reward (Eq. 12) and the termination tests of Sec. 4.1.1.
    pub fn step(&mut self, action: &[f32]) -> Result<Step<'_>> {
        if self.done {
            return Err(Error::Action("the episode has ended; call reset".into()));
        }
        if action.len() != self.action_dim() {
            return Err(Error::Action(format!(
                "expected {} values, got {}",
                self.action_dim(),
                action.len()
            )));
        }
        if let Some(i) = action.iter().position(|a| !a.is_finite()) {
            return Err(Error::Action(format!("component {i} is {}", action[i])));
        }
        let sc = &self.scenario;
        let dt = sc.control_period;
        let n = (dt / sc.substep - 1e-9).ceil().max(1.0) as usize;
        let h = dt / n as Real;
        let mut crashed = false;
        match sc.action {
            ActionMode::Velocity => {
                // Eq. 10 (clip) and Eq. 21 (scale).
                let v_fb = sc.c_fb * (action[0].clamp(-1.0, 1.0) as f64);
                let v_yaw = sc.c_yaw * (action[1].clamp(-1.0, 1.0) as f64);
                let sp = Setpoint {
                    forward_speed: v_fb,
                    yaw_rate: v_yaw,
                    altitude: sc.altitude,
                    ..Setpoint::default()
                };
                for _ in 0..n {
                    let est = self.estimator.update(&self.quad, &self.range_scene, h);
                    let cmd = self.ctrl.update(&est, &sp, h)?;
                    crashed |= self.quad.step(&cmd, h)?.crashed;
                }
            }
            ActionMode::Motor => {
                let u = [0, 1, 2, 3].map(|i| 0.5 * (action[i].clamp(-1.0, 1.0) as f64 + 1.0));
                let cmd = MotorCommand::from_normalized_thrust(self.quad.params(), u)?;
                for _ in 0..n {
                    crashed |= self.quad.step(&cmd, h)?.crashed;
                }
            }
        }
        self.walker.step(dt)?;
        if let Some(c) = &mut self.crowd {
            let q = self.quad.state().position;
            c.step(dt, self.walker.state(), DVec2::new(q.x, q.y))?;
        }
        self.newest = (self.newest + 1) % 3;
        self.render_into(self.newest)?;
        self.step += 1;
        let (rho, phi) = self.target_polar();
        let r = reward(&self.scenario.reward, rho, phi);
        let frame = &self.frames[self.newest];
        let (target_pixels, unoccluded_pixels) = (frame.target_pixels, frame.unoccluded_pixels);
        let [lo, hi] = self.scenario.distance_band;
        let in_view = target_pixels > 0 && self.target_centre_in_view();
        let in_band = !(rho < lo || rho > hi);
        let tracked = in_view && in_band;
        self.lost_steps = if tracked { 0 } else { self.lost_steps + 1 };
        let (nearest_person, nearest_other, collision) = self.proximity();
        let patience = self.scenario.lost_patience_steps;
        let end = if crashed || self.quad.crashed() {
            Some(EndReason::Crash)
        } else if collision && self.scenario.end_on_collision {
            Some(EndReason::Collision)
        } else if patience.is_none() && !in_view {
            Some(EndReason::OutOfView)
        } else if patience.is_none() && !in_band {
            Some(EndReason::Distance)
        } else if patience.is_some_and(|n| self.lost_steps > n) {
            Some(EndReason::Lost)
        } else if self.walker.finished() {
            Some(EndReason::TargetFinished)
        } else if self.step >= self.scenario.step_limit {
            Some(EndReason::StepLimit)
        } else {
            None
        };
        let truncated = end == Some(EndReason::StepLimit);
        let terminated = end.is_some() && !truncated;
        self.done = end.is_some();
        self.last_info = StepInfo {
            step: self.step,
            rho,
            phi,
            target_pixels,
            unoccluded_pixels,
            altitude: self.quad.state().position.z,
            tracked,
            lost_steps: self.lost_steps,
            distractor_centred: self.distractor_centred(),
            nearest_person,
            nearest_other,
            collision: collision || crashed,
            end,
        };
        Ok(Step {
            obs: self.observation(),
            reward: r,
            terminated,
            truncated,
            info: self.last_info,
        })
    }

    /// Whether the target's centre (its torso, at 0.68 of its height) projects inside the
    /// image.
    fn target_centre_in_view(&self) -> bool {
        let c = self.walker.centre().as_vec3();
        let model = self.camera.model();
        match model.project(&self.camera_pose(), c) {
            Some((u, v, _)) => {
                u >= 0.0
                    && v >= 0.0
                    && u < model.config.width as f32
                    && v < model.config.height as f32
            }
            None => false,
        }
    }

    /// The attitude of the vehicle (for diagnostics).
    pub fn attitude(&self) -> UnitQuat {
        self.quad.state().attitude
    }
}

/// Adds `props` to `scene`.
fn add_props(scene: &mut Scene, props: &[Prop]) {
    for p in props {
        match *p {
            Prop::Tree { at, height } => scene.add_tree(at[0], at[1], height),
            Prop::Box {
                at,
                half_extents,
                color,
            } => scene.add_box(at[0], at[1], Vec3::from(half_extents), color),
            Prop::Post { at, height } => scene.add_post(at[0], at[1], height, [210, 210, 210]),
        }
    }
}
