//! Scenario files: the environment's settings, the walker and the scene, in TOML.

use std::path::Path;

use cam_render::{CameraConfig, Effects};
use quad_pid::SensorEstimatorConfig;
use serde::{Deserialize, Serialize};
use target_walker::{Appearance, Palette, PathSpec, SpeedProfile, WalkerConfig};

use crate::error::{Error, Result};
use crate::lighting::Lighting;
use crate::people::Distractors;
use crate::props::{Prop, RandomProps};
use crate::reward::RewardConfig;

/// How the policy's action drives the vehicle.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ActionMode {
    /// The hierarchical framework: two normalised commands, forward speed and yaw rate,
    /// scaled by Eq. 21 and flown by the cascaded PID at 2 m.
    #[default]
    Velocity,
    /// The end-to-end ablation (Fig. 5a): four normalised rotor thrusts in [-1, 1] mapped
    /// to [0, full thrust], held over the control period.
    Motor,
}

impl ActionMode {
    /// The action dimension.
    pub fn dim(self) -> usize {
        match self {
            ActionMode::Velocity => 2,
            ActionMode::Motor => 4,
        }
    }
}

/// The paper's randomisations (Sec. 3.2), each on or off; they override the walker's own
/// settings: `visual` off gives the default palette, `speed` off a constant half of the
/// maximum speed, `path` off a straight path of the configured length.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Randomisation {
    /// New clothing colours every step.
    pub visual: bool,
    /// A new speed in [0, V_target] every step.
    pub speed: bool,
    /// A new random B-spline path every episode.
    pub path: bool,
}

impl Default for Randomisation {
    fn default() -> Self {
        Self {
            visual: true,
            speed: true,
            path: true,
        }
    }
}

/// Everything that defines the task besides the seed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// A name for reports.
    #[serde(default = "default_name")]
    pub name: String,
    /// Episodes are cut (truncated) after this many control steps.
    #[serde(default = "default_step_limit")]
    pub step_limit: u32,
    /// Control period: one action, one frame, s.
    #[serde(default = "default_control_period")]
    pub control_period: f64,
    /// Physics and low-level control substep, s.
    #[serde(default = "default_substep")]
    pub substep: f64,
    /// Action mode.
    #[serde(default)]
    pub action: ActionMode,
    /// Forward-speed scale C_fb of Eq. 21, m/s.
    #[serde(default = "default_c_fb")]
    pub c_fb: f64,
    /// Yaw-rate scale C_yaw of Eq. 21, rad/s.
    #[serde(default = "default_c_yaw")]
    pub c_yaw: f64,
    /// Altitude the low level holds, m.
    #[serde(default = "default_altitude")]
    pub altitude: f64,
    /// Distance at the start, m (the quadrotor starts this far behind the target).
    #[serde(default = "default_start_distance")]
    pub start_distance: f64,
    /// Episodes end when the distance leaves this band, m (the paper: [2, 4]).
    #[serde(default = "default_band")]
    pub distance_band: [f64; 2],
    /// Reward coefficients.
    #[serde(default)]
    pub reward: RewardConfig,
    /// Vehicle preset of `quad-dynamics` (`hummingbird` or `crazyflie`).
    #[serde(default = "default_vehicle")]
    pub vehicle: String,
    /// The camera.
    #[serde(default)]
    pub camera: CameraConfig,
    /// Sensor noise of the state estimate the low level uses.
    #[serde(default)]
    pub sensors: SensorEstimatorConfig,
    /// The target.
    #[serde(default)]
    pub walker: WalkerConfig,
    /// Randomisation switches.
    #[serde(default)]
    pub randomisation: Randomisation,
    /// Static props.
    #[serde(default)]
    pub props: Vec<Prop>,
    /// Props drawn at random beside the path at every reset, besides the static ones
    /// (none by default, as in the paper).
    #[serde(default)]
    pub random_props: Option<RandomProps>,
    /// Other people (none by default, as in the paper).
    #[serde(default)]
    pub distractors: Option<Distractors>,
    /// Per-episode lighting (none by default: the fixed sun, sky and ground of the paper's
    /// scenes).
    #[serde(default)]
    pub lighting: Option<Lighting>,
    /// Camera effects (exposure, noise, motion blur; all off by default).
    #[serde(default)]
    pub effects: Effects,
    /// `None` (the paper's rule): the episode ends as soon as the target leaves the view or
    /// the distance band. `Some(n)`: it ends once the target has been lost (out of view or
    /// out of the band) for more than `n` consecutive steps (Gym-UnrealCV: 50).
    #[serde(default)]
    pub lost_patience_steps: Option<u32>,
    /// A collision: the quadrotor's centre within this horizontal distance of a person
    /// (the target or a distractor), or inside a prop's footprint at its height, m.
    #[serde(default = "default_collision_radius")]
    pub collision_radius: f64,
    /// Whether a collision ends the episode (EVT-Bench's rule); it is counted either way.
    #[serde(default)]
    pub end_on_collision: bool,
    /// The quadrotor starts facing up to this many degrees away from the target (uniform in
    /// `+-start_bearing_max_deg`; 0: facing it, as in the paper).
    #[serde(default)]
    pub start_bearing_max_deg: f64,
    /// The start distance is drawn uniform in `start_distance +- start_distance_jitter`, m
    /// (0: always `start_distance`, as in the paper). Training scenarios use it so that a
    /// student sees the person close up and the teacher backing off.
    #[serde(default)]
    pub start_distance_jitter: f64,
    /// The oracle's gains for this scenario.
    #[serde(default)]
    pub oracle: OracleGains,
    /// Default seed of runs of this scenario.
    #[serde(default)]
    pub seed: u64,
}

/// Gains of the oracle (the paper's scenarios: chosen on the training scenario).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct OracleGains {
    /// Forward speed per metre of distance error, 1/s.
    pub kp_rho: f64,
    /// Forward speed per metre per second of distance rate, dimensionless.
    pub kd_rho: f64,
    /// Forward speed per metre-second of accumulated distance error, 1/s^2 (0: none; a
    /// target faster than the proportional term alone can follow within the band needs it).
    pub ki_rho: f64,
    /// Yaw rate per radian of bearing, 1/s.
    pub kp_phi: f64,
    /// Clearance from people other than the target, m: one nearer than this pushes the
    /// vehicle away along its heading (0: off, the paper's oracle, which ignores them).
    pub clear_radius: f64,
    /// Forward speed away from that person per metre inside `clear_radius`, 1/s.
    pub k_clear: f64,
}

impl Default for OracleGains {
    fn default() -> Self {
        Self {
            kp_rho: 1.2,
            kd_rho: 0.6,
            ki_rho: 0.0,
            kp_phi: 1.5,
            clear_radius: 0.0,
            k_clear: 0.0,
        }
    }
}

impl OracleGains {
    /// These gains keeping `radius` m from other people with gain `k` (see
    /// [`OracleGains::clear_radius`]).
    pub fn with_clearance(self, radius: f64, k: f64) -> Self {
        Self {
            clear_radius: radius,
            k_clear: k,
            ..self
        }
    }
}

fn default_name() -> String {
    "unnamed".into()
}
fn default_step_limit() -> u32 {
    2000
}
fn default_control_period() -> f64 {
    0.05
}
fn default_substep() -> f64 {
    0.002
}
fn default_c_fb() -> f64 {
    0.8
}
fn default_c_yaw() -> f64 {
    0.1
}
fn default_altitude() -> f64 {
    2.0
}
fn default_start_distance() -> f64 {
    3.0
}
fn default_band() -> [f64; 2] {
    [2.0, 4.0]
}
fn default_collision_radius() -> f64 {
    1.0
}
fn default_vehicle() -> String {
    "hummingbird".into()
}

impl Default for Scenario {
    /// The paper's training scenario (Sec. 4.1.1).
    fn default() -> Self {
        toml::from_str("").expect("every field has a default")
    }
}

/// The scenarios shipped inside the crate (name, TOML text): they load by name from any
/// working directory, after `cargo install` too.
pub const SHIPPED: [(&str, &str); 24] = [
    ("train", include_str!("../scenarios/train.toml")),
    ("eval-25m", include_str!("../scenarios/eval-25m.toml")),
    (
        "eval-25m-fixed-colours",
        include_str!("../scenarios/eval-25m-fixed-colours.toml"),
    ),
    (
        "train-varied",
        include_str!("../scenarios/train-varied.toml"),
    ),
    (
        "train-steady",
        include_str!("../scenarios/train-steady.toml"),
    ),
    (
        "suite-single",
        include_str!("../scenarios/suite-single.toml"),
    ),
    (
        "suite-hairpin",
        include_str!("../scenarios/suite-hairpin.toml"),
    ),
    (
        "suite-distractors",
        include_str!("../scenarios/suite-distractors.toml"),
    ),
    (
        "suite-lookalike",
        include_str!("../scenarios/suite-lookalike.toml"),
    ),
    (
        "suite-occlusion-light",
        include_str!("../scenarios/suite-occlusion-light.toml"),
    ),
    (
        "realistic-walk",
        include_str!("../scenarios/realistic-walk.toml"),
    ),
    (
        "realistic-hairpin",
        include_str!("../scenarios/realistic-hairpin.toml"),
    ),
    (
        "realistic-crowd",
        include_str!("../scenarios/realistic-crowd.toml"),
    ),
    (
        "realistic-lookalike",
        include_str!("../scenarios/realistic-lookalike.toml"),
    ),
    (
        "realistic-clutter",
        include_str!("../scenarios/realistic-clutter.toml"),
    ),
    (
        "realistic-paper",
        include_str!("../scenarios/realistic-paper.toml"),
    ),
    (
        "realistic-stops",
        include_str!("../scenarios/realistic-stops.toml"),
    ),
    (
        "realistic-close",
        include_str!("../scenarios/realistic-close.toml"),
    ),
    (
        "realistic-ground",
        include_str!("../scenarios/realistic-ground.toml"),
    ),
    (
        "realistic-tiles",
        include_str!("../scenarios/realistic-tiles.toml"),
    ),
    (
        "realistic-walk-lit",
        include_str!("../scenarios/realistic-walk-lit.toml"),
    ),
    (
        "realistic-hairpin-lit",
        include_str!("../scenarios/realistic-hairpin-lit.toml"),
    ),
    (
        "realistic-crowd-lit",
        include_str!("../scenarios/realistic-crowd-lit.toml"),
    ),
    (
        "realistic-lookalike-lit",
        include_str!("../scenarios/realistic-lookalike-lit.toml"),
    ),
];

impl Scenario {
    /// Parses a scenario; errors name the key and the file (`what`).
    pub fn from_toml_str(text: &str, what: &str) -> Result<Self> {
        let s: Self = toml::from_str(text).map_err(|e| Error::Scenario {
            file: what.to_string(),
            message: e.to_string(),
        })?;
        s.validate().map_err(|e| Error::Scenario {
            file: what.to_string(),
            message: e.to_string(),
        })?;
        Ok(s)
    }

    /// Reads a scenario file.
    pub fn from_path(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|e| Error::Scenario {
            file: path.display().to_string(),
            message: e.to_string(),
        })?;
        Self::from_toml_str(&text, &path.display().to_string())
    }

    /// A scenario shipped inside the crate, by name ([`SHIPPED`]); `None` for another name.
    pub fn shipped(name: &str) -> Option<Result<Self>> {
        SHIPPED
            .iter()
            .find(|(n, _)| *n == name)
            .map(|(n, text)| Self::from_toml_str(text, &format!("shipped scenario `{n}`")))
    }

    /// A scenario named by `spec`: a shipped name (`train`, `eval-25m`, ...: a bare name
    /// without `.toml`), or a TOML file, a relative one taken relative to `base` when given
    /// (the directory of the config file that names it) and to the working directory
    /// otherwise. A bare name that is neither shipped nor a file is an error that lists the
    /// shipped names.
    pub fn load(spec: impl AsRef<Path>, base: Option<&Path>) -> Result<Self> {
        let spec = spec.as_ref();
        let bare = spec.components().count() == 1 && spec.extension().is_none();
        if bare
            && let Some(name) = spec.to_str()
            && let Some(sc) = Self::shipped(name)
        {
            return sc;
        }
        let path = match base {
            Some(b) if spec.is_relative() => b.join(spec),
            _ => spec.to_path_buf(),
        };
        if bare && !path.exists() {
            return Err(Error::Scenario {
                file: spec.display().to_string(),
                message: format!(
                    "no shipped scenario of that name ({}) and no such file",
                    SHIPPED.map(|(n, _)| n).join(", ")
                ),
            });
        }
        Self::from_path(path)
    }

    /// Checks the settings (and the walker's and camera's).
    pub fn validate(&self) -> Result<()> {
        let bad = |key: &str, why: String| Err(Error::Config(format!("`{key}`: {why}")));
        if !(self.control_period.is_finite()
            && self.control_period > 0.0
            && self.control_period <= 1.0)
        {
            return bad(
                "control_period",
                format!("must be in (0, 1] s, got {}", self.control_period),
            );
        }
        if !(self.substep.is_finite() && self.substep > 0.0 && self.substep <= self.control_period)
        {
            return bad(
                "substep",
                format!("must be in (0, control_period], got {}", self.substep),
            );
        }
        if self.step_limit == 0 {
            return bad("step_limit", "must be positive".into());
        }
        for (k, v) in [
            ("c_fb", self.c_fb),
            ("c_yaw", self.c_yaw),
            ("altitude", self.altitude),
            ("start_distance", self.start_distance),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return bad(k, format!("must be finite and positive, got {v}"));
            }
        }
        let [lo, hi] = self.distance_band;
        if !(lo.is_finite() && hi.is_finite() && 0.0 < lo && lo < hi) {
            return bad(
                "distance_band",
                format!("need 0 < low < high, got [{lo}, {hi}]"),
            );
        }
        quad_dynamics::QuadParams::preset(&self.vehicle)
            .map_err(|e| Error::Config(format!("`vehicle`: {e}")))?;
        self.camera
            .validate()
            .map_err(|e| Error::Config(format!("`camera`: {e}")))?;
        self.effective_walker()
            .validate()
            .map_err(|e| Error::Config(format!("`walker`: {e}")))?;
        if let Some(r) = &self.random_props {
            r.validate()?;
        }
        for (i, p) in self.props.iter().enumerate() {
            p.validate()
                .map_err(|e| Error::Config(format!("`props[{i}]`: {e}")))?;
        }
        let r = &self.reward;
        for (k, v) in [
            ("reward.alpha1", r.alpha1),
            ("reward.alpha2", r.alpha2),
            ("reward.beta1", r.beta1),
            ("reward.beta2", r.beta2),
            ("reward.rho_d", r.rho_d),
        ] {
            if !v.is_finite() || ((k.contains("beta") || k.contains("rho_d")) && v <= 0.0) {
                return bad(
                    k,
                    format!("must be finite (and positive for a scale), got {v}"),
                );
            }
        }
        quad_pid::SensorEstimator::new(self.sensors, 0)
            .map_err(|e| Error::Config(format!("`sensors`: {e}")))?;
        if let Some(d) = &self.distractors {
            d.validate(self.step_limit as f64 * self.control_period)?;
        }
        if let Some(l) = &self.lighting {
            l.validate()?;
        }
        self.effects
            .validate()
            .map_err(|e| Error::Config(format!("`effects`: {e}")))?;
        if !(self.collision_radius.is_finite() && self.collision_radius >= 0.0) {
            return bad(
                "collision_radius",
                format!(
                    "must be finite and non-negative, got {}",
                    self.collision_radius
                ),
            );
        }
        if !(self.start_distance_jitter.is_finite()
            && self.start_distance_jitter >= 0.0
            && self.start_distance - self.start_distance_jitter > 0.0)
        {
            return bad(
                "start_distance_jitter",
                format!(
                    "must be finite, at least 0 and below start_distance ({}), got {}",
                    self.start_distance, self.start_distance_jitter
                ),
            );
        }
        if !(self.start_bearing_max_deg.is_finite()
            && (0.0..=180.0).contains(&self.start_bearing_max_deg))
        {
            return bad(
                "start_bearing_max_deg",
                format!("must be in [0, 180], got {}", self.start_bearing_max_deg),
            );
        }
        let g = &self.oracle;
        for (k, v) in [
            ("oracle.kp_rho", g.kp_rho),
            ("oracle.kd_rho", g.kd_rho),
            ("oracle.ki_rho", g.ki_rho),
            ("oracle.kp_phi", g.kp_phi),
            ("oracle.clear_radius", g.clear_radius),
            ("oracle.k_clear", g.k_clear),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return bad(k, format!("must be finite and non-negative, got {v}"));
            }
        }
        Ok(())
    }

    /// The walker with the randomisation switches applied.
    pub fn effective_walker(&self) -> WalkerConfig {
        let mut w = self.walker.clone();
        let r = self.randomisation;
        if !r.visual {
            w.appearance = match w.appearance {
                Appearance::Fixed { palette } => Appearance::Fixed { palette },
                _ => Appearance::Fixed {
                    palette: Palette::default(),
                },
            };
        }
        if !r.speed
            && let SpeedProfile::Random { max } | SpeedProfile::RandomSegments { max, .. } = w.speed
        {
            w.speed = SpeedProfile::Constant { speed: 0.5 * max };
        }
        if !r.path
            && let PathSpec::Random(cfg) = &w.path
        {
            let start = glam::DVec2::from(cfg.start);
            let end = start + glam::DVec2::from_angle(cfg.heading) * cfg.length;
            w.path = PathSpec::Waypoints {
                points: vec![start.to_array(), end.to_array()],
            };
        }
        w
    }
}
