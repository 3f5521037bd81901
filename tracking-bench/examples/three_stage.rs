//! A three-stage baseline (KCF or MIL + high-level PID) on the evaluation path, from the
//! library: how long each episode tracks the person and at which step the passive tracker
//! declares the target lost.
//!
//! `cargo run --release -p tracking-bench --example three_stage -- [kcf|mil] [SCENARIO] [EPISODES]`

use tracking_bench::baselines::{Kcf, Mil, ThreeStageController, ThreeStageGains, Tracker};
use tracking_bench::rollout::run_episode;
use tracking_bench::{Scenario, TrackingEnv};

fn episodes<T: Tracker>(make: impl Fn() -> T, sc: &Scenario, n: u64) -> anyhow::Result<()> {
    let mut env = TrackingEnv::new(sc.clone())?;
    for ep in 0..n {
        let mut ctrl = ThreeStageController::new(make(), sc, ThreeStageGains::default());
        // The evaluation seeds of `tracking-bench rollout` (1000 + episode).
        let r = run_episode(&mut env, &mut ctrl, ep as usize, 1000 + ep, None)?;
        let lost = ctrl.boxes.iter().position(|b| b.is_none());
        let lost = lost.map_or("never".to_string(), |s| format!("at step {s}"));
        println!(
            "episode {ep}: tracked {} steps; the tracker declared the target lost {lost}",
            r.steps
        );
    }
    Ok(())
}

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().collect();
    let tracker = args.get(1).map_or("kcf", String::as_str);
    let path = args.get(2).map_or(
        concat!(env!("CARGO_MANIFEST_DIR"), "/scenarios/eval-25m.toml"),
        String::as_str,
    );
    let n = args.get(3).and_then(|s| s.parse().ok()).unwrap_or(5);
    let sc = Scenario::from_path(path)?;
    match tracker {
        "kcf" => episodes(Kcf::default, &sc, n),
        "mil" => episodes(Mil::default, &sc, n),
        other => anyhow::bail!("unknown tracker {other:?} (kcf or mil)"),
    }
}
