//! `tracking-bench suite`: every controller on the realistic splits and `eval-25m`, with
//! fixed test seeds, scored by SR, TR and CR.

use std::path::PathBuf;

use anyhow::{Context, bail};
use tracking_baselines::learned::shipped_models;
use tracking_baselines::{ControllerSpec, LearnedController};
use tracking_bench::suite::{SPLITS, SuiteRow, csv, markdown, plot, summary_lines};
use tracking_env::Scenario;
use tracking_env::episode::EpisodeMetrics;

use crate::bar;
use crate::rollout::spec_with_model;

/// The arguments of `tracking-bench suite`.
#[derive(clap::Args)]
pub struct Args {
    /// Controllers, comma-separated, as `rollout --controller` names them (default: the
    /// oracle, KCF and MIL with the PID, every shipped model by its file stem, hover).
    #[arg(long, value_delimiter = ',')]
    pub controllers: Vec<String>,
    /// Splits, comma-separated: shipped scenario names or TOML files (default: the
    /// suite's six, the single-target split first).
    #[arg(long, value_delimiter = ',')]
    pub splits: Vec<String>,
    /// Episodes per split and controller; episode k of a split uses its scenario's seed
    /// plus k for every controller.
    #[arg(long, default_value_t = 50)]
    pub episodes: usize,
    /// Threads for the controllers that run one episode at a time (the networks batch
    /// their episodes instead).
    #[arg(long, default_value_t = 2)]
    pub threads: usize,
    /// Output folder.
    #[arg(long, default_value = "out/suite")]
    pub out: PathBuf,
}

/// Episodes of `spec` on `sc`, split over `threads` threads for controllers that run one
/// episode at a time; in seed order, numbered 0..
fn episodes(
    spec: &ControllerSpec,
    sc: &Scenario,
    seeds: &[u64],
    threads: usize,
    tick: &(dyn Fn() + Sync),
) -> anyhow::Result<Vec<EpisodeMetrics>> {
    if spec.model_path().is_some() || threads <= 1 {
        return Ok(spec.episodes(sc, seeds, &mut |_| tick())?);
    }
    let chunk = seeds.len().div_ceil(threads);
    let parts: Vec<anyhow::Result<Vec<EpisodeMetrics>>> = std::thread::scope(|s| {
        let handles: Vec<_> = seeds
            .chunks(chunk)
            .enumerate()
            .map(|(i, part)| {
                s.spawn(move || -> anyhow::Result<Vec<EpisodeMetrics>> {
                    let mut eps = spec.episodes(sc, part, &mut |_| tick())?;
                    for e in &mut eps {
                        e.episode += i * chunk;
                    }
                    Ok(eps)
                })
            })
            .collect();
        handles
            .into_iter()
            .map(|h| {
                h.join()
                    .unwrap_or_else(|_| bail!("an episode thread panicked"))
            })
            .collect()
    });
    let mut out = Vec::with_capacity(seeds.len());
    for p in parts {
        out.extend(p?);
    }
    Ok(out)
}

/// Runs the command.
pub fn run(args: Args) -> anyhow::Result<()> {
    let Args {
        mut controllers,
        mut splits,
        episodes: n,
        threads,
        out,
    } = args;
    if n == 0 {
        bail!("--episodes must be at least 1");
    }
    if controllers.is_empty() {
        controllers = ["oracle", "kcf", "mil"].map(String::from).to_vec();
        controllers.extend(shipped_models());
        controllers.push("hover".into());
    }
    if splits.is_empty() {
        splits = SPLITS.map(String::from).to_vec();
    }
    let specs: Vec<ControllerSpec> = controllers
        .iter()
        .map(|c| spec_with_model(c, None))
        .collect::<anyhow::Result<_>>()?;
    // A damaged or missing checkpoint, or a bad split, fails here, before any episode runs.
    for s in &specs {
        if let Some(path) = s.model_path() {
            LearnedController::load(path).with_context(|| format!("loading {}", path.display()))?;
        }
    }
    let scenarios: Vec<Scenario> = splits
        .iter()
        .map(|s| Scenario::load(s, None).with_context(|| format!("split `{s}`")))
        .collect::<anyhow::Result<_>>()?;
    let names: Vec<String> = scenarios.iter().map(|s| s.name.clone()).collect();
    std::fs::create_dir_all(&out).with_context(|| format!("creating {}", out.display()))?;
    let start = std::time::Instant::now();
    let pb = bar((controllers.len() * splits.len() * n) as u64, "episodes");
    let mut rows = Vec::new();
    let mut per_episode = String::from("split,controller,");
    per_episode.push_str(tracking_env::episode::CSV_HEADER);
    per_episode.push('\n');
    for sc in &scenarios {
        let seeds: Vec<u64> = (0..n as u64).map(|k| sc.seed + k).collect();
        for (c, spec) in controllers.iter().zip(&specs) {
            let t = std::time::Instant::now();
            let eps = episodes(spec, sc, &seeds, threads, &|| pb.inc(1))
                .with_context(|| format!("{c} on {}", sc.name))?;
            let row = SuiteRow::of(&sc.name, c, &eps);
            pb.suspend(|| {
                println!(
                    "{} | {c}: sr={:.3} tr={:.3} cr={:.3} mean_steps={:.1} ({:.1} s)",
                    sc.name,
                    row.sr,
                    row.tr,
                    row.cr,
                    row.mean_steps,
                    t.elapsed().as_secs_f64()
                )
            });
            for line in tracking_env::episode::csv_rows(&eps).lines() {
                per_episode.push_str(&format!("{},{c},{line}\n", sc.name));
            }
            rows.push(row);
        }
    }
    pb.finish_and_clear();
    let secs = start.elapsed().as_secs_f64();
    let md = format!(
        "{n} episodes per split and controller, the same seeds for every controller (each split's from its scenario's `seed`); {secs:.0} s with {threads} threads.\n\n{}",
        markdown(&rows)
    );
    let write = |name: &str, body: &str| -> anyhow::Result<()> {
        let p = out.join(name);
        std::fs::write(&p, body).with_context(|| format!("writing {}", p.display()))
    };
    write("suite.md", &md)?;
    write("suite.csv", &csv(&rows))?;
    write("episodes.csv", &per_episode)?;
    plot(&rows, &names, &controllers, &out.join("suite.png"))?;
    println!("{md}");
    println!("results: {}", out.display());
    for line in summary_lines(&rows, &names, &controllers) {
        println!("{line}");
    }
    Ok(())
}
