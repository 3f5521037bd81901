//! `tracking-bench bench`: measures environment steps per second on one and on two threads.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::bail;
use ppo_aux::VecEnv;
use tracking_env::vec_env::oracle_actions;
use tracking_env::{Oracle, Scenario, TrackingVecEnv};

/// The arguments of `tracking-bench bench`.
#[derive(clap::Args)]
pub struct Args {
    /// Scenario (a shipped name or a TOML file); the paper's training scenario if absent.
    #[arg(long)]
    pub scenario: Option<PathBuf>,
    /// Seconds per measurement.
    #[arg(long, default_value_t = 3.0)]
    pub seconds: f64,
    /// Environments in the vectorised measurement.
    #[arg(long, default_value_t = 2)]
    pub envs: usize,
}

/// Runs the command.
pub fn run(args: Args) -> anyhow::Result<()> {
    let Args {
        scenario,
        seconds,
        envs,
    } = args;

    let sc = match scenario {
        Some(p) => Scenario::load(p, None)?,
        None => Scenario::default(),
    };
    if envs == 0 {
        bail!("--envs must be positive");
    }
    if sc.action != tracking_env::ActionMode::Velocity {
        bail!("bench drives the environments with the oracle: use a velocity-mode scenario");
    }
    // Oracle actions keep episodes at their real length, so resets weigh what they
    // weigh in training.
    let mut rates = Vec::new();
    for threads in [1usize, 2] {
        let mut venv = TrackingVecEnv::new(&sc, envs, threads)?;
        let mut oracles: Vec<Oracle> = (0..envs).map(|_| Oracle::for_scenario(&sc)).collect();
        let mut actions = vec![0.0f32; envs * venv.spec().action_dim];
        venv.reset(1)?;
        for _ in 0..10 {
            oracle_actions(&venv, &mut oracles, &mut actions);
            venv.step(&actions)?;
        }
        let start = Instant::now();
        let mut steps = 0u64;
        while start.elapsed().as_secs_f64() < seconds {
            oracle_actions(&venv, &mut oracles, &mut actions);
            venv.step(&actions)?;
            steps += envs as u64;
        }
        let rate = steps as f64 / start.elapsed().as_secs_f64();
        println!("{envs} envs on {threads} thread(s): {rate:.0} env steps/s");
        rates.push(rate);
    }
    println!(
        "env_steps_per_s_1t={:.0} env_steps_per_s_2t={:.0}",
        rates[0], rates[1]
    );
    Ok(())
}
