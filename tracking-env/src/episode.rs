//! Episodes of a [`HighLevel`] controller: per-episode metrics, summaries and
//! recordings, one episode at a time ([`run_episode`]) or many in lock-step
//! ([`run_batched`], for a controller that acts on a batch).

use std::path::Path;

use serde::Serialize;

use crate::controller::{HighLevel, Sensors};
use crate::env::{EndReason, Step, TrackingEnv};
use crate::error::{Error, Result};
use crate::scenario::Scenario;

/// Metrics of one episode.
#[derive(Debug, Clone, Serialize)]
pub struct EpisodeMetrics {
    /// Episode index.
    pub episode: usize,
    /// Its seed.
    pub seed: u64,
    /// Control steps the target was tracked.
    pub steps: u32,
    /// The target reached the end of its path.
    pub success: bool,
    /// Sum of rewards.
    pub episode_return: f64,
    /// Mean |rho - rho_d|, m.
    pub mean_abs_rho_err: f64,
    /// Mean |phi|, rad.
    pub mean_abs_phi: f64,
    /// Why it ended.
    pub end: Option<EndReason>,
    /// Success in the field's sense (EVT-Bench's SR): the episode ran to its end (the
    /// target finished its path, or the step limit) with the target tracked at the last
    /// step and no collision on the way.
    pub sr: bool,
    /// Steps on which the target was tracked (in view, in the distance band).
    pub tracked_steps: u32,
    /// Steps the episode would have lasted had the target been followed to the end: the
    /// step at which the scenario's walker finishes its path with this seed, or the step
    /// limit.
    pub horizon: u32,
    /// TR: `tracked_steps / horizon` (losing the target early costs the steps not flown).
    pub tracking_rate: f64,
    /// The quadrotor collided at some step (see [`StepInfo::collision`]).
    ///
    /// [`StepInfo::collision`]: crate::StepInfo::collision
    pub collision: bool,
    /// Mean distance rho, m.
    pub mean_rho: f64,
    /// Steps on which a distractor was nearer the image centre than the target (identity
    /// switches: steps spent following another person).
    pub distractor_steps: u32,
    /// Mean share of the target hidden by occluders, over the steps it projects into view.
    pub mean_occlusion: f64,
}

/// The summary of a set of episodes.
#[derive(Debug, Clone, Serialize)]
pub struct Summary {
    /// Number of episodes.
    pub episodes: usize,
    /// Fraction that reached the end of the path.
    pub success_rate: f64,
    /// Mean steps tracked.
    pub mean_steps: f64,
    /// Least steps tracked.
    pub min_steps: u32,
    /// Most steps tracked.
    pub max_steps: u32,
    /// Mean return.
    pub mean_return: f64,
    /// Share of episodes that succeeded in the field's sense ([`EpisodeMetrics::sr`]).
    pub sr: f64,
    /// Mean tracking rate ([`EpisodeMetrics::tracking_rate`]).
    pub tr: f64,
    /// Share of episodes with a collision.
    pub cr: f64,
}

impl Summary {
    /// Summarises episodes.
    pub fn of(eps: &[EpisodeMetrics]) -> Self {
        let n = eps.len().max(1) as f64;
        Self {
            episodes: eps.len(),
            success_rate: eps.iter().filter(|e| e.success).count() as f64 / n,
            mean_steps: eps.iter().map(|e| e.steps as f64).sum::<f64>() / n,
            min_steps: eps.iter().map(|e| e.steps).min().unwrap_or(0),
            max_steps: eps.iter().map(|e| e.steps).max().unwrap_or(0),
            mean_return: eps.iter().map(|e| e.episode_return).sum::<f64>() / n,
            sr: eps.iter().filter(|e| e.sr).count() as f64 / n,
            tr: eps.iter().map(|e| e.tracking_rate).sum::<f64>() / n,
            cr: eps.iter().filter(|e| e.collision).count() as f64 / n,
        }
    }

    /// The line the CLI prints last.
    pub fn line(&self) -> String {
        format!(
            "episodes={} success_rate={:.3} mean_steps={:.1} mean_return={:.2} sr={:.3} tr={:.3} cr={:.3}",
            self.episodes,
            self.success_rate,
            self.mean_steps,
            self.mean_return,
            self.sr,
            self.tr,
            self.cr
        )
    }
}

/// What a recorded episode keeps: frames and both trajectories.
#[derive(Debug, Default, Clone)]
pub struct Recording {
    /// RGB frames, `width x height x 3`.
    pub frames: Vec<Vec<u8>>,
    /// Image size.
    pub size: (u32, u32),
    /// Quadrotor positions (x, y).
    pub quad: Vec<(f64, f64)>,
    /// Target positions (x, y).
    pub target: Vec<(f64, f64)>,
}

/// Sums of one episode's per-step figures.
#[derive(Debug, Clone, Copy, Default)]
struct Tally {
    ret: f64,
    rho_err: f64,
    phi_abs: f64,
    rho: f64,
    tracked: u32,
    collision: bool,
    distractor: u32,
    occlusion: f64,
    occlusion_steps: u32,
    horizon: u32,
}

/// The step at which the walker of `scenario` finishes its path with `seed`, or the step
/// limit (the target's motion does not depend on the vehicle's).
pub fn horizon(scenario: &Scenario, seed: u64) -> Result<u32> {
    use target_walker::TargetMotion;
    let mut w = target_walker::Walker::new(scenario.effective_walker())?;
    w.reset(seed)?;
    for k in 1..=scenario.step_limit {
        w.step(scenario.control_period)?;
        if w.finished() {
            return Ok(k);
        }
    }
    Ok(scenario.step_limit)
}

impl Tally {
    /// Adds a step; the metrics when it ended the episode.
    fn add(
        &mut self,
        s: &Step<'_>,
        rho_d: f64,
        episode: usize,
        seed: u64,
    ) -> Option<EpisodeMetrics> {
        self.ret += s.reward;
        self.rho_err += (s.info.rho - rho_d).abs();
        self.phi_abs += s.info.phi.abs();
        let info = s.info;
        self.rho += info.rho;
        self.tracked += u32::from(info.tracked);
        self.collision |= info.collision;
        self.distractor += u32::from(info.distractor_centred);
        if info.unoccluded_pixels > 0 {
            self.occlusion +=
                1.0 - (info.target_pixels as f64 / info.unoccluded_pixels as f64).min(1.0);
            self.occlusion_steps += 1;
        }
        (s.terminated || s.truncated).then(|| {
            let n = info.step.max(1) as f64;
            let ran_out = matches!(
                info.end,
                Some(EndReason::TargetFinished | EndReason::StepLimit)
            );
            let horizon = self.horizon.max(1);
            EpisodeMetrics {
                episode,
                seed,
                steps: info.step,
                success: info.end == Some(EndReason::TargetFinished),
                episode_return: self.ret,
                mean_abs_rho_err: self.rho_err / n,
                mean_abs_phi: self.phi_abs / n,
                end: info.end,
                sr: ran_out && info.tracked && !self.collision,
                tracked_steps: self.tracked,
                horizon,
                tracking_rate: (self.tracked as f64 / horizon as f64).min(1.0),
                collision: self.collision,
                mean_rho: self.rho / n,
                distractor_steps: self.distractor,
                mean_occlusion: self.occlusion / self.occlusion_steps.max(1) as f64,
            }
        })
    }
}

/// Runs one episode; `record` keeps the frames and trajectories.
pub fn run_episode(
    env: &mut TrackingEnv,
    ctrl: &mut dyn HighLevel,
    episode: usize,
    seed: u64,
    mut record: Option<&mut Recording>,
) -> Result<EpisodeMetrics> {
    env.reset(seed)?;
    ctrl.reset(&env.control_input(ctrl));
    let rho_d = env.scenario().reward.rho_d;
    let mut tally = Tally {
        horizon: horizon(env.scenario(), seed)?,
        ..Tally::default()
    };
    let keep = |env: &TrackingEnv, rec: &mut Option<&mut Recording>| {
        if let Some(r) = rec.as_deref_mut() {
            let f = env.frame();
            r.size = (f.width, f.height);
            r.frames.push(f.rgb.clone());
            let q = env.quad_state().position;
            r.quad.push((q.x, q.y));
            let t = env.target().state().position;
            r.target.push((t.x, t.y));
        }
    };
    keep(env, &mut record);
    loop {
        let action = ctrl.act(&env.control_input(ctrl))?;
        let s = env.step(&action)?;
        let done = tally.add(&s, rho_d, episode, seed);
        keep(env, &mut record);
        if let Some(m) = done {
            return Ok(m);
        }
    }
}

/// Runs one episode per seed in lock-step, at most `lanes` at once: at every step `act`
/// gets the sensors of the live episodes and returns their actions, `action_dim` values
/// each, in the same order (a network evaluates them as one batch). Episode `k` is
/// numbered `k` and uses `seeds[k]`; the metrics come back in that order.
pub fn run_batched(
    scenario: &Scenario,
    seeds: &[u64],
    lanes: usize,
    act: &mut dyn FnMut(&[Sensors<'_>]) -> Result<Vec<f32>>,
) -> Result<Vec<EpisodeMetrics>> {
    if lanes == 0 {
        return Err(Error::Config(
            "run_batched: `lanes` must be at least 1".into(),
        ));
    }
    let mut out = Vec::with_capacity(seeds.len());
    for (block, chunk) in seeds.chunks(lanes).enumerate() {
        out.extend(run_block(scenario, chunk, block * lanes, act)?);
    }
    Ok(out)
}

fn run_block(
    scenario: &Scenario,
    seeds: &[u64],
    first: usize,
    act: &mut dyn FnMut(&[Sensors<'_>]) -> Result<Vec<f32>>,
) -> Result<Vec<EpisodeMetrics>> {
    let rho_d = scenario.reward.rho_d;
    let ad = scenario.action.dim();
    let mut live = Vec::with_capacity(seeds.len());
    for &s in seeds {
        let mut env = TrackingEnv::new(scenario.clone())?;
        env.reset(s)?;
        let tally = Tally {
            horizon: horizon(scenario, s)?,
            ..Tally::default()
        };
        live.push((env, tally, None::<EpisodeMetrics>));
    }
    loop {
        let active: Vec<usize> = (0..live.len()).filter(|&i| live[i].2.is_none()).collect();
        if active.is_empty() {
            break;
        }
        let sensors: Vec<Sensors<'_>> = active.iter().map(|&i| live[i].0.sensors()).collect();
        let actions = act(&sensors)?;
        drop(sensors);
        if actions.len() != active.len() * ad {
            return Err(Error::Action(format!(
                "a batched controller returned {} values for {} episodes of {ad}",
                actions.len(),
                active.len()
            )));
        }
        for (k, &i) in active.iter().enumerate() {
            let (env, tally, done) = &mut live[i];
            let s = env.step(&actions[k * ad..(k + 1) * ad])?;
            *done = tally.add(&s, rho_d, first + i, seeds[i]);
        }
    }
    Ok(live.into_iter().filter_map(|l| l.2).collect())
}

fn out_err(path: &Path, e: impl std::fmt::Display) -> Error {
    Error::Output {
        path: path.display().to_string(),
        message: e.to_string(),
    }
}

/// The columns of `episodes.csv`, named as in the book's metrics chapter.
pub const CSV_HEADER: &str = "episode,seed,steps,success,return,mean_abs_rho_err,mean_abs_phi,end,sr,tracked_steps,horizon,tr,collision,mean_rho,distractor_steps,mean_occlusion";

/// Writes per-episode metrics as CSV and JSON (`episodes.csv`, `episodes.json`) and the
/// summary as `summary.json` into `dir`.
pub fn write_metrics(dir: &Path, eps: &[EpisodeMetrics], summary: &Summary) -> Result<()> {
    std::fs::create_dir_all(dir).map_err(|e| out_err(dir, e))?;
    let csv = format!("{CSV_HEADER}\n{}", csv_rows(eps));
    let p = dir.join("episodes.csv");
    std::fs::write(&p, csv).map_err(|e| out_err(&p, e))?;
    let p = dir.join("episodes.json");
    std::fs::write(
        &p,
        serde_json::to_string_pretty(eps).map_err(|e| out_err(&p, e))?,
    )
    .map_err(|e| out_err(&p, e))?;
    let p = dir.join("summary.json");
    std::fs::write(
        &p,
        serde_json::to_string_pretty(summary).map_err(|e| out_err(&p, e))?,
    )
    .map_err(|e| out_err(&p, e))?;
    Ok(())
}

/// The rows of `episodes.csv` (without its header, [`CSV_HEADER`]).
pub fn csv_rows(eps: &[EpisodeMetrics]) -> String {
    let mut csv = String::new();
    for e in eps {
        csv.push_str(&format!(
            "{},{},{},{},{:.4},{:.4},{:.4},{},{},{},{},{:.4},{},{:.4},{},{:.4}\n",
            e.episode,
            e.seed,
            e.steps,
            e.success,
            e.episode_return,
            e.mean_abs_rho_err,
            e.mean_abs_phi,
            e.end
                .map_or("none".to_string(), |r| serde_json::to_string(&r)
                    .unwrap_or_default()
                    .replace('"', "")),
            e.sr,
            e.tracked_steps,
            e.horizon,
            e.tracking_rate,
            e.collision,
            e.mean_rho,
            e.distractor_steps,
            e.mean_occlusion,
        ));
    }
    csv
}
