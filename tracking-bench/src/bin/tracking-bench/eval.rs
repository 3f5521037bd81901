//! `tracking-bench eval`: checkpoints scored on a seed split of a scenario, as a CSV and an
//! evaluation-curve PNG.

use std::path::PathBuf;

use anyhow::{Context, bail};
use tracking_env::Scenario;

fn eval_command(
    run: Option<&PathBuf>,
    checkpoints: &[PathBuf],
    scenario: &std::path::Path,
    split: tracking_bench::eval::Split,
    episodes: usize,
    (watch, record_in_sidecar): (bool, bool),
    out: Option<PathBuf>,
) -> anyhow::Result<()> {
    use tracking_bench::eval::{
        append_csv, plot_eval_curve, read_csv, run_checkpoints, score_checkpoint,
    };
    if run.is_none() && checkpoints.is_empty() {
        bail!("eval needs --run DIR or --checkpoints FILE...");
    }
    if episodes == 0 {
        bail!("--episodes must be at least 1");
    }
    let sc = Scenario::load(scenario, None)?;
    let csv = out.unwrap_or_else(|| {
        run.cloned()
            .unwrap_or_else(|| PathBuf::from("out/eval"))
            .join(format!("eval-{}-{}.csv", sc.name, split.name()))
    });
    if let Some(dir) = csv.parent() {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    let png = csv.with_extension("png");
    let mut rows = read_csv(&csv)?;
    let mut last_iteration = None;
    loop {
        let mut todo = checkpoints.to_vec();
        if let Some(r) = &run {
            todo.extend(run_checkpoints(r));
        }
        todo.retain(|p| !rows.iter().any(|r| r.checkpoint == p.display().to_string()));
        for p in &todo {
            let (row, _) = score_checkpoint(p, &sc, split, episodes)
                .with_context(|| format!("scoring {}", p.display()))?;
            println!(
                "{} iteration={} wall_min={:.1} {}",
                p.display(),
                row.iteration,
                row.wall_s / 60.0,
                row.summary.line()
            );
            append_csv(&csv, &row)?;
            if record_in_sidecar {
                let side_path = rl_policy::checkpoint::sidecar_path(p);
                let mut side = rl_policy::checkpoint::read_sidecar(p)?;
                if !side.extra.is_object() {
                    side.extra = serde_json::json!({});
                }
                // Keyed by the scenario file (two files may share a scenario name).
                let stem = scenario
                    .file_stem()
                    .map_or(row.scenario.clone(), |s| s.to_string_lossy().into_owned());
                let key = format!("{stem}/{}", row.split.name());
                side.extra["evaluation"][key] = serde_json::json!({
                    "split": row.split.name(),
                    "seeds": format!("{}..{}", row.first_seed, row.first_seed + episodes as u64 - 1),
                    "episodes": row.summary.episodes,
                    "completion": row.summary.completion,
                    "completion_ci95": [row.summary.completion_ci.0, row.summary.completion_ci.1],
                    "mean_steps": row.summary.mean_steps,
                    "steps_ci95": row.summary.steps_ci95,
                    "sr": row.summary.sr_tr_cr.map(|m| m.0),
                    "tr": row.summary.sr_tr_cr.map(|m| m.1),
                    "cr": row.summary.sr_tr_cr.map(|m| m.2),
                    "command": format!(
                        "tracking-bench eval --checkpoints {} --scenario {} --split {} --episodes {} --record-in-sidecar",
                        p.display(), scenario.display(), row.split.name(), episodes
                    ),
                });
                let tmp = side_path.with_extension("json.tmp");
                std::fs::write(&tmp, serde_json::to_string_pretty(&side)?)
                    .with_context(|| format!("writing {}", tmp.display()))?;
                std::fs::rename(&tmp, &side_path)
                    .with_context(|| format!("writing {}", side_path.display()))?;
            }
            rows.push(row);
            plot_eval_curve(&rows, &png)?;
        }
        if !watch {
            break;
        }
        if last_iteration.is_none()
            && let Some(r) = &run
            && let Some(p) = run_checkpoints(r).last()
        {
            let side = rl_policy::checkpoint::read_sidecar(p)?;
            last_iteration = side.extra["trainer"]["config"]["total_iterations"].as_u64();
        }
        let done = rows
            .iter()
            .map(|r| r.iteration as u64)
            .max()
            .zip(last_iteration)
            .is_some_and(|(have, want)| have >= want);
        if done {
            break;
        }
        std::thread::sleep(std::time::Duration::from_secs(20));
    }
    println!("csv: {} png: {}", csv.display(), png.display());
    if let Some(best) = rows.iter().max_by(|a, b| {
        (a.summary.completion, a.summary.mean_steps)
            .partial_cmp(&(b.summary.completion, b.summary.mean_steps))
            .unwrap_or(std::cmp::Ordering::Equal)
    }) {
        println!(
            "checkpoints={} best={} best_iteration={} {}",
            rows.len(),
            best.checkpoint,
            best.iteration,
            best.summary.line()
        );
    }
    Ok(())
}

/// The arguments of `tracking-bench eval`.
#[derive(clap::Args)]
pub struct Args {
    /// A run folder: scores each of its checkpoints not yet in the CSV.
    #[arg(long)]
    pub run: Option<PathBuf>,
    /// Checkpoints to score (instead of, or beside, `--run`'s).
    #[arg(long, num_args = 1..)]
    pub checkpoints: Vec<PathBuf>,
    /// Scenario: a shipped name or a TOML file.
    #[arg(long, default_value = "train")]
    pub scenario: PathBuf,
    /// Seed split.
    #[arg(long, value_enum, default_value = "validation")]
    pub split: tracking_bench::eval::Split,
    /// Episodes per checkpoint.
    #[arg(long, default_value_t = 50)]
    pub episodes: usize,
    /// Keep watching `--run` for new checkpoints until its last iteration is scored.
    #[arg(long)]
    pub watch: bool,
    /// Also record each result (split, seeds, figures) in the checkpoint's sidecar,
    /// under `extra.evaluation."<scenario file stem>/<split>"` (for shipped models).
    #[arg(long)]
    pub record_in_sidecar: bool,
    /// The CSV (default `<run>/eval-<scenario>-<split>.csv`, or
    /// `out/eval/eval-<scenario>-<split>.csv` without `--run`); the PNG goes beside it.
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// Runs the command.
pub fn run(args: Args) -> anyhow::Result<()> {
    let Args {
        run,
        checkpoints,
        scenario,
        split,
        episodes,
        watch,
        record_in_sidecar,
        out,
    } = args;
    eval_command(
        run.as_ref(),
        &checkpoints,
        &scenario,
        split,
        episodes,
        (watch, record_in_sidecar),
        out,
    )
}
