//! `tracking-bench rollout`: runs episodes of a controller and writes per-episode metrics.

use std::path::PathBuf;

use anyhow::Context;
use clap::ValueEnum;
use tracking_bench::baselines::{Kcf, Mil, ThreeStageController, ThreeStageGains};
use tracking_bench::rollout::HighLevel;
use tracking_bench::rollout::{Recording, Summary, run_episode, write_metrics, write_recording};
use tracking_bench::train::LearnedController;
use tracking_bench::{Oracle, OracleGains, Scenario, TrackingEnv};

use crate::{bar, grey_mil};

#[derive(Clone, Copy, ValueEnum)]
pub enum ControllerKind {
    /// A PID on the true distance and bearing.
    Oracle,
    /// KCF tracker + high-level PID (three-stage baseline).
    Kcf,
    /// MIL tracker + high-level PID (three-stage baseline), fed the colour frame as
    /// OpenCV's users feed it (it sums the blue channel).
    Mil,
    /// The same, fed the grey frame (what an OpenCV user who converts to grey first gets).
    MilGrey,
    /// A network trained with the paper's method (`--model`, default the shipped
    /// `models/learned.safetensors`), deterministic actions.
    Learned,
    /// The teacher-student network (`--model`, default `models/distilled.safetensors`).
    Distilled,
    /// Zero commands (hover in place): the floor a tracker has to beat.
    Hover,
}

/// The arguments of `tracking-bench rollout`.
#[derive(clap::Args)]
pub struct Args {
    /// Which controller.
    #[arg(long, value_enum, default_value = "oracle")]
    pub controller: ControllerKind,
    /// Scenario: a shipped name (train, eval-25m, eval-25m-fixed-colours) or a TOML file.
    #[arg(long, default_value = "train")]
    pub scenario: PathBuf,
    /// Number of episodes.
    #[arg(long, default_value_t = 10)]
    pub episodes: usize,
    /// Seed of the first episode (episode k uses seed + k).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Where the metrics go.
    #[arg(long, default_value = "out/rollout")]
    pub out: PathBuf,
    /// Also write PNG frames, a GIF of the camera view and a top-down plot of each
    /// episode into this folder.
    #[arg(long)]
    pub record: Option<PathBuf>,
    /// Checkpoint of `--controller learned` or `distilled` (a `.safetensors` with its
    /// `.json`; default: the shipped model).
    #[arg(long)]
    pub model: Option<PathBuf>,
}

/// Runs the command.
pub fn run(args: Args) -> anyhow::Result<()> {
    let Args {
        controller,
        scenario,
        episodes,
        seed,
        out,
        record,
        model,
    } = args;

    let sc = Scenario::load(&scenario, None)?;
    let seed = seed.unwrap_or(sc.seed);
    let mut env = TrackingEnv::new(sc.clone())?;
    let mut ctrl: Box<dyn HighLevel> = match controller {
        ControllerKind::Oracle => Box::new(Oracle::new(&sc, OracleGains::default())),
        ControllerKind::Kcf => Box::new(ThreeStageController::new(
            Kcf::default(),
            &sc,
            ThreeStageGains::default(),
        )),
        ControllerKind::Mil => Box::new(ThreeStageController::new(
            Mil::default(),
            &sc,
            ThreeStageGains::default(),
        )),
        ControllerKind::MilGrey => Box::new(ThreeStageController::new(
            Mil::new(grey_mil()),
            &sc,
            ThreeStageGains::default(),
        )),
        ControllerKind::Learned => {
            let m = match model {
                Some(m) => m,
                None => tracking_bench::train::shipped_model(tracking_bench::train::DEFAULT_MODEL)?,
            };
            Box::new(
                LearnedController::load(&m).with_context(|| format!("loading {}", m.display()))?,
            )
        }
        ControllerKind::Distilled => {
            let m = match model {
                Some(m) => m,
                None => {
                    tracking_bench::train::shipped_model(tracking_bench::train::DISTILLED_MODEL)?
                }
            };
            Box::new(
                LearnedController::load(&m).with_context(|| format!("loading {}", m.display()))?,
            )
        }
        ControllerKind::Hover => Box::new(tracking_bench::rollout::Hover {
            action_dim: sc.action.dim(),
        }),
    };
    let pb = bar(episodes as u64, "episodes");
    let mut eps = Vec::with_capacity(episodes);
    for k in 0..episodes {
        let mut rec = record.as_ref().map(|_| Recording::default());
        let m = run_episode(&mut env, ctrl.as_mut(), k, seed + k as u64, rec.as_mut())?;
        if let (Some(dir), Some(rec)) = (&record, &rec) {
            write_recording(dir, rec, &format!("episode_{k:03}"))
                .context("writing the recording")?;
        }
        pb.suspend(|| {
            println!(
                "episode {k}: steps={} success={} return={:.1} end={:?}",
                m.steps, m.success, m.episode_return, m.end
            )
        });
        eps.push(m);
        pb.inc(1);
    }
    pb.finish_and_clear();
    let summary = Summary::of(&eps);
    write_metrics(&out, &eps, &summary)?;
    println!("metrics: {}", out.display());
    println!("{}", summary.line());
    Ok(())
}
