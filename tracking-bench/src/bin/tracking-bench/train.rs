//! `tracking-bench train`: trains the learned controller with PPO and the auxiliary losses.

use std::path::PathBuf;

use tracking_bench::train::TrainConfig;

/// The arguments of `tracking-bench train`.
#[derive(clap::Args)]
pub struct Args {
    /// Run configuration (TOML; `tracking-bench/configs/paper.toml` is Table 1).
    #[arg(long, default_value = "tracking-bench/configs/paper.toml")]
    pub config: PathBuf,
    /// Output folder (metrics, checkpoints, learning curve).
    #[arg(long, default_value = "runs/paper")]
    pub out: PathBuf,
    /// Continue from this checkpoint (its settings must match the config's but for
    /// `total_iterations`).
    #[arg(long)]
    pub resume: Option<PathBuf>,
    /// Start from this checkpoint's weights (a distilled network, say) instead of a
    /// fresh network: fine-tuning.
    #[arg(long)]
    pub init: Option<PathBuf>,
    /// Overrides the config's `ppo.seed` (training seeds of one recipe).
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

    let mut cfg = TrainConfig::from_path(&config)?;
    if let Some(s) = seed {
        cfg.ppo.seed = s;
    }
    let log =
        tracking_bench::train::train_from(&cfg, &out, resume.as_deref(), init.as_deref(), true)?;
    if let Some(m) = log.last() {
        println!(
            "iterations={} global_step={} episodic_return={} sps={:.1}",
            m.iteration,
            m.global_step,
            m.episodic_return.map_or("-".into(), |r| format!("{r:.2}")),
            m.sps
        );
    }
    println!("run: {}", out.display());
    Ok(())
}
