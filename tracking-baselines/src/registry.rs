//! [`ControllerSpec`]: every controller by the name the command line, the experiments and
//! Python use: parse one from a string, list them, build one for a scenario, fly it on a
//! set of seeds.
//!
//! A new passive tracker is one file and one line in [`TRACKERS`] (it then exists both as
//! a tracker, `track --tracker NAME`, and as a three-stage controller, `--controller
//! NAME`); a new controller of another kind is one file and one line in [`CONTROLLERS`].
//! Shipped networks are found by their file stem in `models/` ([`shipped_models`]). Any of
//! them followed by [`GUARD_SUFFIX`] (`realistic+guard`) flies behind the depth image's
//! collision guard ([`DepthGuard`], its defaults).

use std::path::{Path, PathBuf};

use tracking_env::episode::{EpisodeMetrics, run_episode};
use tracking_env::error::{Error, Result};
use tracking_env::{DepthGuard, Guarded, HighLevel, Hover, Oracle, Scenario, TrackingEnv};

use crate::learned::{LearnedController, shipped_model, shipped_models};
use crate::mil::{MilImage, MilParams};
use crate::{Kcf, Mil, ThreeStageController, ThreeStageGains, Tracker};

/// A named passive tracker: `make` builds it with its users' defaults.
#[derive(Debug, Clone, Copy)]
pub struct TrackerEntry {
    /// The name (`kcf`), as `track --tracker` and `rollout --controller` spell it.
    pub name: &'static str,
    /// One line for `--help` and listings.
    pub about: &'static str,
    /// Builds a fresh tracker.
    pub make: fn() -> Box<dyn Tracker + Send>,
}

/// A named controller that is not a tracker with the high-level PID, nor a network.
#[derive(Debug, Clone, Copy)]
pub struct ControllerEntry {
    /// The name (`oracle`).
    pub name: &'static str,
    /// One line for `--help` and listings.
    pub about: &'static str,
    /// Builds it for a scenario's limits.
    pub make: fn(&Scenario) -> Box<dyn HighLevel + Send>,
}

/// The passive trackers; each is also a three-stage controller of the same name.
pub const TRACKERS: &[TrackerEntry] = &[
    TrackerEntry {
        name: "kcf",
        about: "KCF (OpenCV's defaults) + high-level PID: the paper's three-stage baseline",
        make: || Box::new(Kcf::default()),
    },
    TrackerEntry {
        name: "mil",
        about: "MIL (OpenCV's defaults, on the colour frame's blue channel as OpenCV's users feed it) + high-level PID",
        make: || Box::new(Mil::default()),
    },
    TrackerEntry {
        name: "mil-grey",
        about: "MIL on the grey frame (what a user who converts to grey first gets) + high-level PID",
        make: || {
            Box::new(Mil::new(MilParams {
                image: MilImage::Luma,
                ..MilParams::default()
            }))
        },
    },
];

/// The controllers besides the three-stage ones and the networks.
pub const CONTROLLERS: &[ControllerEntry] = &[
    ControllerEntry {
        name: "oracle",
        about: "a PID on the true distance and bearing (privileged: the simulator's state)",
        make: |sc| Box::new(Oracle::for_scenario(sc)),
    },
    ControllerEntry {
        name: "oracle-clear",
        about: "the oracle keeping 2 m from people other than the target (2 m/s per m inside; privileged: backs away along its heading)",
        make: |sc| Box::new(Oracle::new(sc, sc.oracle.with_clearance(2.0, 2.0))),
    },
    ControllerEntry {
        name: "hover",
        about: "zero commands (hover in place): the floor a tracker has to beat",
        make: |_| Box::new(Hover),
    },
];

/// The suffix that puts a controller behind the [`DepthGuard`]: `kcf+guard`.
pub const GUARD_SUFFIX: &str = "+guard";

/// A controller, by name.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum ControllerSpec {
    /// One of [`CONTROLLERS`].
    Builtin(&'static str),
    /// One of [`TRACKERS`] with the high-level PID ([`ThreeStageController`]).
    ThreeStage(&'static str),
    /// A network checkpoint (deterministic actions): a shipped model by its file stem, or
    /// a `.safetensors` file given by path.
    Model {
        /// Its name in reports (the file stem).
        name: String,
        /// The checkpoint.
        path: PathBuf,
    },
    /// Another controller behind the [`DepthGuard`] (its defaults).
    Guarded {
        /// Its name in reports: the other's with [`GUARD_SUFFIX`].
        name: String,
        /// The controller whose forward command is capped (never itself guarded).
        inner: Box<ControllerSpec>,
    },
}

impl std::fmt::Display for ControllerSpec {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for ControllerSpec {
    type Err = Error;

    /// A built-in or tracker name, a shipped model's stem (`learned`, `distilled`), or a
    /// path to a `.safetensors` checkpoint.
    fn from_str(s: &str) -> Result<Self> {
        if let Some(base) = s.strip_suffix(GUARD_SUFFIX) {
            let inner: Self = base.parse()?;
            if matches!(inner, Self::Guarded { .. }) {
                return Err(Error::Config(format!("`{s}`: one guard is enough")));
            }
            return Ok(Self::Guarded {
                name: s.to_string(),
                inner: Box::new(inner),
            });
        }
        if let Some(e) = CONTROLLERS.iter().find(|e| e.name == s) {
            return Ok(Self::Builtin(e.name));
        }
        if let Some(e) = TRACKERS.iter().find(|e| e.name == s) {
            return Ok(Self::ThreeStage(e.name));
        }
        if s.ends_with(".safetensors") {
            return Self::model(Path::new(s));
        }
        match shipped_model(s) {
            Ok(path) => Ok(Self::Model {
                name: s.to_string(),
                path,
            }),
            Err(_) => Err(Error::Config(format!(
                "unknown controller `{s}` (one of {}, or a .safetensors checkpoint; any of them \
                 with `{GUARD_SUFFIX}` behind the depth guard)",
                Self::names().join(", ")
            ))),
        }
    }
}

impl ControllerSpec {
    /// The network checkpoint at `path`, named by its file stem.
    pub fn model(path: &Path) -> Result<Self> {
        let name = path
            .file_stem()
            .and_then(|s| s.to_str())
            .filter(|s| !s.is_empty())
            .ok_or_else(|| Error::Config(format!("no model name in {}", path.display())))?;
        Ok(Self::Model {
            name: name.to_string(),
            path: path.to_path_buf(),
        })
    }

    /// The name reports and the command line use.
    pub fn name(&self) -> &str {
        match self {
            Self::Builtin(n) | Self::ThreeStage(n) => n,
            Self::Model { name, .. } | Self::Guarded { name, .. } => name,
        }
    }

    /// The checkpoint of a network controller, guarded or not.
    pub fn model_path(&self) -> Option<&Path> {
        match self {
            Self::Model { path, .. } => Some(path),
            Self::Guarded { inner, .. } => inner.model_path(),
            _ => None,
        }
    }

    /// Every controller there is here: the shipped models found, the three-stage
    /// controllers, then the built-ins.
    pub fn all() -> Vec<Self> {
        let models = shipped_models().into_iter().filter_map(|m| m.parse().ok());
        models
            .chain(TRACKERS.iter().map(|e| Self::ThreeStage(e.name)))
            .chain(CONTROLLERS.iter().map(|e| Self::Builtin(e.name)))
            .collect()
    }

    /// The names of [`ControllerSpec::all`].
    pub fn names() -> Vec<String> {
        Self::all().iter().map(|c| c.name().to_string()).collect()
    }

    /// One line about the controller.
    pub fn about(&self) -> String {
        match self {
            Self::Builtin(n) => CONTROLLERS.iter().find(|e| e.name == *n).map(|e| e.about),
            Self::ThreeStage(n) => TRACKERS.iter().find(|e| e.name == *n).map(|e| e.about),
            Self::Model { .. } => None,
            Self::Guarded { inner, .. } => {
                return format!(
                    "{}, behind the depth image's collision guard",
                    inner.about()
                );
            }
        }
        .map_or_else(
            || match self {
                Self::Model { path, .. } => format!("the network {}", path.display()),
                _ => String::new(),
            },
            str::to_string,
        )
    }

    /// Whether it needs the simulator's true state (and so cannot fly a vehicle).
    pub fn privileged(&self) -> bool {
        match self {
            Self::Builtin(n) => CONTROLLERS
                .iter()
                .find(|e| e.name == *n)
                .is_some_and(|e| (e.make)(&Scenario::default()).privileged()),
            Self::Guarded { inner, .. } => inner.privileged(),
            _ => false,
        }
    }

    /// The controller for `scenario`'s limits (a network is loaded from its checkpoint:
    /// a typed error for a missing or damaged file).
    pub fn build(&self, scenario: &Scenario) -> Result<Box<dyn HighLevel + Send>> {
        match self {
            Self::Builtin(n) => CONTROLLERS
                .iter()
                .find(|e| e.name == *n)
                .map(|e| (e.make)(scenario))
                .ok_or_else(|| Error::Config(format!("unknown controller `{n}`"))),
            Self::ThreeStage(n) => Ok(Box::new(ThreeStageController::new(
                Self::tracker(n)?,
                scenario,
                ThreeStageGains::for_scenario(scenario),
            ))),
            Self::Model { path, .. } => Ok(Box::new(Self::load(path)?.for_scenario(scenario))),
            Self::Guarded { inner, .. } => Ok(Box::new(Guarded::new(
                inner.build(scenario)?,
                DepthGuard::default(),
                scenario,
            )?)),
        }
    }

    /// A fresh passive tracker by name (one of [`TRACKERS`]).
    pub fn tracker(name: &str) -> Result<Box<dyn Tracker + Send>> {
        TRACKERS
            .iter()
            .find(|e| e.name == name)
            .map(|e| (e.make)())
            .ok_or_else(|| {
                Error::Config(format!(
                    "unknown tracker `{name}` (one of {})",
                    TRACKERS
                        .iter()
                        .map(|e| e.name)
                        .collect::<Vec<_>>()
                        .join(", ")
                ))
            })
    }

    fn load(path: &Path) -> Result<LearnedController> {
        LearnedController::load(path)
    }

    /// One episode per seed `seeds[k]` (numbered `k`) on `scenario`, `done` called after
    /// each. A network flies them all in lock-step through one batched forward pass per
    /// step (the same episodes as one at a time, up to the batch's float rounding); every
    /// other controller flies them one after another.
    pub fn episodes(
        &self,
        scenario: &Scenario,
        seeds: &[u64],
        done: &mut dyn FnMut(&EpisodeMetrics),
    ) -> Result<Vec<EpisodeMetrics>> {
        let network = match self {
            Self::Model { path, .. } => Some((path, None)),
            Self::Guarded { inner, .. } => match inner.as_ref() {
                Self::Model { path, .. } => Some((path, Some(DepthGuard::default()))),
                _ => None,
            },
            _ => None,
        };
        if let Some((path, guard)) = network {
            let eps = Self::load(path)?.evaluate_guarded(scenario, seeds, guard.as_ref())?;
            eps.iter().for_each(&mut *done);
            return Ok(eps);
        }
        let mut env = TrackingEnv::new(scenario.clone())?;
        let mut ctrl = self.build(scenario)?;
        let mut eps = Vec::with_capacity(seeds.len());
        for (k, &seed) in seeds.iter().enumerate() {
            let m = run_episode(&mut env, ctrl.as_mut(), k, seed, None)?;
            done(&m);
            eps.push(m);
        }
        Ok(eps)
    }
}
