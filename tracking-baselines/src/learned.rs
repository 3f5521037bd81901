//! [`LearnedController`]: a trained network flying the task on its camera frames, one
//! episode or a batch of episodes at once through the same forward pass ([`act_batch`]),
//! and where the shipped models are found ([`shipped_model`]).

use std::path::{Path, PathBuf};

use rl_policy::{Actor, FastNet, Sampling};
use tracking_env::episode::{EpisodeMetrics, run_batched};
use tracking_env::error::{Error, Result};
use tracking_env::{ControlInput, HighLevel, Scenario, Sensors};

/// The shipped paper-method model's name (`models/learned.safetensors`).
pub const DEFAULT_MODEL: &str = "learned";

/// The shipped teacher-student model's name (`models/distilled.safetensors`).
pub const DISTILLED_MODEL: &str = "distilled";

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
/// their RGB frames packed into `scratch`, one forward pass, `action_dim` values per
/// observation. The one forward pass of every learned controller, batched or not.
pub fn act_batch(
    net: &FastNet,
    sensors: &[Sensors<'_>],
    scratch: &mut Vec<u8>,
) -> Result<Vec<f32>> {
    let Some(first) = sensors.first() else {
        return Ok(Vec::new());
    };
    let n = first.obs.frames[0].rgb.len();
    scratch.resize(sensors.len() * 3 * n, 0);
    for (s, out) in sensors.iter().zip(scratch.chunks_mut(3 * n)) {
        s.obs.write_rgb(out);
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
pub fn evaluate(net: &FastNet, scenario: &Scenario, seeds: &[u64]) -> Result<Vec<EpisodeMetrics>> {
    let mut scratch = Vec::new();
    run_batched(scenario, seeds, EVAL_LANES, &mut |s| {
        act_batch(net, s, &mut scratch)
    })
}

/// A trained network flying the task: deterministic actions (the Gaussian mean) on the
/// last three frames.
#[derive(Debug)]
pub struct LearnedController {
    net: FastNet,
    scratch: Vec<u8>,
}

impl LearnedController {
    /// A controller flying `net`.
    pub fn new(net: FastNet) -> Self {
        Self {
            net,
            scratch: Vec::new(),
        }
    }

    /// Loads a checkpoint of either engine (`TrackerNet::load`: a typed error for another
    /// architecture or a damaged file) onto the fast engine, whose frame cache makes each
    /// step encode only the new frame.
    pub fn load(path: &Path) -> Result<Self> {
        Ok(Self::new(FastNet::load(path)?.0))
    }

    /// The network.
    pub fn net(&self) -> &FastNet {
        &self.net
    }

    /// Actions for a batch of observations ([`act_batch`]).
    pub fn act_batch(&mut self, sensors: &[Sensors<'_>]) -> Result<Vec<f32>> {
        act_batch(&self.net, sensors, &mut self.scratch)
    }

    /// [`evaluate`] with this controller's network.
    pub fn evaluate(&self, scenario: &Scenario, seeds: &[u64]) -> Result<Vec<EpisodeMetrics>> {
        evaluate(&self.net, scenario, seeds)
    }
}

impl HighLevel for LearnedController {
    fn reset(&mut self, _input: &ControlInput<'_>) {}

    fn act(&mut self, input: &ControlInput<'_>) -> Result<Vec<f32>> {
        self.act_batch(std::slice::from_ref(&input.sensors))
    }
}
