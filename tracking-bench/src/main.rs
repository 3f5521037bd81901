//! `tracking-bench`: run controllers on the active-tracking task and measure the simulator.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, bail};
use clap::{Parser, Subcommand, ValueEnum};
use indicatif::{ProgressBar, ProgressStyle};
use ppo_aux::VecEnv;
use tracking_bench::oracle::oracle_actions;
use tracking_bench::rollout::{Recording, Summary, run_episode, write_metrics, write_recording};
use tracking_bench::{Oracle, OracleGains, Scenario, TrackingEnv, TrackingVecEnv};

#[derive(Parser)]
#[command(
    name = "tracking-bench",
    version,
    about = "Hierarchical active tracking: environment, controllers, experiments"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Clone, Copy, ValueEnum)]
enum ControllerKind {
    /// A PID on the true distance and bearing.
    Oracle,
}

#[derive(Subcommand)]
enum Command {
    /// Runs episodes of a controller and writes per-episode metrics.
    Rollout {
        /// Which controller.
        #[arg(long, value_enum, default_value = "oracle")]
        controller: ControllerKind,
        /// Scenario file (TOML).
        #[arg(long, default_value = "tracking-bench/scenarios/train.toml")]
        scenario: PathBuf,
        /// Number of episodes.
        #[arg(long, default_value_t = 10)]
        episodes: usize,
        /// Seed of the first episode (episode k uses seed + k).
        #[arg(long)]
        seed: Option<u64>,
        /// Where the metrics go.
        #[arg(long, default_value = "out/rollout")]
        out: PathBuf,
        /// Also write PNG frames, a GIF of the camera view and a top-down plot of each
        /// episode into this folder.
        #[arg(long)]
        record: Option<PathBuf>,
    },
    /// Measures environment steps per second on one and on two threads.
    Bench {
        /// Scenario file (TOML); the paper's training scenario if absent.
        #[arg(long)]
        scenario: Option<PathBuf>,
        /// Seconds per measurement.
        #[arg(long, default_value_t = 3.0)]
        seconds: f64,
        /// Environments in the vectorised measurement.
        #[arg(long, default_value_t = 2)]
        envs: usize,
    },
}

fn bar(n: u64, what: &str) -> ProgressBar {
    let b = ProgressBar::new(n);
    b.set_style(
        ProgressStyle::with_template("{msg} [{bar:30}] {pos}/{len} {elapsed_precise}")
            .expect("valid template")
            .progress_chars("=> "),
    );
    b.set_message(what.to_string());
    b
}

fn main() -> std::process::ExitCode {
    match run(Cli::parse()) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}

fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Rollout {
            controller,
            scenario,
            episodes,
            seed,
            out,
            record,
        } => {
            let sc = Scenario::from_path(&scenario)?;
            let seed = seed.unwrap_or(sc.seed);
            let mut env = TrackingEnv::new(sc.clone())?;
            let mut ctrl = match controller {
                ControllerKind::Oracle => Oracle::new(&sc, OracleGains::default()),
            };
            let pb = bar(episodes as u64, "episodes");
            let mut eps = Vec::with_capacity(episodes);
            for k in 0..episodes {
                let mut rec = record.as_ref().map(|_| Recording::default());
                let m = run_episode(&mut env, &mut ctrl, k, seed + k as u64, rec.as_mut())?;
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
        }
        Command::Bench {
            scenario,
            seconds,
            envs,
        } => {
            let sc = match scenario {
                Some(p) => Scenario::from_path(p)?,
                None => Scenario::default(),
            };
            if envs == 0 {
                bail!("--envs must be positive");
            }
            if sc.action != tracking_bench::ActionMode::Velocity {
                bail!(
                    "bench drives the environments with the oracle: use a velocity-mode scenario"
                );
            }
            // Oracle actions keep episodes at their real length, so resets weigh what they
            // weigh in training.
            let mut rates = Vec::new();
            for threads in [1usize, 2] {
                let mut venv = TrackingVecEnv::new(&sc, envs, threads)?;
                let mut oracles: Vec<Oracle> = (0..envs)
                    .map(|_| Oracle::new(&sc, OracleGains::default()))
                    .collect();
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
        }
    }
    Ok(())
}
