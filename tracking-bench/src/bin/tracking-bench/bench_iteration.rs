//! `tracking-bench bench-iteration`: one PPO iteration of the paper's network, timed stage
//! by stage, with the peak memory.

use std::path::PathBuf;

use tracking_bench::train::TrainConfig;
use tracking_env::TrackingVecEnv;

/// One PPO iteration of `net` on the configured task.
fn one_iteration<P: rl_policy::Policy>(
    net: P,
    cfg: &TrainConfig,
    env: &mut TrackingVecEnv,
) -> anyhow::Result<ppo_aux::IterationMetrics> {
    let mut trainer = ppo_aux::PpoTrainer::new(net, cfg.ppo.clone())?;
    Ok(ppo_aux::Trainer::iterate(&mut trainer, env)?)
}

/// The arguments of `tracking-bench bench-iteration`.
#[derive(clap::Args)]
pub struct Args {
    /// Run configuration (its scenario, actors and PPO settings).
    #[arg(long, default_value = "tracking-bench/configs/paper.toml")]
    pub config: PathBuf,
    /// Steps per actor (overrides the config's `num_steps`).
    #[arg(long)]
    pub num_steps: Option<usize>,
    /// Minibatch size (overrides the config's `minibatch_size`).
    #[arg(long)]
    pub minibatch: Option<usize>,
    /// Encode every frame of every sample (the fast engine's frame sharing off): the work
    /// a plain implementation does, where frames shared by samples of one minibatch are
    /// encoded once with it on.
    #[arg(long)]
    pub no_share_frames: bool,
}

/// Runs the command.
pub fn run(args: Args) -> anyhow::Result<()> {
    let Args {
        config,
        num_steps,
        minibatch,
        no_share_frames,
    } = args;

    let mut cfg = TrainConfig::from_path(&config)?;
    if let Some(n) = num_steps {
        cfg.ppo.num_steps = n;
    }
    if let Some(m) = minibatch {
        cfg.ppo.minibatch_size = m;
    }
    cfg.ppo.validate()?;
    let sc = cfg.load_scenario()?;
    let mut env = TrackingVecEnv::new(&sc, cfg.num_envs, cfg.threads)?;
    let m = match cfg.engine {
        tracking_bench::train::Engine::Fast => {
            let net = rl_policy::FastNet::new(cfg.network, cfg.ppo.seed)?;
            net.set_options(rl_policy::FastOptions {
                share_frames: !no_share_frames,
                ..rl_policy::FastOptions::default()
            });
            one_iteration(net, &cfg, &mut env)?
        }
        tracking_bench::train::Engine::Reference => {
            let net = rl_policy::TrackerNet::new(
                cfg.network,
                cfg.ppo.seed,
                &rl_policy::default_device(),
            )?;
            one_iteration(net, &cfg, &mut env)?
        }
    };
    let samples = (cfg.ppo.num_steps * cfg.num_envs) as f64;
    let updated = samples * cfg.ppo.update_epochs as f64;
    let infer_s = (m.rollout_s - m.env_s).max(1e-9);
    println!(
        "engine {:?}: rollout {:.2} s (env {:.2} s, inference {:.2} s), update {:.2} s",
        cfg.engine, m.rollout_s, m.env_s, infer_s, m.update_s
    );
    println!(
        "env_steps_per_s={:.1} infer_obs_per_s={:.1} update_samples_per_s={:.1} iteration_samples_per_s={:.2} peak_mem_mb={:.0}",
        samples / m.env_s.max(1e-9),
        samples / infer_s,
        updated / m.update_s.max(1e-9),
        m.sps,
        rl_policy::train_step::peak_rss_mb().unwrap_or(f64::NAN)
    );
    Ok(())
}
