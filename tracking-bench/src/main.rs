//! `tracking-bench`: run controllers on the active-tracking task and measure the simulator.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, bail};
use clap::{Parser, Subcommand, ValueEnum};
use indicatif::{ProgressBar, ProgressStyle};
use ppo_aux::VecEnv;
use tracking_bench::baselines::sequence::{
    SyntheticConfig, person, read_folder, run_tracker, score, synthetic, write_folder,
};
use tracking_bench::baselines::{Kcf, Mil, Rect, ThreeStageController, ThreeStageGains, Tracker};
use tracking_bench::oracle::oracle_actions;
use tracking_bench::rollout::HighLevel;
use tracking_bench::rollout::{Recording, Summary, run_episode, write_metrics, write_recording};
use tracking_bench::train::{LearnedController, TrainConfig};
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
    /// KCF tracker + high-level PID (three-stage baseline).
    Kcf,
    /// MIL tracker + high-level PID (three-stage baseline), fed the colour frame as
    /// OpenCV's users feed it (it sums the blue channel).
    Mil,
    /// The same, fed the grey frame (what an OpenCV user who converts to grey first gets).
    MilGrey,
    /// A network trained with the paper's method (`--model`, default the shipped
    /// `models/learned.safetensors`), deterministic actions.
    Learned,
    /// The teacher-student network (`--model`, default `models/distilled.safetensors`).
    Distilled,
    /// Zero commands (hover in place): the floor a tracker has to beat.
    Hover,
}

#[derive(Clone, Copy, ValueEnum)]
enum TrackerKind {
    /// Kernelized correlation filter (OpenCV's defaults).
    Kcf,
    /// Multiple-instance learning (OpenCV's defaults).
    Mil,
}

#[derive(Clone, Copy, ValueEnum)]
enum SequenceKind {
    /// A textured patch over a textured background.
    Synthetic,
    /// The walking person seen by the oracle-flown camera.
    Person,
}

fn tracker(kind: TrackerKind) -> Box<dyn Tracker> {
    match kind {
        TrackerKind::Kcf => Box::new(Kcf::default()),
        TrackerKind::Mil => Box::new(Mil::default()),
    }
}

/// OpenCV's MIL on the grey frame (BT.601 luma) instead of the colour frame's blue channel.
fn grey_mil() -> tracking_bench::baselines::mil::MilParams {
    tracking_bench::baselines::mil::MilParams {
        image: tracking_bench::baselines::mil::MilImage::Luma,
        ..Default::default()
    }
}

fn parse_box(s: &str) -> anyhow::Result<Rect> {
    let v: Vec<f64> = s
        .split(',')
        .map(|x| x.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .with_context(|| format!("--init {s:?}: expected X,Y,W,H"))?;
    if v.len() != 4 {
        bail!("--init {s:?}: expected four numbers X,Y,W,H");
    }
    let r = Rect::new(v[0], v[1], v[2], v[3]);
    if !r.is_valid() {
        bail!("--init {s:?}: the box must be finite with positive size");
    }
    Ok(r)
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
        /// Checkpoint of `--controller learned` or `distilled` (a `.safetensors` with its
        /// `.json`; default: the shipped model).
        #[arg(long)]
        model: Option<PathBuf>,
    },
    /// Trains the learned controller with PPO and the auxiliary losses.
    Train {
        /// Run configuration (TOML; `tracking-bench/configs/paper.toml` is Table 1).
        #[arg(long, default_value = "tracking-bench/configs/paper.toml")]
        config: PathBuf,
        /// Output folder (metrics, checkpoints, learning curve).
        #[arg(long, default_value = "runs/paper")]
        out: PathBuf,
        /// Continue from this checkpoint (its settings must match the config's but for
        /// `total_iterations`).
        #[arg(long)]
        resume: Option<PathBuf>,
        /// Start from this checkpoint's weights (a distilled network, say) instead of a
        /// fresh network: fine-tuning.
        #[arg(long)]
        init: Option<PathBuf>,
        /// Overrides the config's `ppo.seed` (training seeds of one recipe).
        #[arg(long)]
        seed: Option<u64>,
    },
    /// Distils the privileged oracle into the camera network (DAgger: states the student
    /// visits, labelled with the oracle's commands; auxiliary losses on).
    Distill {
        /// Run configuration (TOML; `tracking-bench/configs/distill.toml`).
        #[arg(long, default_value = "tracking-bench/configs/distill.toml")]
        config: PathBuf,
        /// Output folder (metrics, checkpoints, learning curve).
        #[arg(long, default_value = "runs/distill")]
        out: PathBuf,
        /// Continue from this checkpoint.
        #[arg(long)]
        resume: Option<PathBuf>,
    },
    /// Fig. 8: every controller on the same episodes of the unseen path under the four
    /// randomness conditions (colours fixed or new every step, crossed with speed fixed
    /// or new every step); writes `compare.md`, `compare.csv` and `compare.png`.
    Compare {
        /// The paper-method model (`learned`).
        #[arg(long, default_value = tracking_bench::train::DEFAULT_MODEL)]
        model: PathBuf,
        /// The teacher-student model (`distilled`); skipped when the file is absent and
        /// the controller was not asked for by name.
        #[arg(long, default_value = tracking_bench::train::DISTILLED_MODEL)]
        distilled: PathBuf,
        /// Scenario (its speed must be the paper's `random` profile).
        #[arg(long, default_value = "tracking-bench/scenarios/eval-25m.toml")]
        scenario: PathBuf,
        /// Controllers, comma-separated (learned, distilled, kcf, mil, mil-grey, oracle,
        /// hover).
        #[arg(
            long,
            value_delimiter = ',',
            default_value = "learned,distilled,kcf,mil,mil-grey,oracle,hover"
        )]
        controllers: Vec<String>,
        /// Episodes per condition and controller (the paper: 10).
        #[arg(long, default_value_t = 10)]
        episodes: usize,
        /// First episode seed (default: the scenario's); episode k uses seed + k in every
        /// condition and for every controller.
        #[arg(long)]
        seed: Option<u64>,
        /// Output folder.
        #[arg(long, default_value = "out/compare")]
        out: PathBuf,
    },
    /// Fig. 5: trains every ablation setting for the same budget, scores each checkpoint on
    /// validation seeds of the 25 m path, and draws the learning curves and the table.
    /// Finished runs (their logs under `--logs`) are skipped, an interrupted one resumes
    /// from its last checkpoint.
    Ablate {
        /// The base recipe every setting derives from.
        #[arg(long, default_value = "tracking-bench/configs/mastery.toml")]
        config: PathBuf,
        /// Settings, comma-separated (default: all; `ablate --list` names them).
        #[arg(long, value_delimiter = ',')]
        settings: Vec<String>,
        /// Training seeds, comma-separated; runs go seed-major (every setting's first
        /// seed before any second seed).
        #[arg(long, value_delimiter = ',', default_value = "1,2")]
        seeds: Vec<u64>,
        /// Iterations per run: the first iterations of the base recipe's schedule.
        #[arg(long, default_value_t = 20)]
        iterations: usize,
        /// Validation episodes per checkpoint.
        #[arg(long, default_value_t = 20)]
        episodes: usize,
        /// Evaluation scenario.
        #[arg(long, default_value = "tracking-bench/scenarios/eval-25m.toml")]
        scenario: PathBuf,
        /// Where runs keep checkpoints.
        #[arg(long, default_value = "runs/ablate")]
        runs: PathBuf,
        /// Where the small logs and the figures go (committed).
        #[arg(long, default_value = "docs/src/runs/ablate")]
        logs: PathBuf,
        /// Only redraw the figures and the table from the logs.
        #[arg(long)]
        plot_only: bool,
        /// Print the settings and exit.
        #[arg(long)]
        list: bool,
    },
    /// Figs. 9-13 from one test episode: commands against the true errors (scatter with a
    /// fitted cubic, time series), three six-step windows of O, sigmoid(Z) and W, and an
    /// animated GIF, under `--out`.
    Visualise {
        /// The network (default: the shipped paper-method model).
        #[arg(long, default_value = tracking_bench::train::DEFAULT_MODEL)]
        model: PathBuf,
        /// Scenario (the paper: the 25 m path, colours and speed random every step).
        #[arg(long, default_value = "tracking-bench/scenarios/eval-25m.toml")]
        scenario: PathBuf,
        /// Episode seed (default: the first test seed of the scenario).
        #[arg(long)]
        seed: Option<u64>,
        /// Output folder.
        #[arg(long, default_value = "out/visualise")]
        out: PathBuf,
    },
    /// Redraws a run's learning curve (with the update's diagnostics) from its
    /// `metrics.jsonl`, without training.
    Curve {
        /// The run folder (or a folder holding a copied `metrics.jsonl`).
        #[arg(long)]
        run: PathBuf,
        /// The PNG (default `<run>/learning_curve.png`).
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Scores checkpoints on a seed split of a scenario (validation seeds to choose a
    /// checkpoint, test seeds to report it): a CSV row per checkpoint with 95% intervals
    /// and an evaluation-curve PNG against wall-clock and env steps.
    Eval {
        /// A run folder: scores each of its checkpoints not yet in the CSV.
        #[arg(long)]
        run: Option<PathBuf>,
        /// Checkpoints to score (instead of, or beside, `--run`'s).
        #[arg(long, num_args = 1..)]
        checkpoints: Vec<PathBuf>,
        /// Scenario file.
        #[arg(long, default_value = "tracking-bench/scenarios/train.toml")]
        scenario: PathBuf,
        /// Seed split.
        #[arg(long, value_enum, default_value = "validation")]
        split: tracking_bench::eval::Split,
        /// Episodes per checkpoint.
        #[arg(long, default_value_t = 50)]
        episodes: usize,
        /// Keep watching `--run` for new checkpoints until its last iteration is scored.
        #[arg(long)]
        watch: bool,
        /// Also record each result (split, seeds, figures) in the checkpoint's sidecar,
        /// under `extra.evaluation."<scenario file stem>/<split>"` (for shipped models).
        #[arg(long)]
        record_in_sidecar: bool,
        /// The CSV (default `<run>/eval-<scenario>-<split>.csv`, or
        /// `out/eval/eval-<scenario>-<split>.csv` without `--run`); the PNG goes beside it.
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Runs a passive tracker over a folder of PNG frames and writes the boxes as JSON;
    /// with a `gt.json` in the folder, also scores them.
    Track {
        /// Which tracker.
        #[arg(long, value_enum)]
        tracker: TrackerKind,
        /// Folder of PNG frames (file-name order), optionally with `gt.json`.
        #[arg(long)]
        frames: PathBuf,
        /// Initial box `X,Y,W,H` in pixels.
        #[arg(long)]
        init: String,
        /// Where the boxes go (default: `<frames>/boxes_<tracker>.json`).
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Writes a tracking sequence with ground truth (PNG frames and `gt.json`).
    MakeSequence {
        /// What to generate.
        #[arg(long, value_enum)]
        kind: SequenceKind,
        /// Seed.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Most frames.
        #[arg(long, default_value_t = 120)]
        frames: usize,
        /// Scenario of person sequences (one palette per episode is forced: a passive
        /// tracker cannot follow colours that change at every step).
        #[arg(long, default_value = "tracking-bench/scenarios/train.toml")]
        scenario: PathBuf,
        /// Output folder.
        #[arg(long)]
        out: PathBuf,
    },
    /// Times one PPO iteration of the paper's network on the training task, stage by
    /// stage (environment, inference, update), with the process's peak memory.
    BenchIteration {
        /// Run configuration (its scenario, actors and PPO settings).
        #[arg(long, default_value = "tracking-bench/configs/paper.toml")]
        config: PathBuf,
        /// Steps per actor (overrides the config's `num_steps`).
        #[arg(long)]
        num_steps: Option<usize>,
        /// Minibatch size (overrides the config's `minibatch_size`).
        #[arg(long)]
        minibatch: Option<usize>,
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

fn compare_command(
    model: &std::path::Path,
    distilled: &std::path::Path,
    scenario: &std::path::Path,
    mut controllers: Vec<String>,
    episodes: usize,
    seed: Option<u64>,
    out: &std::path::Path,
) -> anyhow::Result<()> {
    use tracking_bench::compare::{CompareRow, Condition, csv, markdown, plot, run_controller};
    let base = Scenario::from_path(scenario)?;
    let seed = seed.unwrap_or(base.seed);
    if episodes == 0 {
        bail!("--episodes must be at least 1");
    }
    let default_list = controllers.join(",") == "learned,distilled,kcf,mil,oracle,hover";
    if default_list && !distilled.exists() {
        controllers.retain(|c| c != "distilled");
    }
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
            "learned" => Some((c.clone(), load(model))),
            "distilled" => Some((c.clone(), load(distilled))),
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
    if !plot_only {
        if iterations == 0 || episodes == 0 || seeds.is_empty() {
            bail!("--iterations, --episodes and --seeds must be positive");
        }
        let base = TrainConfig::from_path(config)?;
        let train_sc = base.load_scenario()?;
        let opts = AblateOptions {
            base,
            eval_scenario: Scenario::from_path(scenario)?,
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
                write_report(logs, &all)?;
            }
            pb.inc(1);
        }
        pb.finish_and_clear();
    }
    let results = write_report(logs, &all)?;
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
    let sc = Scenario::from_path(scenario)?;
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
            model,
        } => {
            let sc = Scenario::from_path(&scenario)?;
            let seed = seed.unwrap_or(sc.seed);
            let mut env = TrackingEnv::new(sc.clone())?;
            let mut ctrl: Box<dyn HighLevel> = match controller {
                ControllerKind::Oracle => Box::new(Oracle::new(&sc, OracleGains::default())),
                ControllerKind::Kcf => Box::new(ThreeStageController::new(
                    Kcf::default(),
                    &sc,
                    ThreeStageGains::default(),
                )),
                ControllerKind::Mil => Box::new(ThreeStageController::new(
                    Mil::default(),
                    &sc,
                    ThreeStageGains::default(),
                )),
                ControllerKind::MilGrey => Box::new(ThreeStageController::new(
                    Mil::new(grey_mil()),
                    &sc,
                    ThreeStageGains::default(),
                )),
                ControllerKind::Learned => {
                    let m = model
                        .unwrap_or_else(|| PathBuf::from(tracking_bench::train::DEFAULT_MODEL));
                    Box::new(
                        LearnedController::load(&m)
                            .with_context(|| format!("loading {}", m.display()))?,
                    )
                }
                ControllerKind::Distilled => {
                    let m = model
                        .unwrap_or_else(|| PathBuf::from(tracking_bench::train::DISTILLED_MODEL));
                    Box::new(
                        LearnedController::load(&m)
                            .with_context(|| format!("loading {}", m.display()))?,
                    )
                }
                ControllerKind::Hover => Box::new(tracking_bench::rollout::Hover {
                    action_dim: match sc.action {
                        tracking_bench::scenario::ActionMode::Velocity => 2,
                        tracking_bench::scenario::ActionMode::Motor => 4,
                    },
                }),
            };
            let pb = bar(episodes as u64, "episodes");
            let mut eps = Vec::with_capacity(episodes);
            for k in 0..episodes {
                let mut rec = record.as_ref().map(|_| Recording::default());
                let m = run_episode(&mut env, ctrl.as_mut(), k, seed + k as u64, rec.as_mut())?;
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
        Command::Compare {
            model,
            distilled,
            scenario,
            controllers,
            episodes,
            seed,
            out,
        } => compare_command(
            &model,
            &distilled,
            &scenario,
            controllers,
            episodes,
            seed,
            &out,
        )?,
        Command::Ablate {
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
        } => ablate_command(
            &config,
            &settings,
            &seeds,
            (iterations, episodes),
            &scenario,
            (&runs, &logs),
            (plot_only, list),
        )?,
        Command::Visualise {
            model,
            scenario,
            seed,
            out,
        } => {
            use tracking_bench::visualise::{record, write_figures};
            let sc = Scenario::from_path(&scenario)?;
            let seed = seed.unwrap_or(sc.seed + tracking_bench::eval::Split::Test.offset());
            let (net, _) = rl_policy::FastNet::load(&model)
                .with_context(|| format!("loading {}", model.display()))?;
            let steps = record(&net, &sc, seed)?;
            let mut env = TrackingEnv::new(sc.clone())?;
            env.reset(seed)?;
            let size = (sc.camera.width, sc.camera.height);
            let last_end = {
                // The episode's end reason, replayed through the controller for the record.
                let mut ctrl = LearnedController::load(&model)?;
                run_episode(&mut env, &mut ctrl, 0, seed, None)?
            };
            let summary = write_figures(&steps, last_end.success, size, &out)?;
            let json = serde_json::to_string_pretty(&summary)?;
            std::fs::write(out.join("summary.json"), &json)
                .with_context(|| format!("writing {}", out.join("summary.json").display()))?;
            println!("{json}");
            println!(
                "figures: {} steps={} success={} yaw_slope={:.2} yaw_saturation_rad={}",
                out.display(),
                summary.steps,
                summary.success,
                summary.yaw_slope_small_error,
                summary
                    .yaw_saturation_rad
                    .map_or("none".into(), |x| format!("{x:.3}"))
            );
        }
        Command::Curve { run, out } => {
            let history = ppo_aux::metrics::read_jsonl(&run.join("metrics.jsonl"))?;
            let png = out.unwrap_or_else(|| run.join("learning_curve.png"));
            tracking_bench::train::plot_learning_curve(&history, &png)?;
            println!("iterations={} png={}", history.len(), png.display());
        }
        Command::Eval {
            run,
            checkpoints,
            scenario,
            split,
            episodes,
            watch,
            record_in_sidecar,
            out,
        } => eval_command(
            run.as_ref(),
            &checkpoints,
            &scenario,
            split,
            episodes,
            (watch, record_in_sidecar),
            out,
        )?,
        Command::Track {
            tracker: kind,
            frames,
            init,
            out,
        } => {
            let init = parse_box(&init)?;
            let (seq, gt) = read_folder(&frames)?;
            let mut tr = tracker(kind);
            let (boxes, secs) = run_tracker(tr.as_mut(), seq.width, seq.height, &seq.frames, init)?;
            let name = tr.name();
            let json = serde_json::json!({
                "tracker": name,
                "bboxes_xywh": boxes.iter().map(|b| b.map(|(r, _)| [r.x, r.y, r.w, r.h])).collect::<Vec<_>>(),
                "confidence": boxes.iter().map(|b| b.map(|(_, c)| c)).collect::<Vec<_>>(),
            });
            let out = out.unwrap_or_else(|| frames.join(format!("boxes_{name}.json")));
            std::fs::write(&out, serde_json::to_string_pretty(&json)?)
                .with_context(|| format!("writing {}", out.display()))?;
            println!("boxes: {}", out.display());
            match gt {
                Some(gt) => println!("{}", score(&boxes, &gt, secs).line()),
                None => println!(
                    "frames={} fps={:.1}",
                    boxes.len(),
                    (boxes.len().saturating_sub(1)) as f64 / secs.max(1e-12)
                ),
            }
        }
        Command::Distill {
            config,
            out,
            resume,
        } => {
            let cfg = tracking_bench::train::DistillRunConfig::from_path(&config)?;
            let log = tracking_bench::train::distill(&cfg, &out, resume.as_deref(), true)?;
            if let Some(m) = log.last() {
                println!(
                    "iterations={} global_step={} episodic_length={} sps={:.1}",
                    m.iteration,
                    m.global_step,
                    m.episodic_length.map_or("-".into(), |r| format!("{r:.1}")),
                    m.sps
                );
            }
        }
        Command::Train {
            config,
            out,
            resume,
            init,
            seed,
        } => {
            let mut cfg = TrainConfig::from_path(&config)?;
            if let Some(s) = seed {
                cfg.ppo.seed = s;
            }
            let log = tracking_bench::train::train_from(
                &cfg,
                &out,
                resume.as_deref(),
                init.as_deref(),
                true,
            )?;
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
        }
        Command::BenchIteration {
            config,
            num_steps,
            minibatch,
        } => {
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
        }
        Command::MakeSequence {
            kind,
            seed,
            frames,
            scenario,
            out,
        } => {
            let seq = match kind {
                SequenceKind::Synthetic => synthetic(
                    &SyntheticConfig {
                        frames,
                        ..SyntheticConfig::default()
                    },
                    seed,
                ),
                SequenceKind::Person => {
                    let mut sc = Scenario::from_path(&scenario)?;
                    sc.walker.appearance = target_walker::Appearance::RandomPerEpisode;
                    person(&sc, seed, frames)?
                }
            };
            write_folder(&seq, &out)?;
            let b = seq.truth[0];
            println!(
                "{} frames in {}; initial box {},{},{},{}",
                seq.frames.len(),
                out.display(),
                b.x,
                b.y,
                b.w,
                b.h
            );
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

/// One PPO iteration of `net` on the configured task.
fn one_iteration<P: rl_policy::Policy>(
    net: P,
    cfg: &TrainConfig,
    env: &mut TrackingVecEnv,
) -> anyhow::Result<ppo_aux::IterationMetrics> {
    let mut trainer = ppo_aux::PpoTrainer::new(net, cfg.ppo.clone())?;
    Ok(ppo_aux::Trainer::iterate(&mut trainer, env)?)
}
