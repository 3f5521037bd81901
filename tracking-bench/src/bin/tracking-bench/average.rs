//! `tracking-bench average`: a model as the mean of checkpoints, its batch-norm statistics
//! re-estimated over frames it flies itself.

use std::path::PathBuf;

use tracking_bench::average::{Recalibration, average_checkpoints};
use tracking_env::Scenario;

/// The arguments of `tracking-bench average`.
#[derive(clap::Args)]
pub struct Args {
    /// Checkpoints of one architecture (e.g. one run's, from its first at mastery).
    #[arg(long, num_args = 1.., required = true)]
    pub checkpoints: Vec<PathBuf>,
    /// Re-estimates the batch-norm statistics on this scenario (a shipped name or a TOML
    /// file), flown by the averaged model on seeds no split uses.
    #[arg(long)]
    pub recalibrate: Option<String>,
    /// Episodes flown for the re-estimation.
    #[arg(long, default_value_t = Recalibration::default().episodes)]
    pub episodes: usize,
    /// The model written (its sidecar beside it).
    #[arg(long)]
    pub out: PathBuf,
}

/// Runs the command.
pub fn run(args: Args) -> anyhow::Result<()> {
    let Args {
        checkpoints,
        recalibrate,
        episodes,
        out,
    } = args;
    let how = Recalibration {
        episodes,
        ..Recalibration::default()
    };
    let scenario = recalibrate
        .as_deref()
        .map(|s| Scenario::load(s, None))
        .transpose()?;
    let report = average_checkpoints(&checkpoints, scenario.as_ref().map(|s| (s, &how)), &out)?;
    match report {
        Some(r) => {
            let range = |v: &[f32]| {
                let lo = v.iter().copied().fold(f32::INFINITY, f32::min);
                let hi = v.iter().copied().fold(f32::NEG_INFINITY, f32::max);
                format!("{lo:.2}-{hi:.2}")
            };
            println!(
                "averaged={} recalibrated_on={} episodes={} observations={} old/new mean {} var {} out={}",
                checkpoints.len(),
                r.scenario,
                r.episodes,
                r.observations,
                range(&r.mean_ratio),
                range(&r.var_ratio),
                out.display()
            );
        }
        None => println!("averaged={} out={}", checkpoints.len(), out.display()),
    }
    Ok(())
}
