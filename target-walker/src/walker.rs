//! The [`TargetMotion`] trait and the [`Walker`] that implements it.

use glam::{DVec2, DVec3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::appearance::{Appearance, Palette};
use crate::body::{BodyConfig, PRIMITIVES, Primitive, Shape};
use crate::error::{Error, Result};
use crate::path::{HairpinPathConfig, Path, RandomPathConfig};
use crate::speed::{SpeedProfile, SpeedState};

/// Where the path comes from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "kind", deny_unknown_fields)]
pub enum PathSpec {
    /// A new random path at every reset (the paper's path randomisation).
    Random(RandomPathConfig),
    /// A new random path with hairpin turns at every reset: the person walks away, turns
    /// round and walks back towards and past the camera.
    Hairpin(HairpinPathConfig),
    /// A fixed path: the control polygon of a clamped cubic B-spline (world x, y in m). The
    /// path starts at the first point, ends at the last and is pulled towards the others.
    Waypoints {
        /// The control points, m.
        points: Vec<[f64; 2]>,
    },
}

impl Default for PathSpec {
    fn default() -> Self {
        PathSpec::Random(RandomPathConfig::default())
    }
}

/// Everything that defines a walker. `Default` is the paper's training target: a random
/// 10 m path through 8 random control points, a new speed in [0, 0.5] m/s and new colours
/// every step, a 1.7 m person.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WalkerConfig {
    /// The path.
    #[serde(default)]
    pub path: PathSpec,
    /// The walking speed.
    #[serde(default)]
    pub speed: SpeedProfile,
    /// The colours.
    #[serde(default = "paper_appearance")]
    pub appearance: Appearance,
    /// The body.
    #[serde(default)]
    pub body: BodyConfig,
}

fn paper_appearance() -> Appearance {
    Appearance::RandomPerStep
}

impl Default for WalkerConfig {
    fn default() -> Self {
        Self {
            path: PathSpec::default(),
            speed: SpeedProfile::default(),
            appearance: paper_appearance(),
            body: BodyConfig::default(),
        }
    }
}

impl WalkerConfig {
    /// Checks every setting (a waypoint path is built once to check it).
    pub fn validate(&self) -> Result<()> {
        self.speed.validate()?;
        self.body.validate()?;
        match &self.path {
            PathSpec::Random(r) => r.validate(),
            PathSpec::Hairpin(h) => h.validate(),
            PathSpec::Waypoints { points } => Path::from_waypoints(&to_points(points)).map(|_| ()),
        }
    }

    /// Parses a TOML walker description (unknown keys rejected) and validates it.
    pub fn from_toml_str(text: &str) -> Result<Self> {
        let c: Self = toml::from_str(text).map_err(|e| Error::Parse {
            what: "walker config (TOML)".into(),
            message: e.to_string(),
        })?;
        c.validate()?;
        Ok(c)
    }

    /// Reads a TOML walker description.
    pub fn from_path(path: impl AsRef<std::path::Path>) -> Result<Self> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|source| Error::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Self::from_toml_str(&text).map_err(|e| match e {
            Error::Parse { message, .. } => Error::Parse {
                what: path.display().to_string(),
                message,
            },
            other => other,
        })
    }
}

fn to_points(points: &[[f64; 2]]) -> Vec<DVec2> {
    points.iter().map(|p| DVec2::from(*p)).collect()
}

/// The target at one instant.
#[derive(Debug, Clone, PartialEq)]
pub struct TargetState {
    /// Ground point between the feet, world frame, m (z = 0).
    pub position: DVec3,
    /// Walking direction, rad (counter-clockwise from world x).
    pub heading: f64,
    /// Speed of the last step, m/s.
    pub speed: f64,
    /// Distance walked along the path, m.
    pub distance: f64,
    /// Time since reset, s.
    pub time: f64,
    /// Gait phase, rad in [0, 2 pi), driven by the walked distance.
    pub gait_phase: f64,
    /// Current colours.
    pub palette: Palette,
    /// The posed primitives of the target (the walker's: its [`PRIMITIVES`] body parts;
    /// a target of your own may have any number).
    pub parts: Vec<Primitive>,
    /// The end of the path is reached.
    pub finished: bool,
}

impl TargetState {
    /// A body standing still at `position` facing `heading` (gait phase 0, nothing
    /// walked): the starting state of a [`TargetMotion`] of your own.
    pub fn standing(body: &BodyConfig, position: DVec3, heading: f64, palette: Palette) -> Self {
        let mut s = Self {
            position,
            heading,
            speed: 0.0,
            distance: 0.0,
            time: 0.0,
            gait_phase: 0.0,
            palette,
            parts: Vec::with_capacity(PRIMITIVES),
            finished: false,
        };
        body.pose(position, heading, 0.0, &s.palette, &mut s.parts);
        s
    }

    /// The lowest point of the body, m (0 when standing on the ground).
    pub fn min_z(&self) -> f64 {
        self.parts
            .iter()
            .map(|p| p.shape.min_z())
            .fold(f64::INFINITY, f64::min)
    }

    /// The highest point of the body, m.
    pub fn max_z(&self) -> f64 {
        self.parts
            .iter()
            .map(|p| match p.shape {
                Shape::Sphere { center, radius } => center.z + radius,
                Shape::Capsule { a, b, radius } => a.z.max(b.z) + radius,
                Shape::Cuboid {
                    center,
                    half_extents,
                    ..
                } => center.z + half_extents.length(),
            })
            .fold(f64::NEG_INFINITY, f64::max)
    }
}

/// A moving target: reset with a seed, stepped in time.
pub trait TargetMotion {
    /// Starts a new episode; all randomness of the episode derives from `seed`.
    fn reset(&mut self, seed: u64) -> Result<()>;

    /// Advances by `dt` seconds (finite and positive). Stepping a finished target keeps it
    /// at the end.
    fn step(&mut self, dt: f64) -> Result<()>;

    /// The current state.
    fn state(&self) -> &TargetState;

    /// Whether the end is reached.
    fn finished(&self) -> bool {
        self.state().finished
    }

    /// The point whose projection must stay in the camera's image, world frame, m
    /// (default: halfway up the posed parts, above the ground point).
    fn centre(&self) -> DVec3 {
        let s = self.state();
        DVec3::new(s.position.x, s.position.y, 0.5 * (s.min_z() + s.max_z()))
    }
}

impl<T: TargetMotion + ?Sized> TargetMotion for &mut T {
    fn reset(&mut self, seed: u64) -> Result<()> {
        (**self).reset(seed)
    }
    fn step(&mut self, dt: f64) -> Result<()> {
        (**self).step(dt)
    }
    fn state(&self) -> &TargetState {
        (**self).state()
    }
    fn finished(&self) -> bool {
        (**self).finished()
    }
    fn centre(&self) -> DVec3 {
        (**self).centre()
    }
}

impl<T: TargetMotion + ?Sized> TargetMotion for Box<T> {
    fn reset(&mut self, seed: u64) -> Result<()> {
        (**self).reset(seed)
    }
    fn step(&mut self, dt: f64) -> Result<()> {
        (**self).step(dt)
    }
    fn state(&self) -> &TargetState {
        (**self).state()
    }
    fn finished(&self) -> bool {
        (**self).finished()
    }
    fn centre(&self) -> DVec3 {
        (**self).centre()
    }
}

/// A person walking a path at exact arc length.
#[derive(Debug, Clone)]
pub struct Walker {
    config: WalkerConfig,
    path: Path,
    rng: ChaCha8Rng,
    cursor: usize,
    speed_state: SpeedState,
    state: TargetState,
}

impl Walker {
    /// A walker; its first episode is that of `reset(0)`.
    pub fn new(config: WalkerConfig) -> Result<Self> {
        config.validate()?;
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        let path = build_path(&config.path, &mut rng)?;
        let state = TargetState::standing(&config.body, DVec3::ZERO, 0.0, Palette::default());
        let mut w = Self {
            config,
            path,
            rng,
            cursor: 0,
            speed_state: SpeedState::default(),
            state,
        };
        w.reset(0)?;
        Ok(w)
    }

    /// The configuration.
    pub fn config(&self) -> &WalkerConfig {
        &self.config
    }

    /// The path of the current episode.
    pub fn path(&self) -> &Path {
        &self.path
    }

    fn update_pose(&mut self) {
        let s = self.state.distance;
        self.cursor = self.path.locate(s, self.cursor);
        let u = self.path.param_at(s, self.cursor);
        let (p, d, _) = self.path.spline().eval_all(u);
        let st = &mut self.state;
        st.position = DVec3::new(p.x, p.y, 0.0);
        st.heading = d.y.atan2(d.x);
        st.gait_phase = self.config.body.gait_phase(s);
        let facing = d * (1.0 / d.length());
        self.config.body.pose_facing(
            st.position,
            facing,
            st.gait_phase,
            &st.palette,
            &mut st.parts,
        );
    }
}

fn build_path(spec: &PathSpec, rng: &mut ChaCha8Rng) -> Result<Path> {
    match spec {
        PathSpec::Random(r) => Path::random(r, rng),
        PathSpec::Hairpin(h) => Path::from_waypoints(&h.sample_waypoints(rng)?),
        PathSpec::Waypoints { points } => Path::from_waypoints(&to_points(points)),
    }
}

impl TargetMotion for Walker {
    fn reset(&mut self, seed: u64) -> Result<()> {
        self.rng = ChaCha8Rng::seed_from_u64(seed);
        if let PathSpec::Random(_) | PathSpec::Hairpin(_) = self.config.path {
            self.path = build_path(&self.config.path, &mut self.rng)?;
        }
        self.state.palette = match self.config.appearance {
            Appearance::Fixed { palette } => palette,
            Appearance::RandomPerEpisode | Appearance::RandomPerStep => {
                Palette::random(&mut self.rng)
            }
        };
        self.state.distance = 0.0;
        self.state.time = 0.0;
        self.state.speed = 0.0;
        self.state.finished = false;
        self.cursor = 0;
        self.speed_state = SpeedState::default();
        self.update_pose();
        Ok(())
    }

    /// The torso, at 0.68 of the standing height.
    fn centre(&self) -> DVec3 {
        let p = self.state.position;
        DVec3::new(p.x, p.y, 0.68 * self.config.body.height)
    }

    fn step(&mut self, dt: f64) -> Result<()> {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(crate::error::invalid(
                "dt",
                format!("must be finite and positive, got {dt}"),
            ));
        }
        let speed = self
            .config
            .speed
            .speed(self.state.time, &mut self.speed_state, &mut self.rng);
        if let Appearance::RandomPerStep = self.config.appearance {
            self.state.palette = Palette::random(&mut self.rng);
        }
        let len = self.path.length();
        let st = &mut self.state;
        st.time += dt;
        if st.finished {
            st.speed = 0.0;
        } else {
            st.speed = speed;
            st.distance += speed * dt;
            if st.distance >= len {
                st.distance = len;
                st.finished = true;
            }
        }
        self.update_pose();
        Ok(())
    }

    fn state(&self) -> &TargetState {
        &self.state
    }
}
