//! `tracking-bench compare`: Fig. 8, every controller on the same episodes under the four
//! randomness conditions; `episodes.csv` holds every episode's metrics (SR, TR, CR
//! included).

use std::path::PathBuf;

use anyhow::{Context, bail};
use tracking_baselines::learned::{DEFAULT_MODEL, DISTILLED_MODEL, shipped_model};
use tracking_baselines::registry::GUARD_SUFFIX;
use tracking_baselines::{ControllerSpec, LearnedController};
use tracking_env::Scenario;

use crate::bar;
use crate::rollout::spec_with_model;

/// `--controllers` when not given.
const DEFAULT_CONTROLLERS: &str = "learned,distilled,kcf,mil,mil-grey,oracle,hover";

fn compare_command(
    model: Option<&std::path::Path>,
    distilled: Option<&std::path::Path>,
    scenario: &std::path::Path,
    mut controllers: Vec<String>,
    episodes: usize,
    seed: Option<u64>,
    out: &std::path::Path,
) -> anyhow::Result<()> {
    use tracking_bench::compare::{CompareRow, Condition, csv, markdown, plot};
    let base = Scenario::load(scenario, None)?;
    let seed = seed.unwrap_or(base.seed);
    if episodes == 0 {
        bail!("--episodes must be at least 1");
    }
    // The default list skips the teacher-student model when it is not shipped here.
    if controllers.join(",") == DEFAULT_CONTROLLERS
        && distilled.is_none()
        && shipped_model(DISTILLED_MODEL).is_err()
    {
        controllers.retain(|c| c != DISTILLED_MODEL);
    }
    let specs: Vec<ControllerSpec> = controllers
        .iter()
        .map(|c| match c.strip_suffix(GUARD_SUFFIX).unwrap_or(c) {
            DEFAULT_MODEL => spec_with_model(c, model),
            DISTILLED_MODEL => spec_with_model(c, distilled),
            _ => spec_with_model(c, None),
        })
        .collect::<anyhow::Result<_>>()?;
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    // A damaged or missing checkpoint fails here, before any episode runs.
    for s in &specs {
        if let Some(path) = s.model_path() {
            LearnedController::load(path).with_context(|| format!("loading {}", path.display()))?;
        }
    }
    let pb = bar((controllers.len() * 4 * episodes) as u64, "episodes");
    let mut rows = Vec::new();
    let mut per_episode = format!(
        "colours,speed,controller,{}\n",
        tracking_env::episode::CSV_HEADER
    );
    let seeds: Vec<u64> = (0..episodes as u64).map(|k| seed + k).collect();
    for cond in Condition::ALL {
        let sc = cond.apply(&base)?;
        for (c, spec) in controllers.iter().zip(&specs) {
            let eps = spec.episodes(&sc, &seeds, &mut |_| pb.inc(1))?;
            let kind = |random: bool| if random { "random" } else { "fixed" };
            for line in tracking_env::episode::csv_rows(&eps).lines() {
                per_episode.push_str(&format!(
                    "{},{},{c},{line}\n",
                    kind(cond.colours_per_step),
                    kind(cond.speed_per_step)
                ));
            }
            let row = CompareRow::of(c, cond, &eps);
            pb.suspend(|| {
                println!(
                    "{} | {}: mean_steps={:.1} min={} max={} completion={:.2}",
                    cond.label(),
                    c,
                    row.mean_steps,
                    row.min_steps,
                    row.max_steps,
                    row.completion
                )
            });
            rows.push(row);
        }
    }
    pb.finish_and_clear();
    let md = format!(
        "Scenario `{}`, {} episodes per condition (seeds {}..{}), the same for every controller.\n\n{}",
        base.name,
        episodes,
        seed,
        seed + episodes as u64 - 1,
        markdown(&rows)
    );
    let write = |name: &str, body: &str| -> anyhow::Result<()> {
        let p = out.join(name);
        std::fs::write(&p, body).with_context(|| format!("writing {}", p.display()))
    };
    write("compare.md", &md)?;
    write("compare.csv", &csv(&rows))?;
    write("episodes.csv", &per_episode)?;
    plot(&rows, &controllers, &out.join("compare.png"))?;
    println!("{md}");
    println!("results: {}", out.display());
    let mean = |c: &str| {
        let v: Vec<f64> = rows
            .iter()
            .filter(|r| r.controller == c)
            .map(|r| r.mean_steps)
            .collect();
        v.iter().sum::<f64>() / v.len().max(1) as f64
    };
    let line: Vec<String> = controllers
        .iter()
        .map(|c| format!("{c}={:.1}", mean(c)))
        .collect();
    println!("mean_steps {}", line.join(" "));
    Ok(())
}

/// The arguments of `tracking-bench compare`.
#[derive(clap::Args)]
pub struct Args {
    /// The paper-method model (default: the shipped `learned`).
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// The teacher-student model (default: the shipped `distilled`; skipped when it is
    /// absent and the controller was not asked for by name).
    #[arg(long)]
    pub distilled: Option<PathBuf>,
    /// Scenario (its speed must be the paper's `random` profile).
    #[arg(long, default_value = "eval-25m")]
    pub scenario: PathBuf,
    /// Controllers, comma-separated, as `rollout --controller` names them (learned,
    /// distilled, kcf, mil, mil-grey, oracle, hover, another shipped model's name or a
    /// `.safetensors` checkpoint).
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "learned,distilled,kcf,mil,mil-grey,oracle,hover"
    )]
    pub controllers: Vec<String>,
    /// Episodes per condition and controller (the paper: 10).
    #[arg(long, default_value_t = 10)]
    pub episodes: usize,
    /// First episode seed (default: the scenario's); episode k uses seed + k in every
    /// condition and for every controller.
    #[arg(long)]
    pub seed: Option<u64>,
    /// Output folder.
    #[arg(long, default_value = "out/compare")]
    pub out: PathBuf,
}

/// Runs the command.
pub fn run(args: Args) -> anyhow::Result<()> {
    let Args {
        model,
        distilled,
        scenario,
        controllers,
        episodes,
        seed,
        out,
    } = args;
    compare_command(
        model.as_deref(),
        distilled.as_deref(),
        &scenario,
        controllers,
        episodes,
        seed,
        &out,
    )
}
