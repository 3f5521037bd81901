//! `tracking-bench rollout`: runs episodes of a controller and writes per-episode metrics.

use std::path::PathBuf;

use anyhow::Context;
use tracking_baselines::ControllerSpec;
use tracking_baselines::registry::GUARD_SUFFIX;
use tracking_bench::rollout::{Recording, Summary, run_episode, write_metrics, write_recording};
use tracking_env::{Scenario, TrackingEnv};

use crate::bar;

/// The arguments of `tracking-bench rollout`.
#[derive(clap::Args)]
pub struct Args {
    /// Which controller: oracle, kcf, mil, mil-grey, hover, a shipped model by name
    /// (learned, distilled, ...) or a `.safetensors` checkpoint; any of them with `+guard`
    /// flies behind the depth guard (`realistic+guard`).
    #[arg(long, default_value = "oracle")]
    pub controller: String,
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
    /// Checkpoint for a network controller (`--controller learned` or `distilled`: a
    /// `.safetensors` with its `.json`; default: the shipped model of that name).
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
    let spec = spec_with_model(&controller, model.as_deref())?;
    let mut env = TrackingEnv::new(sc.clone())?;
    let mut ctrl = spec
        .build(&sc)
        .with_context(|| format!("building controller `{spec}`"))?;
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

/// The spec of a controller's name (`ControllerSpec`), with `--model` standing in for a
/// network controller's checkpoint (behind the guard too, for a `+guard` name).
pub(crate) fn spec_with_model(
    name: &str,
    model: Option<&std::path::Path>,
) -> anyhow::Result<ControllerSpec> {
    if let (Some(_), Some(base)) = (model, name.strip_suffix(GUARD_SUFFIX)) {
        let inner = spec_with_model(base, model)?;
        if matches!(inner, ControllerSpec::Guarded { .. }) {
            anyhow::bail!("`{name}`: one guard is enough");
        }
        return Ok(ControllerSpec::Guarded {
            name: name.to_string(),
            inner: Box::new(inner),
        });
    }
    match model {
        Some(path)
            if !matches!(
                name.parse::<ControllerSpec>(),
                Ok(ControllerSpec::Builtin(_) | ControllerSpec::ThreeStage(_))
            ) =>
        {
            Ok(ControllerSpec::Model {
                name: name.to_string(),
                path: path.to_path_buf(),
            })
        }
        _ => Ok(name.parse()?),
    }
}
