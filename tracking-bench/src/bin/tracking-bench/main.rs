//! `tracking-bench`: run controllers on the active-tracking task and measure the simulator.
//! One module per subcommand, each with its `Args` and `run`.

mod ablate;
mod average;
mod bench;
mod bench_iteration;
mod compare;
mod curve;
mod distill;
mod eval;
mod make_sequence;
mod rollout;
mod suite;
mod track;
mod train;
mod visualise;

use clap::{Parser, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};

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

#[derive(Subcommand)]
enum Command {
    /// Runs episodes of a controller and writes per-episode metrics.
    Rollout(rollout::Args),
    /// Trains the learned controller with PPO and the auxiliary losses.
    Train(train::Args),
    /// Distils the privileged oracle into the camera network (DAgger: states the student
    /// visits, labelled with the oracle's commands; auxiliary losses on).
    Distill(distill::Args),
    /// Fig. 8: every controller on the same episodes of the unseen path under the four
    /// randomness conditions (colours fixed or new every step, crossed with speed fixed
    /// or new every step); writes `compare.md`, `compare.csv` and `compare.png`.
    Compare(compare::Args),
    /// The realistic suite: every controller (oracle, KCF and MIL with the PID, each
    /// shipped model, hover) on the suite's splits (walking pace, hairpins, distractors,
    /// look-alikes, occlusion and light) and `eval-25m`, on fixed test seeds; writes
    /// `suite.md`, `suite.csv`, `episodes.csv` and `suite.png` and ends with one
    /// `suite=<split> <controller>_sr=... _tr=... _cr=...` line per split.
    Suite(suite::Args),
    /// Fig. 5: trains every ablation setting for the same budget, scores each checkpoint on
    /// validation seeds of the 25 m path, and draws the learning curves and the table.
    /// Finished runs (their logs under `--logs`) are skipped, an interrupted one resumes
    /// from its last checkpoint.
    Ablate(ablate::Args),
    /// Figs. 9-13 from one test episode: commands against the true errors (scatter with a
    /// fitted cubic, time series), three six-step windows of O, sigmoid(Z) and W, and an
    /// animated GIF, under `--out`.
    Visualise(visualise::Args),
    /// A model as the mean of checkpoints (weight averaging), its batch-norm statistics
    /// optionally re-estimated over frames it flies itself on seeds no split uses.
    Average(average::Args),
    /// Redraws a run's learning curve (with the update's diagnostics) from its
    /// `metrics.jsonl`, without training.
    Curve(curve::Args),
    /// Scores checkpoints on a seed split of a scenario (validation seeds to choose a
    /// checkpoint, test seeds to report it): a CSV row per checkpoint with 95% intervals
    /// and an evaluation-curve PNG against wall-clock and env steps.
    Eval(eval::Args),
    /// Runs a passive tracker over a folder of PNG frames and writes the boxes as JSON;
    /// with a `gt.json` in the folder, also scores them.
    Track(track::Args),
    /// Writes a tracking sequence with ground truth (PNG frames and `gt.json`).
    MakeSequence(make_sequence::Args),
    /// Times one PPO iteration of the paper's network on the training task, stage by
    /// stage (environment, inference, update), with the process's peak memory.
    BenchIteration(bench_iteration::Args),
    /// Measures environment steps per second on one and on two threads.
    Bench(bench::Args),
}

pub(crate) fn bar(n: u64, what: &str) -> ProgressBar {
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
        Command::Rollout(a) => rollout::run(a),
        Command::Train(a) => train::run(a),
        Command::Distill(a) => distill::run(a),
        Command::Compare(a) => compare::run(a),
        Command::Ablate(a) => ablate::run(a),
        Command::Visualise(a) => visualise::run(a),
        Command::Average(a) => average::run(a),
        Command::Curve(a) => curve::run(a),
        Command::Eval(a) => eval::run(a),
        Command::Track(a) => track::run(a),
        Command::MakeSequence(a) => make_sequence::run(a),
        Command::BenchIteration(a) => bench_iteration::run(a),
        Command::Bench(a) => bench::run(a),
        Command::Suite(a) => suite::run(a),
    }
}
