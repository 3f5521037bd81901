//! `tracking-bench ablate`: Fig. 5, every ablation setting trained for one budget and
//! scored on validation seeds of the 25 m path.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, bail};
use tracking_bench::train::TrainConfig;
use tracking_env::Scenario;

use crate::bar;

fn ablate_command(
    config: &std::path::Path,
    names: &[String],
    seeds: &[u64],
    (iterations, episodes): (usize, usize),
    scenario: &std::path::Path,
    (runs, logs): (&std::path::Path, &std::path::Path),
    (plot_only, list): (bool, bool),
) -> anyhow::Result<()> {
    use tracking_bench::ablate::{AblateOptions, run_done, run_one, settings, write_report};
    let all = settings();
    if list {
        for s in &all {
            println!(
                "{:<18} {:<13} motor={} seg={} dep={} dep_channels={} shared_frames={}",
                s.name,
                format!("{:?}", s.group),
                s.motor,
                s.seg,
                s.dep,
                s.dep_channels.map_or("base".into(), |d| format!("{d:?}")),
                s.shared_frames
            );
        }
        return Ok(());
    }
    let chosen: Vec<_> = if names.is_empty() {
        all.clone()
    } else {
        names
            .iter()
            .map(|n| {
                all.iter()
                    .find(|s| s.name == n)
                    .cloned()
                    .with_context(|| format!("unknown setting {n:?} (see ablate --list)"))
            })
            .collect::<anyhow::Result<_>>()?
    };
    if iterations == 0 {
        bail!("--iterations must be positive");
    }
    if !plot_only {
        if episodes == 0 || seeds.is_empty() {
            bail!("--episodes and --seeds must be positive");
        }
        let base = TrainConfig::from_path(config)?;
        let train_sc = base.load_scenario()?;
        let opts = AblateOptions {
            base,
            eval_scenario: Scenario::load(scenario, None)?,
            seeds: seeds.to_vec(),
            iterations,
            episodes,
            runs_dir: runs.to_path_buf(),
            logs_dir: logs.to_path_buf(),
            settings: chosen.clone(),
        };
        let todo: Vec<(u64, &tracking_bench::ablate::Setting)> = seeds
            .iter()
            .flat_map(|&seed| chosen.iter().map(move |s| (seed, s)))
            .collect();
        let pb = bar(todo.len() as u64, "runs");
        for (seed, s) in todo {
            if !run_done(logs, s.name, seed, iterations)? {
                let start = Instant::now();
                pb.suspend(|| {
                    println!("training {} seed {seed} ({iterations} iterations)", s.name)
                });
                run_one(&opts, s, seed, &train_sc, &mut |line| {
                    pb.suspend(|| println!("{line}"))
                })
                .with_context(|| format!("setting {} seed {seed}", s.name))?;
                pb.suspend(|| {
                    println!(
                        "{} seed {seed} done in {:.1} min",
                        s.name,
                        start.elapsed().as_secs_f64() / 60.0
                    )
                });
                write_report(logs, &all, iterations)?;
            }
            pb.inc(1);
        }
        pb.finish_and_clear();
    }
    let results = write_report(logs, &all, iterations)?;
    print!("{}", tracking_bench::ablate::markdown(&results));
    println!("figures: {}", logs.join("ablate.png").display());
    let runs_n: usize = results.iter().map(|r| r.seeds.len()).sum();
    println!(
        "runs={runs_n} settings={} best={}",
        results.len(),
        tracking_bench::ablate::best_setting(&results).map_or("none", |r| r.name.as_str())
    );
    Ok(())
}

/// The arguments of `tracking-bench ablate`.
#[derive(clap::Args)]
pub struct Args {
    /// The base recipe every setting derives from.
    #[arg(long, default_value = "tracking-bench/configs/mastery.toml")]
    pub config: PathBuf,
    /// Settings, comma-separated (default: all; `ablate --list` names them).
    #[arg(long, value_delimiter = ',')]
    pub settings: Vec<String>,
    /// Training seeds, comma-separated; runs go seed-major (every setting's first
    /// seed before any second seed).
    #[arg(long, value_delimiter = ',', default_value = "1,2")]
    pub seeds: Vec<u64>,
    /// Iterations per run: the first iterations of the base recipe's schedule. With
    /// `--plot-only`, the budget a run's logs must reach to count (shorter runs are
    /// listed as unfinished and left out).
    #[arg(long, default_value_t = 20)]
    pub iterations: usize,
    /// Validation episodes per checkpoint.
    #[arg(long, default_value_t = 20)]
    pub episodes: usize,
    /// Evaluation scenario (a shipped name or a TOML file).
    #[arg(long, default_value = "eval-25m")]
    pub scenario: PathBuf,
    /// Where runs keep checkpoints.
    #[arg(long, default_value = "runs/ablate")]
    pub runs: PathBuf,
    /// Where the small logs and the figures go (committed).
    #[arg(long, default_value = "docs/src/runs/ablate")]
    pub logs: PathBuf,
    /// Only redraw the figures and the table from the logs.
    #[arg(long)]
    pub plot_only: bool,
    /// Print the settings and exit.
    #[arg(long)]
    pub list: bool,
}

/// Runs the command.
pub fn run(args: Args) -> anyhow::Result<()> {
    let Args {
        config,
        settings,
        seeds,
        iterations,
        episodes,
        scenario,
        runs,
        logs,
        plot_only,
        list,
    } = args;
    ablate_command(
        &config,
        &settings,
        &seeds,
        (iterations, episodes),
        &scenario,
        (&runs, &logs),
        (plot_only, list),
    )
}
