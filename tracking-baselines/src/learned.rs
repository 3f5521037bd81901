//! [`LearnedController`]: a trained network flying the task on its camera frames, one
//! episode or a batch of episodes at once through the same forward pass ([`act_batch`]),
//! and where the shipped models are found ([`shipped_model`]).

use std::path::{Path, PathBuf};

use rl_policy::{Actor, FastNet, Sampling};
use serde::{Deserialize, Serialize};
use tracking_env::episode::{EpisodeMetrics, run_batched};
use tracking_env::error::{Error, Result};
use tracking_env::{ControlInput, DepthGuard, FrameStack, HighLevel, Scenario, Sensors};

/// The shipped paper-method model's name (`models/learned.safetensors`).
pub const DEFAULT_MODEL: &str = "learned";

/// The shipped teacher-student model's name (`models/distilled.safetensors`).
pub const DISTILLED_MODEL: &str = "distilled";

/// The key of a checkpoint sidecar's `extra` holding the [`CommandScales`] the network's
/// normalised commands were learned at (written by `tracking-bench train` and `distill`).
pub const COMMAND_SCALES_KEY: &str = "command_scales";

/// The key of a checkpoint sidecar's `extra` holding the [`FrameStack`] the network reads
/// (written by `tracking-bench train` and `distill`; absent means the paper's three frames).
pub const FRAME_STACK_KEY: &str = "frame_stack";

/// The frame stack a sidecar records ([`FRAME_STACK_KEY`]), the paper's when it records
/// none; an error for a malformed record.
pub fn frame_stack_of(sidecar: &rl_policy::Sidecar) -> Result<FrameStack> {
    match sidecar.extra.get(FRAME_STACK_KEY) {
        None => Ok(FrameStack::PAPER),
        Some(v) => {
            let stack: FrameStack = serde_json::from_value(v.clone()).map_err(|e| {
                Error::Config(format!(
                    "the sidecar's `{FRAME_STACK_KEY}` is malformed: {e}"
                ))
            })?;
            stack
                .validate()
                .map_err(|e| Error::Config(format!("the sidecar's `{FRAME_STACK_KEY}`: {e}")))?;
            Ok(stack)
        }
    }
}

/// The full-scale commands a normalised action of 1 means (Eq. 21: `V_fb = a_1 C_fb`,
/// `V_yaw = a_2 C_yaw`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CommandScales {
    /// Forward speed at `a_1 = 1`, m/s.
    pub c_fb: f64,
    /// Yaw rate at `a_2 = 1`, rad/s.
    pub c_yaw: f64,
}

impl CommandScales {
    /// A scenario's scales.
    pub fn of(scenario: &Scenario) -> Self {
        Self {
            c_fb: scenario.c_fb,
            c_yaw: scenario.c_yaw,
        }
    }

    /// The scales recorded in a sidecar's `extra` ([`COMMAND_SCALES_KEY`]); `None` for a
    /// checkpoint that records none (its actions are fractions of whatever scenario flies
    /// it), an error for a malformed or non-positive record.
    pub fn from_sidecar(sidecar: &rl_policy::Sidecar) -> Result<Option<Self>> {
        let Some(v) = sidecar.extra.get(COMMAND_SCALES_KEY) else {
            return Ok(None);
        };
        let s: Self = serde_json::from_value(v.clone()).map_err(|e| {
            Error::Config(format!(
                "the sidecar's `{COMMAND_SCALES_KEY}` is malformed: {e}"
            ))
        })?;
        if !(s.c_fb.is_finite() && s.c_fb > 0.0 && s.c_yaw.is_finite() && s.c_yaw > 0.0) {
            return Err(Error::Config(format!(
                "the sidecar's `{COMMAND_SCALES_KEY}` must be positive and finite, got {s:?}"
            )));
        }
        Ok(Some(s))
    }

    /// Rewrites normalised actions (pairs `[a_fb, a_yaw]`) learned at `self` as fractions of
    /// `to`, clipped to [-1, 1]: the same physical command where `to` allows it.
    pub fn convert(&self, to: &Self, actions: &mut [f32]) {
        let k = [self.c_fb / to.c_fb, self.c_yaw / to.c_yaw];
        for pair in actions.chunks_mut(2) {
            for (a, k) in pair.iter_mut().zip(k) {
                *a = ((*a as f64) * k).clamp(-1.0, 1.0) as f32;
            }
        }
    }
}

/// Episodes [`evaluate`] flies in lock-step (one network batch per step).
pub const EVAL_LANES: usize = 32;

/// The folders a shipped model is looked for in, in order: `$TRACKING_BENCH_MODELS`,
/// `models/` under the working directory, and the `models/` of the checkout the crate was
/// built from (so `cargo run` finds them from any directory).
pub fn model_dirs() -> Vec<PathBuf> {
    let mut v = Vec::new();
    if let Some(d) = std::env::var_os("TRACKING_BENCH_MODELS") {
        v.push(PathBuf::from(d));
    }
    v.push(PathBuf::from("models"));
    v.push(Path::new(env!("CARGO_MANIFEST_DIR")).join("../models"));
    v
}

/// The checkpoint of a shipped model by name (`learned`, `distilled`, ...), the first found
/// in [`model_dirs`]; an error naming every folder searched otherwise.
pub fn shipped_model(name: &str) -> Result<PathBuf> {
    let dirs = model_dirs();
    dirs.iter()
        .map(|d| d.join(format!("{name}.safetensors")))
        .find(|p| p.is_file())
        .ok_or_else(|| {
            Error::Config(format!(
                "no shipped model `{name}` in {} (set TRACKING_BENCH_MODELS or pass --model)",
                dirs.iter()
                    .map(|d| d.display().to_string())
                    .collect::<Vec<_>>()
                    .join(", ")
            ))
        })
}

/// The names of the shipped models found in [`model_dirs`] (file stems of the
/// `.safetensors` with a `.json` sidecar beside them), sorted, each once.
pub fn shipped_models() -> Vec<String> {
    let mut names: Vec<String> = model_dirs()
        .iter()
        .filter_map(|d| std::fs::read_dir(d).ok())
        .flatten()
        .filter_map(|e| {
            let p = e.ok()?.path();
            (p.extension()? == "safetensors" && p.with_extension("json").is_file())
                .then(|| p.file_stem()?.to_str().map(str::to_string))?
        })
        .collect();
    names.sort();
    names.dedup();
    names
}

/// The deterministic actions (the Gaussian mean) of `net` for a batch of observations:
/// the RGB frames of `stack` packed into `scratch`, one forward pass, `action_dim` values
/// per observation. The one forward pass of every learned controller, batched or not.
pub fn act_batch(
    net: &FastNet,
    stack: FrameStack,
    sensors: &[Sensors<'_>],
    scratch: &mut Vec<u8>,
) -> Result<Vec<f32>> {
    let Some(first) = sensors.first() else {
        return Ok(Vec::new());
    };
    let n = stack.frames() * first.obs.first.rgb.len();
    scratch.resize(sensors.len() * n, 0);
    for (s, out) in sensors.iter().zip(scratch.chunks_mut(n)) {
        stack.write_rgb(s, out);
    }
    let t = rl_policy::obs_to_tensor(scratch, sensors.len(), net.input_shape(), net.device())?;
    let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(0);
    Ok(net.act(&t, Sampling::Deterministic, &mut rng)?.actions)
}

/// Runs one deterministic episode per seed with `net`, [`EVAL_LANES`] at once: the live
/// episodes' observations go through the network as one batch per step (the fast engine's
/// frame cache encodes each new frame once). The same episodes as flying each seed alone
/// with [`LearnedController`], up to float rounding of the batched pass. A failed forward
/// pass is an error, never a silent hover.
pub fn evaluate(
    net: &FastNet,
    stack: FrameStack,
    scenario: &Scenario,
    seeds: &[u64],
) -> Result<Vec<EpisodeMetrics>> {
    let mut scratch = Vec::new();
    run_batched(scenario, seeds, EVAL_LANES, &mut |s| {
        act_batch(net, stack, s, &mut scratch)
    })
}

/// A trained network flying the task: deterministic actions (the Gaussian mean) on the
/// frames of its [`FrameStack`] (the last three, by default). A network that records the command scales it learned at
/// ([`CommandScales`]) flies another scenario ([`LearnedController::for_scenario`]) with the
/// same physical commands, clipped to that scenario's limits.
#[derive(Debug)]
pub struct LearnedController {
    net: FastNet,
    stack: FrameStack,
    scratch: Vec<u8>,
    learned_at: Option<CommandScales>,
    flies_at: Option<CommandScales>,
}

impl LearnedController {
    /// A controller flying `net` (its actions taken as fractions of the scenario's scales).
    pub fn new(net: FastNet) -> Self {
        Self {
            net,
            stack: FrameStack::PAPER,
            scratch: Vec::new(),
            learned_at: None,
            flies_at: None,
        }
    }

    /// Loads a checkpoint of either engine (`TrackerNet::load`: a typed error for another
    /// architecture or a damaged file) onto the fast engine, whose frame cache makes each
    /// step encode only the new frame; with the command scales and the frame stack its
    /// sidecar records.
    pub fn load(path: &Path) -> Result<Self> {
        let (net, sidecar) = FastNet::load(path)?;
        let at = |e: Error| Error::Config(format!("{}: {e}", path.display()));
        let learned_at = CommandScales::from_sidecar(&sidecar).map_err(at)?;
        let stack = frame_stack_of(&sidecar).map_err(at)?;
        Self::new(net)
            .with_frame_stack(stack)
            .map(|c| Self { learned_at, ..c })
            .map_err(at)
    }

    /// The controller feeding its network `stack`'s frames; an error when the network
    /// reads another number of frames.
    pub fn with_frame_stack(self, stack: FrameStack) -> Result<Self> {
        stack.check_frames(self.net.config().frames)?;
        Ok(Self { stack, ..self })
    }

    /// The frames the network is fed.
    pub fn frame_stack(&self) -> FrameStack {
        self.stack
    }

    /// The controller for `scenario`'s command scales: a network that records its own
    /// scales has its actions converted to that scenario's (the same m/s and rad/s, clipped
    /// to its limits); one that records none is unchanged.
    pub fn for_scenario(mut self, scenario: &Scenario) -> Self {
        self.flies_at = Some(CommandScales::of(scenario));
        self
    }

    /// The command scales the network learned at, if its checkpoint records them.
    pub fn learned_at(&self) -> Option<CommandScales> {
        self.learned_at
    }

    /// Converts `actions` from the scales the network learned at to `to`'s, if it records
    /// its own and they differ.
    fn convert_to(&self, to: Option<CommandScales>, actions: &mut [f32]) {
        if let (Some(from), Some(to)) = (self.learned_at, to)
            && from != to
        {
            from.convert(&to, actions);
        }
    }

    /// The network.
    pub fn net(&self) -> &FastNet {
        &self.net
    }

    /// Actions for a batch of observations ([`act_batch`]), converted to the scenario's
    /// scales ([`LearnedController::for_scenario`]).
    pub fn act_batch(&mut self, sensors: &[Sensors<'_>]) -> Result<Vec<f32>> {
        let mut a = act_batch(&self.net, self.stack, sensors, &mut self.scratch)?;
        self.convert_to(self.flies_at, &mut a);
        Ok(a)
    }

    /// [`evaluate`] with this controller's network, its actions converted to `scenario`'s
    /// scales when the checkpoint records its own.
    pub fn evaluate(&self, scenario: &Scenario, seeds: &[u64]) -> Result<Vec<EpisodeMetrics>> {
        self.evaluate_guarded(scenario, seeds, None)
    }

    /// [`LearnedController::evaluate`] with every action capped by `guard` when one is
    /// given (the batched form of [`tracking_env::Guarded`]: the same episodes).
    pub fn evaluate_guarded(
        &self,
        scenario: &Scenario,
        seeds: &[u64],
        guard: Option<&DepthGuard>,
    ) -> Result<Vec<EpisodeMetrics>> {
        if let Some(g) = guard {
            g.check_for(scenario)?;
        }
        let to = Some(CommandScales::of(scenario));
        let mut scratch = Vec::new();
        run_batched(scenario, seeds, EVAL_LANES, &mut |s| {
            let mut a = act_batch(&self.net, self.stack, s, &mut scratch)?;
            self.convert_to(to, &mut a);
            if let Some(g) = guard {
                for (sensors, pair) in s.iter().zip(a.chunks_exact_mut(2)) {
                    g.limit(sensors, scenario.c_fb, pair)?;
                }
            }
            Ok(a)
        })
    }
}

impl HighLevel for LearnedController {
    fn reset(&mut self, _input: &ControlInput<'_>) {}

    fn act(&mut self, input: &ControlInput<'_>) -> Result<Vec<f32>> {
        self.act_batch(std::slice::from_ref(&input.sensors))
    }
}
