//! `tracking-bench distill`: the privileged oracle distilled into the camera network
//! (DAgger).

use std::path::PathBuf;

/// The arguments of `tracking-bench distill`.
#[derive(clap::Args)]
pub struct Args {
    /// Run configuration (TOML; `tracking-bench/configs/distill.toml`).
    #[arg(long, default_value = "tracking-bench/configs/distill.toml")]
    pub config: PathBuf,
    /// Output folder (metrics, checkpoints, learning curve).
    #[arg(long, default_value = "runs/distill")]
    pub out: PathBuf,
    /// Continue from this checkpoint.
    #[arg(long)]
    pub resume: Option<PathBuf>,
    /// Start from this checkpoint's weights (an earlier stage's student; not its optimiser
    /// state or counters).
    #[arg(long)]
    pub init: Option<PathBuf>,
    /// Overrides the config's `distill.seed` (training seeds of one recipe).
    #[arg(long)]
    pub seed: Option<u64>,
}

/// Runs the command.
pub fn run(args: Args) -> anyhow::Result<()> {
    let Args {
        config,
        out,
        resume,
        init,
        seed,
    } = args;

    let mut cfg = tracking_bench::train::DistillRunConfig::from_path(&config)?;
    if let Some(s) = seed {
        cfg.distill.seed = s;
    }
    let log =
        tracking_bench::train::distill_from(&cfg, &out, resume.as_deref(), init.as_deref(), true)?;
    if let Some(m) = log.last() {
        println!(
            "iterations={} global_step={} episodic_length={} sps={:.1}",
            m.iteration,
            m.global_step,
            m.episodic_length.map_or("-".into(), |r| format!("{r:.1}")),
            m.sps
        );
    }
    Ok(())
}
