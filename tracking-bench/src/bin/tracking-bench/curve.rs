//! `tracking-bench curve`: a run's learning curve redrawn from its `metrics.jsonl`.

use std::path::PathBuf;

/// The arguments of `tracking-bench curve`.
#[derive(clap::Args)]
pub struct Args {
    /// The run folder (or a folder holding a copied `metrics.jsonl`).
    #[arg(long)]
    pub run: PathBuf,
    /// The PNG (default `<run>/learning_curve.png`).
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// Runs the command.
pub fn run(args: Args) -> anyhow::Result<()> {
    let Args { run, out } = args;

    let history = ppo_aux::metrics::read_jsonl(&run.join("metrics.jsonl"))?;
    let png = out.unwrap_or_else(|| run.join("learning_curve.png"));
    tracking_bench::curve::plot_learning_curve(&history, &png)?;
    println!("iterations={} png={}", history.len(), png.display());
    Ok(())
}
