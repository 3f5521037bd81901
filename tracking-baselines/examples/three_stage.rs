//! A three-stage baseline (a passive tracker + high-level PID) on the evaluation path, from
//! the library: how long each episode tracks the person and at which step the passive
//! tracker declares the target lost.
//!
//! `cargo run --release -p tracking-baselines --example three_stage -- [kcf|mil|mil-grey] [SCENARIO] [EPISODES]`

use tracking_baselines::{ControllerSpec, ThreeStageController, ThreeStageGains};
use tracking_env::episode::run_episode;
use tracking_env::{Scenario, TrackingEnv};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let tracker = args.get(1).map_or("kcf", String::as_str);
    let sc = match args.get(2) {
        Some(path) => Scenario::load(path, None)?,
        None => Scenario::shipped("eval-25m").expect("shipped")?,
    };
    let n = args.get(3).and_then(|s| s.parse().ok()).unwrap_or(5);
    let mut env = TrackingEnv::new(sc.clone())?;
    for ep in 0..n {
        let mut ctrl = ThreeStageController::new(
            ControllerSpec::tracker(tracker)?,
            &sc,
            ThreeStageGains::default(),
        );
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
