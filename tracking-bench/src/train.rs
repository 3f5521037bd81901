//! Training runs: the learned controller trained with `ppo-aux` on the tracking task (PPO
//! with the auxiliary losses, or DAgger from the oracle), their configurations and loops.

use std::path::{Path, PathBuf};

use ppo_aux::{
    DistillConfig, DistillTrainer, IterationMetrics, PpoConfig, PpoTrainer, RunOptions, Trainer,
};
use rl_policy::{FastNet, Policy, TrackerNet, TrackerNetConfig};
use serde::{Deserialize, Serialize};

use tracking_baselines::learned::CommandScales;
use tracking_env::{ActionMode, FrameStack, Scenario, TrackingEnv, TrackingVecEnv};

use crate::curve::plot_learning_curve;
use crate::error::{Error, Result};

/// A training run's configuration (`configs/paper.toml` is Table 1).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrainConfig {
    /// The training scenario: a shipped name (`train`) or a TOML file, relative to this
    /// config file's directory ([`Scenario::load`]).
    pub scenario: PathBuf,
    /// More training scenarios (a deviation for variety: the paper trains on one): actor
    /// `i` runs entry `i mod (1 + len)` of `[scenario, extra_scenarios...]`. They must share
    /// the image size and action mode.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub extra_scenarios: Vec<PathBuf>,
    /// Actors N (Table 1: 2).
    #[serde(default = "two")]
    pub num_envs: usize,
    /// Threads stepping the actors.
    #[serde(default = "two")]
    pub threads: usize,
    /// The frames the network reads: the paper's last three, or with
    /// `frame_stack.template` the episode's first frame before them (then
    /// `network.frames = 4`).
    #[serde(default, skip_serializing_if = "is_paper_stack")]
    pub frame_stack: FrameStack,
    /// PPO's hyperparameters.
    #[serde(default)]
    pub ppo: PpoConfig,
    /// The network (`action_dim` 2: hierarchical; 4: end-to-end, with a motor-mode
    /// scenario).
    #[serde(default)]
    pub network: TrackerNetConfig,
    /// Which implementation of the network trains (both give the same outputs and
    /// gradients; checkpoints load into either).
    #[serde(default)]
    pub engine: Engine,
    /// The directory relative scenario paths are taken from (the config file's, set by
    /// [`TrainConfig::from_path`]; `None`: the working directory).
    #[serde(skip)]
    pub base_dir: Option<PathBuf>,
}

/// The implementation of the network a run trains with.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Engine {
    /// `rl_policy::FastNet`: the fused CPU engine (the default).
    #[default]
    Fast,
    /// `rl_policy::TrackerNet`: the candle graph, on `rl_policy::default_device()` (CUDA
    /// with the `cuda` feature when a GPU answers).
    Reference,
}

/// `num_envs` actors on `threads` threads, actor `i` on entry `i mod (1 + len)` of
/// `[sc, extras...]` (each extra loaded relative to `base` and passed through `check`).
fn mixed_env(
    sc: &Scenario,
    extras: &[PathBuf],
    base: Option<&Path>,
    (num_envs, threads, stack): (usize, usize, FrameStack),
    check: impl Fn(&Scenario) -> Result<()>,
) -> Result<TrackingVecEnv> {
    if extras.is_empty() {
        return Ok(TrackingVecEnv::new(sc, num_envs, threads)?.with_frame_stack(stack));
    }
    let mut all = vec![sc.clone()];
    for spec in extras {
        let extra = Scenario::load(spec, base)?;
        check(&extra)?;
        if CommandScales::of(&extra) != CommandScales::of(sc) {
            return Err(Error::Config(format!(
                "`{}` flies at c_fb {} m/s, c_yaw {} rad/s and `{}` at {} m/s, {} rad/s: the \
                 training scenarios must share the command scales (a network's commands are \
                 fractions of them)",
                sc.name, sc.c_fb, sc.c_yaw, extra.name, extra.c_fb, extra.c_yaw
            )));
        }
        all.push(extra);
    }
    let envs = (0..num_envs)
        .map(|i| TrackingEnv::new(all[i % all.len()].clone()))
        .collect::<std::result::Result<Vec<_>, _>>()?;
    Ok(TrackingVecEnv::from_envs(envs, threads)?.with_frame_stack(stack))
}

/// The sidecar keys every checkpoint of a run on `sc` carries: the command scales its
/// normalised actions were learned at (`extra.command_scales`), which
/// [`LearnedController`](tracking_baselines::LearnedController) converts to another
/// scenario's, and the frames it reads (`extra.frame_stack`).
fn run_meta(sc: &Scenario, stack: FrameStack) -> serde_json::Map<String, serde_json::Value> {
    let mut m = serde_json::Map::new();
    m.insert(
        tracking_baselines::learned::COMMAND_SCALES_KEY.into(),
        serde_json::json!({ "c_fb": sc.c_fb, "c_yaw": sc.c_yaw }),
    );
    m.insert(
        tracking_baselines::learned::FRAME_STACK_KEY.into(),
        serde_json::json!(stack),
    );
    m
}

fn is_paper_stack(s: &FrameStack) -> bool {
    *s == FrameStack::PAPER
}

/// The network must read the frames the stack gives.
fn check_stack(path: &Path, stack: FrameStack, net: &TrackerNetConfig) -> Result<()> {
    stack
        .validate()
        .map_err(|e| cfg_err(path, format!("frame_stack.{e}")))?;
    stack
        .check_frames(net.frames)
        .map_err(|e| cfg_err(path, format!("frame_stack and network.frames: {e}")))
}

/// A run either continues (`--resume`) or starts from given weights (`--init`), not both.
fn one_start(resume: Option<&Path>, init: Option<&Path>) -> Result<()> {
    if resume.is_some() && init.is_some() {
        return Err(Error::Config(
            "--resume continues a run, --init starts one: give one of them".into(),
        ));
    }
    Ok(())
}

fn two() -> usize {
    2
}

fn cfg_err(path: &Path, e: impl std::fmt::Display) -> Error {
    Error::Scenario {
        file: path.display().to_string(),
        message: e.to_string(),
    }
}

impl TrainConfig {
    /// Reads and checks a TOML file.
    pub fn from_path(path: &Path) -> Result<Self> {
        let s = std::fs::read_to_string(path).map_err(|e| cfg_err(path, e))?;
        let mut c: Self = toml::from_str(&s).map_err(|e| cfg_err(path, e))?;
        c.base_dir = path.parent().map(Path::to_path_buf);
        c.ppo.validate()?;
        c.network.validate()?;
        check_stack(path, c.frame_stack, &c.network)?;
        if c.num_envs == 0 || c.threads == 0 {
            return Err(cfg_err(path, "num_envs and threads must be at least 1"));
        }
        Ok(c)
    }

    /// The scenario, checked against the network's action dimension.
    pub fn load_scenario(&self) -> Result<Scenario> {
        let sc = Scenario::load(&self.scenario, self.base_dir.as_deref())?;
        self.check_scenario(&sc)?;
        Ok(sc)
    }

    /// The actors' environments: `sc` (the loaded `scenario`) and the extra scenarios,
    /// cyclically.
    pub fn build_env(&self, sc: &Scenario) -> Result<TrackingVecEnv> {
        mixed_env(
            sc,
            &self.extra_scenarios,
            self.base_dir.as_deref(),
            (self.num_envs, self.threads, self.frame_stack),
            |extra| self.check_scenario(extra),
        )
    }

    /// Checks that `sc` takes the network's action dimension.
    pub fn check_scenario(&self, sc: &Scenario) -> Result<()> {
        let want = sc.action.dim();
        if want != self.network.action_dim {
            return Err(Error::Config(format!(
                "the scenario takes {want} actions, the network gives {}",
                self.network.action_dim
            )));
        }
        Ok(())
    }
}

/// A distillation run's configuration (`configs/distill.toml`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DistillRunConfig {
    /// The training scenario: a shipped name (`train`) or a TOML file, relative to this
    /// config file's directory ([`Scenario::load`]).
    pub scenario: PathBuf,
    /// More training scenarios, as [`TrainConfig::extra_scenarios`]: actor `i` runs entry
    /// `i mod (1 + len)` of `[scenario, extra_scenarios...]`, each with its own oracle.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub extra_scenarios: Vec<PathBuf>,
    /// Actors.
    #[serde(default = "two")]
    pub num_envs: usize,
    /// Threads stepping the actors.
    #[serde(default = "two")]
    pub threads: usize,
    /// The frames the network reads: the paper's last three, or with
    /// `frame_stack.template` the episode's first frame before them (then
    /// `network.frames = 4`).
    #[serde(default, skip_serializing_if = "is_paper_stack")]
    pub frame_stack: FrameStack,
    /// The teacher's clearance from people other than the target, over every scenario's
    /// `[oracle]` gains (absent: each scenario's own, which for every shipped scenario is
    /// none).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub teacher_clearance: Option<TeacherClearance>,
    /// The distillation's hyperparameters.
    #[serde(default)]
    pub distill: DistillConfig,
    /// The student network (velocity mode: the oracle teaches two commands).
    #[serde(default)]
    pub network: TrackerNetConfig,
    /// The directory relative scenario paths are taken from (see [`TrainConfig::base_dir`]).
    #[serde(skip)]
    pub base_dir: Option<PathBuf>,
}

impl DistillRunConfig {
    /// Reads and checks a TOML file.
    pub fn from_path(path: &Path) -> Result<Self> {
        let s = std::fs::read_to_string(path).map_err(|e| cfg_err(path, e))?;
        let mut c: Self = toml::from_str(&s).map_err(|e| cfg_err(path, e))?;
        c.base_dir = path.parent().map(Path::to_path_buf);
        c.distill.validate()?;
        c.network.validate()?;
        check_stack(path, c.frame_stack, &c.network)?;
        if c.num_envs == 0 || c.threads == 0 {
            return Err(cfg_err(path, "num_envs and threads must be at least 1"));
        }
        if c.network.action_dim != 2 {
            return Err(cfg_err(
                path,
                "distillation imitates the oracle, which gives 2 velocity commands: action_dim must be 2",
            ));
        }
        if let Some(t) = c.teacher_clearance
            && !(t.radius.is_finite() && t.radius >= 0.0 && t.k.is_finite() && t.k >= 0.0)
        {
            return Err(cfg_err(
                path,
                format!(
                    "teacher_clearance: radius and k must be finite and non-negative, got {} and {}",
                    t.radius, t.k
                ),
            ));
        }
        Ok(c)
    }
}

/// The clearance a distillation's teacher keeps ([`tracking_env::OracleGains::clear_radius`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TeacherClearance {
    /// People other than the target nearer than this push the teacher away, m.
    pub radius: f64,
    /// Forward speed away from them per metre inside `radius`, 1/s.
    pub k: f64,
}

/// Distils the oracle into the camera network (or resumes) into `out`, with the same
/// files as [`train`].
pub fn distill(
    cfg: &DistillRunConfig,
    out: &Path,
    resume: Option<&Path>,
    progress: bool,
) -> Result<Vec<IterationMetrics>> {
    distill_from(cfg, out, resume, None, progress)
}

/// [`distill`], optionally starting from the weights of `init` (an earlier stage's
/// student): its weights and batch-norm statistics, not its optimiser state or counters.
pub fn distill_from(
    cfg: &DistillRunConfig,
    out: &Path,
    resume: Option<&Path>,
    init: Option<&Path>,
    progress: bool,
) -> Result<Vec<IterationMetrics>> {
    one_start(resume, init)?;
    let sc = Scenario::load(&cfg.scenario, cfg.base_dir.as_deref())?;
    let velocity = |s: &Scenario| {
        if s.action == ActionMode::Velocity {
            Ok(())
        } else {
            Err(Error::Config(format!(
                "distillation needs velocity-mode scenarios (the oracle's commands); `{}` is not",
                s.name
            )))
        }
    };
    velocity(&sc)?;
    let mut env = mixed_env(
        &sc,
        &cfg.extra_scenarios,
        cfg.base_dir.as_deref(),
        (cfg.num_envs, cfg.threads, cfg.frame_stack),
        velocity,
    )?;
    if let Some(t) = cfg.teacher_clearance {
        for o in env.oracles_mut() {
            o.gains = o.gains.with_clearance(t.radius, t.k);
        }
    }
    let mut net = FastNet::new(cfg.network, cfg.distill.seed)?;
    if let Some(p) = init {
        ppo_aux::distill::load_weights(&mut net, p)?;
    }
    let mut trainer = match resume {
        Some(p) => DistillTrainer::resume(net, p, &cfg.distill)?,
        None => DistillTrainer::new(net, cfg.distill.clone())?,
    };
    trainer.config.total_iterations = cfg.distill.total_iterations;
    trainer.meta = run_meta(&sc, cfg.frame_stack);
    let every = trainer.config.checkpoint_every;
    run_loop(
        &mut trainer,
        &mut env,
        out,
        every,
        cfg.distill.total_iterations,
        progress,
    )
}

fn run_loop(
    trainer: &mut dyn Trainer,
    env: &mut TrackingVecEnv,
    out: &Path,
    checkpoint_every: usize,
    total_iterations: usize,
    progress: bool,
) -> Result<Vec<IterationMetrics>> {
    std::fs::create_dir_all(out).map_err(|e| Error::Output {
        path: out.display().to_string(),
        message: e.to_string(),
    })?;
    let opts = RunOptions {
        out_dir: out.to_path_buf(),
        checkpoint_every,
        total_iterations,
        progress,
    };
    // Drops what a killed run logged after its last checkpoint (and a torn last line).
    drop(ppo_aux::metrics::MetricsLog::open_at(
        out,
        trainer.iteration(),
    )?);
    let log = out.join("metrics.jsonl");
    let mut history = if log.exists() {
        ppo_aux::metrics::read_jsonl(&log)?
    } else {
        Vec::new()
    };
    history.retain(|m| m.iteration <= trainer.iteration());
    let png = out.join("learning_curve.png");
    let mut plot_err = None;
    let ran = ppo_aux::train(trainer, env, &opts, &mut |m| {
        history.push(m.clone());
        if let Err(e) = plot_learning_curve(&history, &png) {
            plot_err = Some(e);
        }
    })?;
    if let Some(e) = plot_err {
        return Err(e);
    }
    Ok(ran)
}

/// Trains (or resumes) a run into `out`: `metrics.jsonl`, `metrics.csv`,
/// `checkpoints/iter-*.safetensors` with sidecars, and `learning_curve.png` refreshed after
/// every iteration. Returns this invocation's metrics.
pub fn train(
    cfg: &TrainConfig,
    out: &Path,
    resume: Option<&Path>,
    progress: bool,
) -> Result<Vec<IterationMetrics>> {
    train_from(cfg, out, resume, None, progress)
}

/// [`train`], optionally starting from the weights of `init` (a distilled network, say):
/// its weights and batch-norm statistics, not its optimiser state or counters.
pub fn train_from(
    cfg: &TrainConfig,
    out: &Path,
    resume: Option<&Path>,
    init: Option<&Path>,
    progress: bool,
) -> Result<Vec<IterationMetrics>> {
    one_start(resume, init)?;
    match cfg.engine {
        Engine::Fast => {
            let mut net = FastNet::new(cfg.network, cfg.ppo.seed)?;
            if let Some(p) = init {
                ppo_aux::distill::load_weights(&mut net, p)?;
            }
            train_with(net, cfg, out, resume, progress)
        }
        Engine::Reference => {
            let dev = rl_policy::default_device();
            let mut net = TrackerNet::new(cfg.network, cfg.ppo.seed, &dev)?;
            if let Some(p) = init {
                ppo_aux::distill::load_weights(&mut net, p)?;
            }
            train_with(net, cfg, out, resume, progress)
        }
    }
}

fn train_with<P: Policy>(
    net: P,
    cfg: &TrainConfig,
    out: &Path,
    resume: Option<&Path>,
    progress: bool,
) -> Result<Vec<IterationMetrics>> {
    let sc = cfg.load_scenario()?;
    train_until(
        net,
        cfg,
        &sc,
        out,
        resume,
        cfg.ppo.total_iterations,
        progress,
    )
}

/// Trains `net` on `sc` with `cfg`'s settings (its learning-rate schedule spans
/// `cfg.ppo.total_iterations`) and stops after iteration `until`, checkpointing there:
/// a run's first `until` iterations, as [`crate::ablate`] budgets them.
pub(crate) fn train_until<P: Policy>(
    net: P,
    cfg: &TrainConfig,
    sc: &Scenario,
    out: &Path,
    resume: Option<&Path>,
    until: usize,
    progress: bool,
) -> Result<Vec<IterationMetrics>> {
    cfg.check_scenario(sc)?;
    let mut env = cfg.build_env(sc)?;
    let mut trainer = match resume {
        Some(p) => PpoTrainer::resume_with(net, p, &cfg.ppo)?,
        None => PpoTrainer::new(net, cfg.ppo.clone())?,
    };
    trainer.config.total_iterations = cfg.ppo.total_iterations;
    trainer.meta = run_meta(sc, cfg.frame_stack);
    let every = trainer.config.checkpoint_every;
    run_loop(
        &mut trainer,
        &mut env,
        out,
        every,
        until.min(cfg.ppo.total_iterations),
        progress,
    )
}
