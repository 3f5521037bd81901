//! `tracking-bench compare`: Fig. 8, every controller on the same episodes under the four
//! randomness conditions.

use std::path::PathBuf;

use anyhow::{Context, bail};
use tracking_bench::baselines::{Kcf, Mil, ThreeStageController, ThreeStageGains};
use tracking_bench::rollout::HighLevel;
use tracking_bench::{Oracle, OracleGains, Scenario};

use crate::{bar, grey_mil};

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
    use tracking_bench::compare::{CompareRow, Condition, csv, markdown, plot, run_controller};
    let base = Scenario::load(scenario, None)?;
    let seed = seed.unwrap_or(base.seed);
    if episodes == 0 {
        bail!("--episodes must be at least 1");
    }
    use tracking_bench::train::{DEFAULT_MODEL, DISTILLED_MODEL, shipped_model};
    let default_list = controllers.join(",") == DEFAULT_CONTROLLERS;
    let model = match model {
        Some(m) => m.to_path_buf(),
        None if controllers.iter().any(|c| c == "learned") => shipped_model(DEFAULT_MODEL)?,
        None => PathBuf::new(),
    };
    let distilled = match distilled {
        Some(m) => Some(m.to_path_buf()),
        None => shipped_model(DISTILLED_MODEL).ok(),
    };
    if default_list && distilled.is_none() {
        controllers.retain(|c| c != "distilled");
    }
    let distilled = distilled.unwrap_or_default();
    for c in &controllers {
        if ![
            "learned",
            "distilled",
            "kcf",
            "mil",
            "mil-grey",
            "oracle",
            "hover",
        ]
        .contains(&c.as_str())
        {
            bail!(
                "unknown controller `{c}` (learned, distilled, kcf, mil, mil-grey, oracle, hover)"
            );
        }
    }
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let load = |p: &std::path::Path| -> anyhow::Result<rl_policy::FastNet> {
        Ok(rl_policy::FastNet::load(p)
            .with_context(|| format!("loading {}", p.display()))?
            .0)
    };
    let nets: Vec<(String, rl_policy::FastNet)> = controllers
        .iter()
        .filter_map(|c| match c.as_str() {
            "learned" => Some((c.clone(), load(&model))),
            "distilled" => Some((c.clone(), load(&distilled))),
            _ => None,
        })
        .map(|(c, n)| n.map(|n| (c, n)))
        .collect::<anyhow::Result<_>>()?;
    let pb = bar((controllers.len() * 4 * episodes) as u64, "episodes");
    let mut rows = Vec::new();
    for cond in Condition::ALL {
        let sc = cond.apply(&base)?;
        for c in &controllers {
            let eps = match c.as_str() {
                "learned" | "distilled" => {
                    let net = &nets.iter().find(|(n, _)| n == c).expect("loaded").1;
                    let seeds: Vec<u64> = (0..episodes as u64).map(|k| seed + k).collect();
                    let eps = tracking_bench::eval::evaluate(net, &sc, &seeds)?;
                    pb.inc(episodes as u64);
                    eps
                }
                other => {
                    let mut ctrl: Box<dyn HighLevel> = match other {
                        "kcf" => Box::new(ThreeStageController::new(
                            Kcf::default(),
                            &sc,
                            ThreeStageGains::default(),
                        )),
                        "mil" => Box::new(ThreeStageController::new(
                            Mil::default(),
                            &sc,
                            ThreeStageGains::default(),
                        )),
                        "mil-grey" => Box::new(ThreeStageController::new(
                            Mil::new(grey_mil()),
                            &sc,
                            ThreeStageGains::default(),
                        )),
                        "oracle" => Box::new(Oracle::new(&sc, OracleGains::default())),
                        _ => Box::new(tracking_bench::rollout::Hover {
                            action_dim: sc.action.dim(),
                        }),
                    };
                    run_controller(&sc, ctrl.as_mut(), seed, episodes, &mut || pb.inc(1))?
                }
            };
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
    /// Controllers, comma-separated (learned, distilled, kcf, mil, mil-grey, oracle,
    /// hover).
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
