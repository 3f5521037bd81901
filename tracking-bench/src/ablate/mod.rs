//! `tracking-bench ablate`: the ablations of Fig. 5 at a fixed environment-step budget.
//!
//! Fig. 5a sets the hierarchical framework (two speed commands, the PID below) against
//! end-to-end control (four rotor thrusts); Fig. 5b switches the auxiliary losses on and
//! off. Each [`Setting`] derives a run from one base recipe by changing only what it
//! names; every run trains for the same number of iterations (the first iterations of the
//! base recipe's schedule) and every checkpoint is scored the same way: validation seeds of
//! the unseen 25 m path ([`crate::eval`]). Runs live under a run folder (checkpoints) and
//! their small logs (metrics JSONL, evaluation CSV) under a log folder that is committed,
//! so [`plot`] redraws every figure from the logs alone.

use std::path::{Path, PathBuf};

use ppo_aux::{DepChannels, IterationMetrics};
use rl_policy::FastNet;
use serde::Serialize;

use crate::error::{Error, Result};
use crate::eval::{EvalRow, Split, append_csv, read_csv, score_checkpoint};
use crate::train::{TrainConfig, train_until};
use tracking_env::{ActionMode, Scenario};

mod figure;
pub use figure::plot;

/// Which panel of Fig. 5 a setting belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Group {
    /// Two normalised speed commands flown by the cascaded PID (Fig. 5a, 5b).
    Hierarchical,
    /// Four normalised rotor thrusts (Fig. 5a).
    EndToEnd,
    /// This project's deviations, each against the paper's variant.
    Deviation,
}

impl Group {
    /// The panel title.
    pub fn title(self) -> &'static str {
        match self {
            Group::Hierarchical => "hierarchical (speed commands + PID)",
            Group::EndToEnd => "end-to-end (rotor thrusts)",
            Group::Deviation => "deviations (hierarchical, both losses)",
        }
    }
}

/// One ablation setting: what it changes in the base recipe.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Setting {
    /// Name (run folder and table row).
    pub name: &'static str,
    /// Its panel.
    pub group: Group,
    /// Rotor thrusts instead of speed commands.
    pub motor: bool,
    /// The segmentation loss (Eq. 17).
    pub seg: bool,
    /// The motion-in-depth loss (Eq. 20).
    pub dep: bool,
    /// Where the motion-in-depth label is regressed (`None`: the base recipe's choice).
    pub dep_channels: Option<DepChannels>,
    /// Minibatches of consecutive-step runs as in the base recipe (`false`: the plain
    /// shuffle of independent samples, `chunk_len = 1`).
    pub shared_frames: bool,
}

const fn setting(name: &'static str, group: Group, motor: bool, seg: bool, dep: bool) -> Setting {
    Setting {
        name,
        group,
        motor,
        seg,
        dep,
        dep_channels: None,
        shared_frames: true,
    }
}

/// The settings: Fig. 5's eight, then the deviations.
pub fn settings() -> Vec<Setting> {
    use Group::*;
    vec![
        setting("hier-both", Hierarchical, false, true, true),
        setting("hier-seg", Hierarchical, false, true, false),
        setting("hier-dep", Hierarchical, false, false, true),
        setting("hier-none", Hierarchical, false, false, false),
        setting("e2e-both", EndToEnd, true, true, true),
        setting("e2e-seg", EndToEnd, true, true, false),
        setting("e2e-dep", EndToEnd, true, false, true),
        setting("e2e-none", EndToEnd, true, false, false),
        Setting {
            dep_channels: Some(DepChannels::All),
            ..setting("hier-both-dep-all", Deviation, false, true, true)
        },
        Setting {
            shared_frames: false,
            ..setting("hier-both-shuffle", Deviation, false, true, true)
        },
    ]
}

impl Setting {
    /// The run's configuration and training scenario, derived from the base recipe.
    pub fn derive(
        &self,
        base: &TrainConfig,
        scenario: &Scenario,
        seed: u64,
    ) -> (TrainConfig, Scenario) {
        let mut cfg = base.clone();
        let mut sc = scenario.clone();
        cfg.ppo.seed = seed;
        cfg.ppo.aux_seg = self.seg;
        cfg.ppo.aux_dep = self.dep;
        if let Some(d) = self.dep_channels {
            cfg.ppo.dep_channels = d;
        }
        if !self.shared_frames {
            cfg.ppo.chunk_len = 1;
        }
        if self.motor {
            sc.action = ActionMode::Motor;
        }
        cfg.network.action_dim = sc.action.dim();
        (cfg, sc)
    }

    /// The evaluation scenario in this setting's action mode.
    pub fn eval_scenario(&self, scenario: &Scenario) -> Scenario {
        let mut sc = scenario.clone();
        if self.motor {
            sc.action = ActionMode::Motor;
        }
        sc
    }
}

/// What `ablate` runs and where.
#[derive(Debug, Clone)]
pub struct AblateOptions {
    /// The base recipe.
    pub base: TrainConfig,
    /// The evaluation scenario (the unseen 25 m path).
    pub eval_scenario: Scenario,
    /// Training seeds; every setting runs each.
    pub seeds: Vec<u64>,
    /// Iterations per run (the budget: iterations x actors x steps env steps).
    pub iterations: usize,
    /// Validation episodes per checkpoint.
    pub episodes: usize,
    /// Where runs keep their checkpoints.
    pub runs_dir: PathBuf,
    /// Where the small logs go (committed).
    pub logs_dir: PathBuf,
    /// The settings to run (a subset of [`settings`]).
    pub settings: Vec<Setting>,
}

/// The log folder of one run.
pub fn log_dir(logs: &Path, setting: &str, seed: u64) -> PathBuf {
    logs.join(setting).join(format!("s{seed}"))
}

fn io_err(path: &Path, e: impl std::fmt::Display) -> Error {
    Error::Output {
        path: path.display().to_string(),
        message: e.to_string(),
    }
}

/// Whether a run's log already holds the evaluation of its last checkpoint.
pub fn run_done(logs: &Path, setting: &str, seed: u64, iterations: usize) -> Result<bool> {
    let rows = read_csv(&log_dir(logs, setting, seed).join("eval.csv"))?;
    Ok(rows.iter().any(|r| r.iteration == iterations))
}

/// Trains (or resumes, or only scores) one run and writes its logs; `say` receives one
/// line per scored checkpoint.
pub fn run_one(
    opts: &AblateOptions,
    setting: &Setting,
    seed: u64,
    train_scenario: &Scenario,
    say: &mut dyn FnMut(String),
) -> Result<()> {
    let (cfg, sc) = setting.derive(&opts.base, train_scenario, seed);
    let run = opts.runs_dir.join(setting.name).join(format!("s{seed}"));
    let logs = log_dir(&opts.logs_dir, setting.name, seed);
    std::fs::create_dir_all(&logs).map_err(|e| io_err(&logs, e))?;
    let last = ppo_aux::run::checkpoint_path(&run, opts.iterations);
    if !last.exists() {
        let resume = ppo_aux::run::latest_checkpoint(&run);
        let net = FastNet::new(cfg.network, cfg.ppo.seed)?;
        train_until(
            net,
            &cfg,
            &sc,
            &run,
            resume.as_deref(),
            opts.iterations,
            false,
        )?;
    }
    // A run folder trained with another recipe (or reused from another command) must hold
    // this setting's configuration exactly.
    let side = rl_policy::checkpoint::read_sidecar(&last)?;
    let state: ppo_aux::TrainerState =
        serde_json::from_value(side.extra["trainer"].clone()).map_err(|e| io_err(&last, e))?;
    if state.config != cfg.ppo {
        return Err(Error::Config(format!(
            "{} was trained with another configuration than setting {} seed {seed}",
            last.display(),
            setting.name
        )));
    }
    let eval_sc = setting.eval_scenario(&opts.eval_scenario);
    let csv = logs.join("eval.csv");
    let mut rows = read_csv(&csv)?;
    let every = cfg.ppo.checkpoint_every.max(1);
    for it in (every..=opts.iterations).step_by(every) {
        if rows.iter().any(|r| r.iteration == it) {
            continue;
        }
        let p = ppo_aux::run::checkpoint_path(&run, it);
        let (row, _) = score_checkpoint(&p, &eval_sc, Split::Validation, opts.episodes)?;
        say(format!(
            "{} s{seed} iteration={it} {}",
            setting.name,
            row.summary.line()
        ));
        append_csv(&csv, &row)?;
        rows.push(row);
    }
    copy_metrics(
        &run.join("metrics.jsonl"),
        &logs.join("metrics.jsonl"),
        opts.iterations,
    )
}

/// Copies a run's metrics log up to `iterations`, the last record of each iteration kept
/// (a resumed run repeats the iterations after its last checkpoint).
fn copy_metrics(from: &Path, to: &Path, iterations: usize) -> Result<()> {
    let all = ppo_aux::metrics::read_jsonl(from)?;
    let mut by_it: Vec<IterationMetrics> = Vec::new();
    for m in all.into_iter().filter(|m| m.iteration <= iterations) {
        by_it.retain(|x| x.iteration != m.iteration);
        by_it.push(m);
    }
    by_it.sort_by_key(|m| m.iteration);
    let mut text = String::new();
    for m in &by_it {
        text.push_str(&serde_json::to_string(m).map_err(|e| io_err(to, e))?);
        text.push('\n');
    }
    Ok(rl_policy::checkpoint::write_atomic(to, text.as_bytes())?)
}

/// One setting's curve point: a checkpoint iteration scored for every seed.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CurvePoint {
    /// Iteration.
    pub iteration: usize,
    /// Mean environment steps over seeds.
    pub env_steps: f64,
    /// Mean wall-clock minutes of training over seeds.
    pub wall_min: f64,
    /// Mean steps tracked: mean over seeds, min, max.
    pub steps: (f64, f64, f64),
    /// Completion rate: mean over seeds, min, max.
    pub completion: (f64, f64, f64),
}

/// A setting's logs, read back.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SettingResult {
    /// The setting's name.
    pub name: String,
    /// Its panel.
    pub group: Group,
    /// Seeds whose runs reached the budget (their logs hold its last checkpoint).
    pub seeds: Vec<u64>,
    /// Seeds whose logs stop before the budget (a run still training or cut off), with
    /// the last iteration they reached; left out of every curve and table row.
    pub unfinished: Vec<(u64, usize)>,
    /// Evaluation at the checkpoints every seed reached.
    pub curve: Vec<CurvePoint>,
    /// Training episode length per iteration (mean over seeds, min, max) with env steps.
    pub training: Vec<(f64, (f64, f64, f64))>,
    /// Each finished seed's run read against [`MASTERY_COMPLETION`], in seed order.
    pub readings: Vec<SeedReading>,
}

/// The validation completion rate at which a checkpoint counts as mastered (the training
/// chapter's time-to-mastery definition).
pub const MASTERY_COMPLETION: f64 = 0.8;

/// One seed's evaluations read as the paper's Fig. 5 claims are: when it first masters the
/// task and how often it falls back below mastery afterwards.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SeedReading {
    /// The seed.
    pub seed: u64,
    /// The first checkpoint at or above [`MASTERY_COMPLETION`], if any.
    pub first_mastery: Option<usize>,
    /// Checkpoints after the first mastery that score below [`MASTERY_COMPLETION`].
    pub drops: usize,
    /// Completion rate at the budget's last checkpoint.
    pub final_completion: f64,
}

impl SeedReading {
    /// Reads one run's evaluations, those at or before `iterations`.
    fn of(seed: u64, rows: &[EvalRow], iterations: usize) -> Self {
        let mut rows: Vec<&EvalRow> = rows.iter().filter(|r| r.iteration <= iterations).collect();
        rows.sort_by_key(|r| r.iteration);
        let mastered = |r: &EvalRow| r.summary.completion >= MASTERY_COMPLETION;
        let first = rows.iter().position(|r| mastered(r));
        let drops = first.map_or(0, |i| rows[i + 1..].iter().filter(|r| !mastered(r)).count());
        SeedReading {
            seed,
            first_mastery: first.map(|i| rows[i].iteration),
            drops,
            final_completion: rows.last().map_or(0.0, |r| r.summary.completion),
        }
    }
}

impl SettingResult {
    /// The last common checkpoint.
    pub fn last(&self) -> Option<&CurvePoint> {
        self.curve.last()
    }

    /// The checkpoint with the highest seed-mean steps tracked.
    pub fn best(&self) -> Option<&CurvePoint> {
        self.curve
            .iter()
            .max_by(|a, b| a.steps.0.total_cmp(&b.steps.0))
    }
}

fn mean_min_max(v: &[f64]) -> (f64, f64, f64) {
    let mean = v.iter().sum::<f64>() / v.len().max(1) as f64;
    let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    (mean, lo, hi)
}

/// Reads every setting's logs under `logs`: the runs whose evaluation reached
/// `iterations` (the budget) are aggregated, shorter ones are listed as unfinished, and
/// settings with no logs are left out.
pub fn read_results(
    logs: &Path,
    settings: &[Setting],
    iterations: usize,
) -> Result<Vec<SettingResult>> {
    let mut out = Vec::new();
    for s in settings {
        let dir = logs.join(s.name);
        let Ok(entries) = std::fs::read_dir(&dir) else {
            continue;
        };
        let mut seeds: Vec<u64> = entries
            .filter_map(|e| e.ok())
            .filter_map(|e| {
                let n = e.file_name().to_string_lossy().into_owned();
                n.strip_prefix('s')?.parse().ok()
            })
            .collect();
        seeds.sort_unstable();
        let mut evals: Vec<Vec<EvalRow>> = Vec::new();
        let mut metrics: Vec<Vec<IterationMetrics>> = Vec::new();
        let mut kept = Vec::new();
        let mut unfinished = Vec::new();
        let mut readings = Vec::new();
        for &seed in &seeds {
            let d = log_dir(logs, s.name, seed);
            let csv_path = d.join("eval.csv");
            if !csv_path.exists() {
                // A run still training: its first checkpoint has not been scored yet.
                unfinished.push((seed, 0));
                continue;
            }
            let rows = read_csv(&csv_path)?;
            if !rows.iter().any(|r| r.iteration == iterations) {
                let reached = rows.iter().map(|r| r.iteration).max().unwrap_or(0);
                unfinished.push((seed, reached));
                continue;
            }
            kept.push(seed);
            readings.push(SeedReading::of(seed, &rows, iterations));
            evals.push(rows);
            metrics
                .push(ppo_aux::metrics::read_jsonl(&d.join("metrics.jsonl")).unwrap_or_default());
        }
        if kept.is_empty() && unfinished.is_empty() {
            continue;
        }
        let mut its: Vec<usize> = evals
            .first()
            .map(|e| e.iter().map(|r| r.iteration).collect())
            .unwrap_or_default();
        its.sort_unstable();
        its.dedup();
        its.retain(|&it| it <= iterations);
        its.retain(|it| evals.iter().all(|e| e.iter().any(|r| r.iteration == *it)));
        let curve = its
            .iter()
            .map(|&it| {
                let rows: Vec<&EvalRow> = evals
                    .iter()
                    .filter_map(|e| e.iter().find(|r| r.iteration == it))
                    .collect();
                let f = |g: fn(&EvalRow) -> f64| rows.iter().map(|r| g(r)).collect::<Vec<_>>();
                CurvePoint {
                    iteration: it,
                    env_steps: mean_min_max(&f(|r| r.global_step as f64)).0,
                    wall_min: mean_min_max(&f(|r| r.wall_s / 60.0)).0,
                    steps: mean_min_max(&f(|r| r.summary.mean_steps)),
                    completion: mean_min_max(&f(|r| r.summary.completion)),
                }
            })
            .collect();
        let n_it = metrics.iter().map(|m| m.len()).min().unwrap_or(0);
        let training = (0..n_it)
            .filter_map(|i| {
                let lens: Vec<f64> = metrics
                    .iter()
                    .filter_map(|m| m[i].episodic_length)
                    .collect();
                (lens.len() == metrics.len()).then(|| {
                    let x = metrics.iter().map(|m| m[i].global_step as f64).sum::<f64>()
                        / metrics.len() as f64;
                    (x, mean_min_max(&lens))
                })
            })
            .collect();
        out.push(SettingResult {
            name: s.name.to_string(),
            group: s.group,
            seeds: kept,
            unfinished,
            curve,
            training,
            readings,
        });
    }
    Ok(out)
}

fn fmt3(t: (f64, f64, f64), pct: bool) -> String {
    if pct {
        format!(
            "{:.0}% [{:.0}, {:.0}]",
            t.0 * 100.0,
            t.1 * 100.0,
            t.2 * 100.0
        )
    } else {
        format!("{:.0} [{:.0}, {:.0}]", t.0, t.1, t.2)
    }
}

/// The table of final and best evaluations (mean over seeds [min, max]) as Markdown.
pub fn markdown(results: &[SettingResult]) -> String {
    let mut s = String::from(
        "| setting | group | seeds | iteration | env steps | final steps tracked | final completion | best steps tracked (iteration) | best completion |\n|---|---|---|---|---|---|---|---|---|\n",
    );
    for r in results {
        let (Some(l), Some(b)) = (r.last(), r.best()) else {
            continue;
        };
        s.push_str(&format!(
            "| {} | {:?} | {} | {} | {:.0} | {} | {} | {} ({}) | {} |\n",
            r.name,
            r.group,
            r.seeds.len(),
            l.iteration,
            l.env_steps,
            fmt3(l.steps, false),
            fmt3(l.completion, true),
            fmt3(b.steps, false),
            b.iteration,
            fmt3(b.completion, true),
        ));
    }
    if results.iter().any(|r| !r.readings.is_empty()) {
        s.push_str(&format!(
            "\nPer seed (mastery: a checkpoint at >= {:.0}% completion; a drop: a later checkpoint below it):\n\n| setting | seed | first mastery (iteration) | drops after it | final completion |\n|---|---|---|---|---|\n",
            MASTERY_COMPLETION * 100.0
        ));
        for r in results {
            for x in &r.readings {
                let first = x
                    .first_mastery
                    .map_or("none".to_string(), |i| i.to_string());
                s.push_str(&format!(
                    "| {} | {} | {} | {} | {:.0}% |\n",
                    r.name,
                    x.seed,
                    first,
                    x.drops,
                    x.final_completion * 100.0
                ));
            }
        }
    }
    let pending: Vec<String> = results
        .iter()
        .flat_map(|r| {
            r.unfinished
                .iter()
                .map(move |(seed, it)| format!("{} s{seed} (iteration {it})", r.name))
        })
        .collect();
    if !pending.is_empty() {
        s.push_str(&format!(
            "\nUnfinished runs, left out: {}.\n",
            pending.join(", ")
        ));
    }
    s
}

/// Every curve point of every setting as CSV.
pub fn csv(results: &[SettingResult]) -> String {
    let mut s = String::from(
        "setting,group,seeds,iteration,env_steps,wall_min,steps_mean,steps_min,steps_max,completion_mean,completion_min,completion_max\n",
    );
    for r in results {
        for p in &r.curve {
            s.push_str(&format!(
                "{},{:?},{},{},{:.0},{:.2},{:.2},{:.2},{:.2},{:.4},{:.4},{:.4}\n",
                r.name,
                r.group,
                r.seeds.len(),
                p.iteration,
                p.env_steps,
                p.wall_min,
                p.steps.0,
                p.steps.1,
                p.steps.2,
                p.completion.0,
                p.completion.1,
                p.completion.2
            ));
        }
    }
    s
}

/// The setting with the highest final seed-mean steps tracked (completion breaks ties).
pub fn best_setting(results: &[SettingResult]) -> Option<&SettingResult> {
    results
        .iter()
        .filter(|r| r.last().is_some())
        .max_by(|a, b| {
            let (x, y) = (a.last().expect("filtered"), b.last().expect("filtered"));
            x.steps
                .0
                .total_cmp(&y.steps.0)
                .then(x.completion.0.total_cmp(&y.completion.0))
        })
}

/// Writes `ablate.md`, `ablate.csv` and `ablate.png` into `logs` from its logs and returns
/// the results.
pub fn write_report(
    logs: &Path,
    settings: &[Setting],
    iterations: usize,
) -> Result<Vec<SettingResult>> {
    let results = read_results(logs, settings, iterations)?;
    std::fs::create_dir_all(logs).map_err(|x| io_err(logs, x))?;
    let md = logs.join("ablate.md");
    std::fs::write(&md, markdown(&results)).map_err(|x| io_err(&md, x))?;
    let c = logs.join("ablate.csv");
    std::fs::write(&c, csv(&results)).map_err(|x| io_err(&c, x))?;
    plot(&results, &logs.join("ablate.png"))?;
    Ok(results)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn settings_change_only_what_they_name() {
        let base = TrainConfig {
            scenario: "x.toml".into(),
            extra_scenarios: Vec::new(),
            frame_stack: Default::default(),
            num_envs: 8,
            threads: 2,
            ppo: ppo_aux::PpoConfig {
                chunk_len: 32,
                dep_channels: DepChannels::First,
                ..ppo_aux::PpoConfig::default()
            },
            network: rl_policy::TrackerNetConfig::default(),
            engine: Default::default(),
            base_dir: None,
        };
        let sc = Scenario::default();
        let all = settings();
        assert_eq!(all.len(), 10);
        let (c, s) = all[0].derive(&base, &sc, 7);
        assert_eq!(c.ppo.seed, 7);
        assert_eq!(
            c,
            TrainConfig {
                ppo: ppo_aux::PpoConfig {
                    seed: 7,
                    ..base.ppo.clone()
                },
                ..base.clone()
            }
        );
        assert_eq!(s, sc);
        let (c, s) = all
            .iter()
            .find(|x| x.name == "e2e-none")
            .expect("e2e-none")
            .derive(&base, &sc, 1);
        assert!(!c.ppo.aux_seg && !c.ppo.aux_dep);
        assert_eq!((c.network.action_dim, s.action), (4, ActionMode::Motor));
        let (c, _) = all
            .iter()
            .find(|x| x.name == "hier-both-dep-all")
            .expect("dep-all")
            .derive(&base, &sc, 1);
        assert_eq!(c.ppo.dep_channels, DepChannels::All);
        let (c, _) = all
            .iter()
            .find(|x| x.name == "hier-both-shuffle")
            .expect("shuffle")
            .derive(&base, &sc, 1);
        assert_eq!(c.ppo.chunk_len, 1);
        let names: std::collections::HashSet<_> = all.iter().map(|s| s.name).collect();
        assert_eq!(names.len(), all.len());
    }

    fn write_eval(logs: &Path, setting: &str, seed: u64, steps: &[(usize, f64)]) {
        let rows: Vec<(usize, f64, f64)> = steps.iter().map(|&(i, m)| (i, m, 0.0)).collect();
        write_eval_completion(logs, setting, seed, &rows);
    }

    fn write_eval_completion(logs: &Path, setting: &str, seed: u64, rows: &[(usize, f64, f64)]) {
        let d = log_dir(logs, setting, seed);
        std::fs::create_dir_all(&d).expect("log dir");
        let mut text = format!("{}\n", crate::eval::CSV_HEADER);
        for &(it, mean, done) in rows {
            text.push_str(&format!(
                "c{it}.safetensors,{it},{},{}.0,eval-25m,validation,11000,20,{done:.4},0.0000,0.1611,{mean:.2},1.00,1.0,0,20,0,0,0\n",
                it * 4096,
                it * 60
            ));
        }
        std::fs::write(d.join("eval.csv"), text).expect("eval.csv");
    }

    #[test]
    fn unfinished_runs_are_listed_and_left_out_of_the_table() {
        let logs = std::env::temp_dir().join(format!("ablate-unfinished-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&logs);
        write_eval(&logs, "hier-both", 1, &[(5, 100.0), (10, 200.0)]);
        write_eval(&logs, "hier-both", 2, &[(5, 900.0)]);
        write_eval(&logs, "hier-seg", 1, &[(5, 50.0), (10, 150.0)]);
        write_eval(&logs, "hier-seg", 2, &[(5, 60.0), (10, 170.0)]);
        write_eval(&logs, "hier-dep", 1, &[(5, 5000.0)]);
        std::fs::create_dir_all(log_dir(&logs, "hier-none", 3)).expect("empty run dir");
        let r = read_results(&logs, &settings(), 10).expect("read");
        let both = r.iter().find(|x| x.name == "hier-both").expect("hier-both");
        assert_eq!(both.seeds, vec![1]);
        assert_eq!(both.unfinished, vec![(2, 5)]);
        assert_eq!(both.curve.len(), 2);
        assert_eq!(both.last().expect("last").steps, (200.0, 200.0, 200.0));
        let seg = r.iter().find(|x| x.name == "hier-seg").expect("hier-seg");
        assert_eq!(seg.last().expect("last").steps, (160.0, 150.0, 170.0));
        let dep = r.iter().find(|x| x.name == "hier-dep").expect("hier-dep");
        assert!(dep.seeds.is_empty() && dep.curve.is_empty());
        assert_eq!(best_setting(&r).expect("best").name, "hier-both");
        let md = markdown(&r);
        assert!(!md.contains("| hier-dep |"), "{md}");
        assert!(
            md.contains(
                "Unfinished runs, left out: hier-both s2 (iteration 5), hier-dep s1 (iteration 5), hier-none s3 (iteration 0)."
            ),
            "{md}"
        );
        let _ = std::fs::remove_dir_all(&logs);
    }

    #[test]
    fn mastery_and_drops_are_read_per_seed() {
        let logs = std::env::temp_dir().join(format!("ablate-mastery-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&logs);
        let c = |it, done| (it, 100.0, done);
        // Masters at 10 (exactly 80%), drops at 15 and 25, ends mastered; the checkpoint
        // past the budget is not read.
        write_eval_completion(
            &logs,
            "hier-both",
            1,
            &[
                c(5, 0.5),
                c(10, 0.8),
                c(15, 0.1),
                c(20, 1.0),
                c(25, 0.75),
                c(30, 0.0),
            ],
        );
        write_eval_completion(&logs, "hier-both", 3, &[c(5, 0.0), c(25, 0.2), c(10, 0.0)]);
        let r = read_results(&logs, &settings(), 25).expect("read");
        let both = r.iter().find(|x| x.name == "hier-both").expect("hier-both");
        assert_eq!(
            both.readings,
            vec![
                SeedReading {
                    seed: 1,
                    first_mastery: Some(10),
                    drops: 2,
                    final_completion: 0.75
                },
                SeedReading {
                    seed: 3,
                    first_mastery: None,
                    drops: 0,
                    final_completion: 0.2
                },
            ]
        );
        let md = markdown(&r);
        assert!(md.contains("| hier-both | 1 | 10 | 2 | 75% |"), "{md}");
        assert!(md.contains("| hier-both | 3 | none | 0 | 20% |"), "{md}");
        let _ = std::fs::remove_dir_all(&logs);
    }

    #[test]
    fn aggregation_takes_mean_min_max_over_seeds() {
        assert_eq!(mean_min_max(&[1.0, 3.0, 2.0]), (2.0, 1.0, 3.0));
    }
}
