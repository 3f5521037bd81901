//! `tracking-bench visualise`: Figs. 9-13 from one test episode.

use std::path::PathBuf;

use anyhow::Context;
use tracking_baselines::LearnedController;
use tracking_env::episode::run_episode;
use tracking_env::{Scenario, TrackingEnv};

/// The arguments of `tracking-bench visualise`.
#[derive(clap::Args)]
pub struct Args {
    /// The network (default: the shipped paper-method model, `learned`).
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// Scenario (the paper: the 25 m path, colours and speed random every step).
    #[arg(long, default_value = "eval-25m")]
    pub scenario: PathBuf,
    /// Episode seed (default: the first test seed of the scenario).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Output folder.
    #[arg(long, default_value = "out/visualise")]
    pub out: PathBuf,
}

/// Runs the command.
pub fn run(args: Args) -> anyhow::Result<()> {
    let Args {
        model,
        scenario,
        seed,
        out,
    } = args;

    use tracking_bench::visualise::{record, write_figures};
    let sc = Scenario::load(&scenario, None)?;
    let model = match model {
        Some(m) => m,
        None => {
            tracking_baselines::learned::shipped_model(tracking_baselines::learned::DEFAULT_MODEL)?
        }
    };
    let seed = seed.unwrap_or(sc.seed + tracking_bench::eval::Split::Test.offset());
    let (net, sidecar) =
        rl_policy::FastNet::load(&model).with_context(|| format!("loading {}", model.display()))?;
    let stack = tracking_baselines::learned::frame_stack_of(&sidecar)
        .with_context(|| format!("reading {}", model.display()))?;
    let steps = record(&net, stack, &sc, seed)?;
    let mut env = TrackingEnv::new(sc.clone())?;
    env.reset(seed)?;
    let size = (sc.camera.width, sc.camera.height);
    let last_end = {
        // The episode's end reason, replayed through the controller for the record.
        let mut ctrl = LearnedController::load(&model)?;
        run_episode(&mut env, &mut ctrl, 0, seed, None)?
    };
    let summary = write_figures(&steps, last_end.success, size, &out)?;
    let json = serde_json::to_string_pretty(&summary)?;
    std::fs::write(out.join("summary.json"), &json)
        .with_context(|| format!("writing {}", out.join("summary.json").display()))?;
    println!("{json}");
    println!(
        "figures: {} steps={} success={} yaw_slope={:.2} yaw_saturation_rad={}",
        out.display(),
        summary.steps,
        summary.success,
        summary.yaw_slope_small_error,
        summary
            .yaw_saturation_rad
            .map_or("none".into(), |x| format!("{x:.3}"))
    );
    Ok(())
}
