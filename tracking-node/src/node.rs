//! [`TrackingNode`]: the pipeline from a camera image to a safe command, and its settings
//! ([`NodeConfig`]).
//!
//! Each frame goes: checks (stamp order, age) -> [`Preprocessor`] -> [`FrameHistory`] ->
//! the controller -> scaling (Eq. 21) -> the [`Safety`] rules -> the [`Limiter`]. Between
//! frames, [`TrackingNode::on_tick`] gives the command to repeat at the output's rate,
//! or a hold when the stream has stopped.

use cam_render::{BBox, CameraConfig, CameraModel, Frame};
use rl_policy::{Actor, FastNet, Sampling};
use serde::{Deserialize, Serialize};
use tracking_baselines::ControllerSpec;
use tracking_baselines::learned::CommandScales;
use tracking_env::quad_dynamics::math::UnitQuat;
use tracking_env::{ControlInput, FrameStack, HighLevel, Scenario, Sensors};

use crate::error::{Error, Result};
use crate::history::FrameHistory;
use crate::image::ImageRef;
use crate::limits::{Command, Limiter, Limits};
use crate::preprocess::Preprocessor;
use crate::safety::{Hold, Safety};

/// Everything the node is configured with; `Default` is the paper's setting (the shipped
/// `learned` model, the paper's camera and command scales).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct NodeConfig {
    /// The controller, as the registry names it: a shipped model (`learned`), a
    /// `.safetensors` path, or a camera-only baseline (`kcf`, `mil`, `hover`). The
    /// privileged oracle is refused.
    pub controller: String,
    /// The camera the model was trained with (size, vertical field of view, tilt).
    pub camera: CameraConfig,
    /// The source camera's horizontal field of view, degrees (`None`: the same as the
    /// training camera's; the image is then only resized).
    pub source_hfov_deg: Option<f64>,
    /// Forward-speed scale of the network's first output, m/s (Eq. 21's `c_fb`): the value
    /// the model was trained with.
    pub c_fb: f64,
    /// Yaw-rate scale of the second output, rad/s (Eq. 21's `c_yaw`).
    pub c_yaw: f64,
    /// Bounds of every command sent.
    pub limits: Limits,
    /// The safety rules' thresholds.
    pub safety: Safety,
    /// The person to follow as the user picks them on the first frame, `[x, y, w, h]` in
    /// the training camera's pixels: needed by the passive trackers (KCF, MIL), unused by
    /// the networks.
    pub initial_bbox: Option<[u32; 4]>,
    /// Height above the ground the baselines assume when no estimate is given, m.
    pub altitude: f64,
}

impl Default for NodeConfig {
    fn default() -> Self {
        let sc = Scenario::default();
        Self::for_scenario(tracking_baselines::learned::DEFAULT_MODEL, &sc)
    }
}

impl NodeConfig {
    /// The node for `controller` trained on `scenario`: its camera and command scales,
    /// the limits at those scales, and safety times of two (image age) and five (gap)
    /// control periods.
    pub fn for_scenario(controller: &str, scenario: &Scenario) -> Self {
        let p = scenario.control_period;
        Self {
            controller: controller.to_string(),
            camera: scenario.camera,
            source_hfov_deg: None,
            c_fb: scenario.c_fb,
            c_yaw: scenario.c_yaw,
            limits: Limits {
                max_speed: scenario.c_fb,
                max_yaw_rate: scenario.c_yaw,
                ..Limits::default()
            },
            safety: Safety {
                max_image_age_s: 2.0 * p,
                max_gap_s: 5.0 * p,
                ..Safety::default()
            },
            initial_bbox: None,
            altitude: scenario.altitude,
        }
    }

    /// Reads a TOML file of these keys (any omitted key takes its default): a typed error
    /// naming the file for a missing file, an unknown key or a bad value.
    pub fn from_toml_file(path: &std::path::Path) -> Result<Self> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| Error::io(format!("reading {}", path.display()), e))?;
        let c: Self =
            toml::from_str(&text).map_err(|e| Error::Config(format!("{}: {e}", path.display())))?;
        c.validate()?;
        Ok(c)
    }

    /// Every value usable, or an error naming the first that is not.
    pub fn validate(&self) -> Result<()> {
        for (k, v) in [
            ("c_fb", self.c_fb),
            ("c_yaw", self.c_yaw),
            ("altitude", self.altitude),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(Error::Config(format!("{k} = {v} (must be finite and > 0)")));
            }
        }
        self.limits.validate()?;
        self.safety.validate()?;
        self.camera
            .validate()
            .map_err(|e| Error::Config(format!("camera: {e}")))?;
        if let Some([x, y, w, h]) = self.initial_bbox {
            let (cw, ch) = (self.camera.width, self.camera.height);
            if w == 0 || h == 0 || x.saturating_add(w) > cw || y.saturating_add(h) > ch {
                return Err(Error::Config(format!(
                    "initial_bbox {x},{y},{w},{h} is not inside the {cw}x{ch} input"
                )));
            }
        }
        Ok(())
    }
}

/// What the node decided for one frame or tick.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Decision {
    /// The command to send (zero when holding); always within the limits.
    pub command: Command,
    /// Why it holds, if it does.
    pub hold: Option<Hold>,
    /// The segmentation head's count of target cells on the newest frame (networks only).
    pub target_cells: Option<u32>,
    /// Whether this frame started the history and the controller afresh (the first frame,
    /// or the first after a gap or a stale frame).
    pub restarted: bool,
}

/// How the node's controller runs.
enum Brain {
    /// A network, with its segmentation head read for the lost-target rule, and the
    /// command scales its checkpoint records it learned at (converted to the node's).
    Network {
        net: Box<FastNet>,
        scratch: Vec<u8>,
        learned_at: Option<CommandScales>,
        stack: FrameStack,
    },
    /// Any other camera-only controller of the registry.
    Other(Box<dyn HighLevel + Send>),
}

/// The node: feed it frames with [`TrackingNode::on_frame`], ask it at the output's rate
/// with [`TrackingNode::on_tick`].
pub struct TrackingNode {
    config: NodeConfig,
    pre: Preprocessor,
    camera: CameraModel,
    brain: Brain,
    history: FrameHistory,
    scratch: Frame,
    limiter: Limiter,
    attitude: UnitQuat,
    altitude: f64,
    last_stamp: Option<f64>,
    last_arrival: Option<f64>,
    /// Start afresh on the next frame.
    restart: bool,
    step: u32,
    unseen: u32,
    last: Decision,
}

impl std::fmt::Debug for TrackingNode {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("TrackingNode")
            .field("config", &self.config)
            .field("step", &self.step)
            .field("last", &self.last)
            .finish_non_exhaustive()
    }
}

fn hold_decision(hold: Hold) -> Decision {
    Decision {
        command: Command::HOLD,
        hold: Some(hold),
        target_cells: None,
        restarted: false,
    }
}

impl TrackingNode {
    /// A node flying `config.controller`: a typed error for an invalid setting, an unknown
    /// controller, a privileged one, or a missing or damaged model (its digest is checked).
    pub fn new(config: NodeConfig) -> Result<Self> {
        config.validate()?;
        let spec: ControllerSpec = config.controller.parse()?;
        if spec.privileged() {
            return Err(Error::Config(format!(
                "controller `{spec}` needs the simulator's true state and cannot fly from a camera"
            )));
        }
        if matches!(spec, ControllerSpec::Guarded { .. }) {
            return Err(Error::Config(format!(
                "controller `{spec}` flies behind the depth guard, and the node receives no \
                 depth image (only the colour stream)"
            )));
        }
        if matches!(spec, ControllerSpec::ThreeStage(_)) && config.initial_bbox.is_none() {
            return Err(Error::Config(format!(
                "controller `{spec}` is a passive tracker: it needs the person picked on the \
                 first frame (initial_bbox)"
            )));
        }
        let brain = match &spec {
            ControllerSpec::Model { path, .. } => Self::network(path)?,
            _ => Brain::Other(spec.build(&Scenario {
                camera: config.camera,
                c_fb: config.c_fb,
                c_yaw: config.c_yaw,
                altitude: config.altitude,
                ..Scenario::default()
            })?),
        };
        Self::assemble(config, brain)
    }

    /// A node flying a controller of your own; a typed error for a privileged one (it
    /// needs the simulator's state) or an invalid setting. `config.controller` only names
    /// it in logs.
    pub fn with_controller(
        config: NodeConfig,
        controller: Box<dyn HighLevel + Send>,
    ) -> Result<Self> {
        config.validate()?;
        if controller.privileged() {
            return Err(Error::Config(format!(
                "controller `{}` needs the simulator's true state and cannot fly from a camera",
                config.controller
            )));
        }
        Self::assemble(config, Brain::Other(controller))
    }

    fn assemble(config: NodeConfig, brain: Brain) -> Result<Self> {
        let camera =
            CameraModel::new(config.camera).map_err(|e| Error::Config(format!("camera: {e}")))?;
        if let Brain::Network { net, .. } = &brain {
            let (_, c, h, w) = net.input_shape();
            if (c, h, w)
                != (
                    3,
                    config.camera.height as usize,
                    config.camera.width as usize,
                )
            {
                return Err(Error::Config(format!(
                    "the model reads {c}x{h}x{w} frames, the camera gives 3x{}x{}",
                    config.camera.height, config.camera.width
                )));
            }
        }
        let (w, h) = (config.camera.width, config.camera.height);
        Ok(Self {
            pre: Preprocessor::new(&config.camera, config.source_hfov_deg)?,
            camera,
            brain,
            history: FrameHistory::new(w, h),
            scratch: Frame::new(w, h),
            limiter: Limiter::new(config.limits)?,
            attitude: UnitQuat::identity(),
            altitude: config.altitude,
            last_stamp: None,
            last_arrival: None,
            restart: true,
            step: 0,
            unseen: 0,
            last: hold_decision(Hold::NoFrame),
            config,
        })
    }

    fn network(path: &std::path::Path) -> Result<Brain> {
        let (net, sidecar) = FastNet::load(path)?;
        let at = |e| Error::Config(format!("{}: {e}", path.display()));
        let learned_at = CommandScales::from_sidecar(&sidecar).map_err(at)?;
        let stack = tracking_baselines::learned::frame_stack_of(&sidecar).map_err(at)?;
        stack.check_frames(net.config().frames).map_err(at)?;
        if stack.ground.is_some() {
            return Err(Error::Config(format!(
                "{}: the network reads frames with their ground painted from a depth image, \
                 and the node receives no depth image (only the colour stream)",
                path.display()
            )));
        }
        Ok(Brain::Network {
            net: Box::new(net),
            scratch: Vec::new(),
            learned_at,
            stack,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &NodeConfig {
        &self.config
    }

    /// The last decision.
    pub fn last(&self) -> &Decision {
        &self.last
    }

    /// Sets the attitude estimate (roll, pitch, yaw in radians; from the autopilot), which
    /// the baselines use to turn a box into a bearing.
    pub fn set_attitude(&mut self, roll: f64, pitch: f64, yaw: f64) {
        if roll.is_finite() && pitch.is_finite() && yaw.is_finite() {
            self.attitude = UnitQuat::from_euler_angles(roll, pitch, yaw);
        }
    }

    /// Sets the altitude estimate, m (ignored unless finite and positive).
    pub fn set_altitude(&mut self, altitude: f64) {
        if altitude.is_finite() && altitude > 0.0 {
            self.altitude = altitude;
        }
    }

    /// Forgets the stream: the next frame starts afresh; until then the node holds.
    pub fn reset(&mut self) {
        self.history.clear();
        self.last_stamp = None;
        self.last_arrival = None;
        self.restart = true;
        self.unseen = 0;
        self.last = hold_decision(Hold::NoFrame);
        self.limiter.hold(f64::NAN);
    }

    /// One camera frame stamped `stamp` (s, the capture time) arriving at `now` (s, the
    /// same clock). A frame that cannot be read, or whose stamp is not after the last
    /// one's, is an error and changes nothing (the stream keeps its last command until the
    /// gap rule holds); everything else gives a decision.
    pub fn on_frame(&mut self, image: &ImageRef<'_>, stamp: f64, now: f64) -> Result<Decision> {
        if !stamp.is_finite() || !now.is_finite() {
            return Err(Error::Image(format!("stamp {stamp} s at time {now} s")));
        }
        if let Some(prev) = self.last_stamp
            && stamp <= prev
        {
            return Err(Error::StampNotIncreasing {
                stamp,
                previous: prev,
            });
        }
        self.pre.run(image, &mut self.scratch)?;
        let gap = self
            .last_arrival
            .is_some_and(|t| now - t > self.config.safety.max_gap_s);
        self.last_stamp = Some(stamp);
        self.last_arrival = Some(now);
        let age = now - stamp;
        if age > self.config.safety.max_image_age_s {
            self.restart = true;
            self.limiter.hold(now);
            self.last = hold_decision(Hold::StaleFrame { age_s: age });
            return Ok(self.last.clone());
        }
        let restarted = self.restart || gap;
        if restarted {
            self.history.clear();
            self.step = 0;
            self.unseen = 0;
            self.restart = false;
        }
        self.scratch.bbox = if restarted {
            self.config
                .initial_bbox
                .map(|[x, y, w, h]| BBox { x, y, w, h })
        } else {
            None
        };
        self.history.push(&self.scratch);
        let acted = self.act(restarted);
        self.step = self.step.saturating_add(1);
        let decision = match acted {
            Err(reason) => {
                self.restart = true;
                self.limiter.hold(now);
                Decision {
                    restarted,
                    ..hold_decision(Hold::ControllerFailed { reason })
                }
            }
            Ok((action, cells)) => {
                let seen = cells.is_none_or(|c| c >= self.config.safety.min_target_pixels);
                self.unseen = if seen { 0 } else { self.unseen + 1 };
                let lost = self.config.safety.lost_frames;
                if lost > 0 && self.unseen >= lost {
                    self.limiter.hold(now);
                    Decision {
                        target_cells: cells,
                        restarted,
                        ..hold_decision(Hold::TargetLost {
                            frames: self.unseen,
                        })
                    }
                } else {
                    // Eq. 21: the network's outputs in [-1, 1] times the scales.
                    let target = Command {
                        forward: self.config.c_fb * action[0].clamp(-1.0, 1.0) as f64,
                        yaw_rate: self.config.c_yaw * action[1].clamp(-1.0, 1.0) as f64,
                    };
                    Decision {
                        command: self.limiter.apply(target, now),
                        hold: None,
                        target_cells: cells,
                        restarted,
                    }
                }
            }
        };
        self.last = decision.clone();
        Ok(decision)
    }

    /// The command to send at `now` between frames: the last frame's, or a hold when no
    /// frame has come for [`Safety::max_gap_s`] (the next frame then starts afresh).
    pub fn on_tick(&mut self, now: f64) -> Decision {
        match self.last_arrival {
            None => hold_decision(Hold::NoFrame),
            Some(t) if (now - t).is_nan() || now - t > self.config.safety.max_gap_s => {
                self.restart = true;
                self.limiter.hold(now);
                self.last = hold_decision(Hold::Gap { since_s: now - t });
                self.last.clone()
            }
            Some(_) => self.last.clone(),
        }
    }

    /// Runs the controller on the history: the two action values and, for a network, the
    /// count of target cells; a failure as text.
    fn act(&mut self, restarted: bool) -> std::result::Result<(Vec<f32>, Option<u32>), String> {
        let obs = self.history.observation();
        let out = match &mut self.brain {
            Brain::Network {
                net,
                scratch,
                learned_at,
                stack,
            } => {
                scratch.resize(stack.frames() * obs.first.rgb.len(), 0);
                obs.write_rgb_stacked(*stack, scratch);
                let t = rl_policy::obs_to_tensor(scratch, 1, net.input_shape(), net.device())
                    .map_err(|e| e.to_string())?;
                let mut rng = <rand::rngs::StdRng as rand::SeedableRng>::seed_from_u64(0);
                let acted = net
                    .act(&t, Sampling::Deterministic, &mut rng)
                    .map_err(|e| e.to_string())?;
                let cells = match &acted.output.z {
                    Some(z) => {
                        let f = z.dims().get(1).copied().unwrap_or(1);
                        let newest = z.narrow(1, f - 1, 1).map_err(|e| e.to_string())?;
                        let v: Vec<f32> = newest
                            .flatten_all()
                            .and_then(|t| t.to_vec1())
                            .map_err(|e| e.to_string())?;
                        Some(v.iter().filter(|&&x| x > 0.0).count() as u32)
                    }
                    None => None,
                };
                let mut actions = acted.actions;
                let here = CommandScales {
                    c_fb: self.config.c_fb,
                    c_yaw: self.config.c_yaw,
                };
                if let Some(from) = learned_at.filter(|f| *f != here) {
                    from.convert(&here, &mut actions);
                }
                (actions, cells)
            }
            Brain::Other(ctrl) => {
                let input = ControlInput {
                    sensors: Sensors {
                        obs,
                        camera: &self.camera,
                        attitude: self.attitude,
                        altitude: self.altitude,
                        step: self.step,
                        action_dim: 2,
                    },
                    privileged: None,
                };
                if restarted {
                    ctrl.reset(&input);
                }
                (ctrl.act(&input).map_err(|e| e.to_string())?, None)
            }
        };
        let (action, cells) = out;
        if action.len() < 2 {
            return Err(format!("{} action values, 2 expected", action.len()));
        }
        if let Some(i) = action.iter().position(|a| !a.is_finite()) {
            return Err(format!("action component {i} is {}", action[i]));
        }
        Ok((action, cells))
    }
}
