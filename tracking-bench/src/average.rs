//! A model from several checkpoints of one run: the mean of their weights (weight averaging
//! over the saved checkpoints) and, optionally, batch-norm statistics re-estimated over
//! frames the model flies itself.
//!
//! Training keeps the encoder's batch-norm statistics as an exponential average with
//! momentum 0.1 over its last minibatches, each a few runs of consecutive frames; an
//! averaged model has no statistics of its own at all. [`recalibrate_bn`] replaces them
//! with the plain mean of the batch statistics over frames of whole episodes, flown by the
//! model with its deterministic commands on seeds that no split uses
//! ([`RECALIBRATION_OFFSET`]). Neither step looks at a reward or a privileged state, so
//! both apply to the paper's method as well as to the teacher's.

use std::path::{Path, PathBuf};

use rl_policy::{Actor, FastNet, Sampling, Sidecar, checkpoint, obs_to_tensor};
use serde::Serialize;
use tracking_baselines::learned::{self, CommandScales};
use tracking_env::{FrameStack, Scenario, TrackingEnv};

use crate::error::{Error, Result};

/// Offset of the recalibration episodes' seeds from the scenario's seed: past the
/// validation (10,000) and test (20,000) splits.
pub const RECALIBRATION_OFFSET: u64 = 30_000;

/// How the batch-norm statistics are re-estimated.
#[derive(Debug, Clone, Serialize)]
pub struct Recalibration {
    /// Episodes flown by the model.
    pub episodes: usize,
    /// One observation kept in `every` steps (consecutive frames are near copies).
    pub every: usize,
    /// Observations per batch of statistics.
    pub batch: usize,
}

impl Default for Recalibration {
    fn default() -> Self {
        Self {
            episodes: 16,
            every: 4,
            batch: 128,
        }
    }
}

/// What [`recalibrate_bn`] did.
#[derive(Debug, Clone, Serialize)]
pub struct RecalibrationReport {
    /// The scenario flown.
    pub scenario: String,
    /// The first episode seed.
    pub first_seed: u64,
    /// Episodes flown.
    pub episodes: usize,
    /// Observations the statistics were taken over (whole batches only).
    pub observations: usize,
    /// Per channel: the old running mean over the new one.
    pub mean_ratio: Vec<f32>,
    /// Per channel: the old running variance over the new one.
    pub var_ratio: Vec<f32>,
}

/// Flies `net` on `scenario` and sets its batch-norm statistics to the mean of the batch
/// statistics over the frames it saw (see the module's documentation).
pub fn recalibrate_bn(
    net: &FastNet,
    sidecar: &Sidecar,
    scenario: &Scenario,
    how: &Recalibration,
) -> Result<RecalibrationReport> {
    if how.episodes == 0 || how.every == 0 || how.batch == 0 {
        return Err(Error::Config(
            "recalibration: episodes, every and batch must be at least 1".into(),
        ));
    }
    if learned::frame_stack_of(sidecar)? != FrameStack::PAPER {
        return Err(Error::Config(
            "recalibration reads three-frame models only".into(),
        ));
    }
    // The network's actions are fractions of the scales it learned at, flown at the
    // scenario's (as `LearnedController::for_scenario`).
    let (learned_at, flies_at) = (
        CommandScales::from_sidecar(sidecar)?,
        CommandScales::of(scenario),
    );
    let shape = net.input_shape();
    let per = shape.0 * shape.1 * shape.2 * shape.3;
    let first_seed = scenario.seed + RECALIBRATION_OFFSET;
    let mut env = TrackingEnv::new(scenario.clone())?;
    let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(0);
    let mut kept: Vec<u8> = Vec::new();
    let mut one = vec![0u8; per];
    for k in 0..how.episodes as u64 {
        env.reset(first_seed + k)?;
        for step in 0.. {
            env.observation()
                .write_rgb_stacked(FrameStack::PAPER, &mut one);
            if step % how.every == 0 {
                kept.extend_from_slice(&one);
            }
            let t = obs_to_tensor(&one, 1, shape, net.device())?;
            let mut a = net.act(&t, Sampling::Deterministic, &mut rng)?.actions;
            if let Some(from) = learned_at {
                from.convert(&flies_at, &mut a);
            }
            if env.step(&a)?.info.end.is_some() {
                break;
            }
        }
    }
    let batches = kept
        .chunks_exact(how.batch * per)
        .map(|c| obs_to_tensor(c, how.batch, shape, net.device()))
        .collect::<rl_policy::Result<Vec<_>>>()?;
    if batches.is_empty() {
        return Err(Error::Config(format!(
            "recalibration: {} observations, fewer than one batch of {}",
            kept.len() / per,
            how.batch
        )));
    }
    let (old_mean, old_var) = net.running_stats();
    let (mean, var) = net.estimate_running_stats(&batches)?;
    net.set_running_stats(&mean, &var)?;
    let ratio = |old: &[f32], new: &[f32]| -> Vec<f32> {
        old.iter()
            .zip(new)
            .map(|(&o, &n)| if n == 0.0 { 1.0 } else { o / n })
            .collect()
    };
    Ok(RecalibrationReport {
        scenario: scenario.name.clone(),
        first_seed,
        episodes: how.episodes,
        observations: batches.len() * how.batch,
        mean_ratio: ratio(&old_mean, &mean),
        var_ratio: ratio(&old_var, &var),
    })
}

/// Writes the mean of `checkpoints` to `out` (a checkpoint with its sidecar), its
/// batch-norm statistics re-estimated on `recalibrate` where one is given; the sidecar's
/// `extra` records the sources (`averaged_from`) and the re-estimation (`recalibrated`).
pub fn average_checkpoints(
    checkpoints: &[PathBuf],
    recalibrate: Option<(&Scenario, &Recalibration)>,
    out: &Path,
) -> Result<Option<RecalibrationReport>> {
    let (tensors, mut sidecar) = checkpoint::average(checkpoints)?;
    let config = checkpoint::recorded_architecture(
        checkpoints.last().map_or(out, PathBuf::as_path),
        &sidecar,
    )?
    .ok_or_else(|| Error::Config("the checkpoints record no architecture".into()))?;
    let net = FastNet::from_state(config, &tensors.into_iter().collect())?;
    let report = match recalibrate {
        Some((scenario, how)) => Some(recalibrate_bn(&net, &sidecar, scenario, how)?),
        None => None,
    };
    if let (Some(r), serde_json::Value::Object(m)) = (&report, &mut sidecar.extra) {
        let v = serde_json::to_value(r).map_err(|e| Error::Config(e.to_string()))?;
        m.insert("recalibrated".into(), v);
    }
    if let Some(dir) = out.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|e| Error::Output {
            path: dir.display().to_string(),
            message: e.to_string(),
        })?;
    }
    checkpoint::write_tensors(out, &rl_policy::Policy::state_tensors(&net), &sidecar)?;
    Ok(report)
}
