//! Does a model use the motion between its three frames? Flies a three-frame model on a
//! scenario's validation seeds twice: with its frames as it was trained (ground fill
//! included), and with the newest frame in all three places, so that nothing in its input
//! moves between frames (neither the person nor the ground). Prints the episodes each way
//! ends at the step limit or with the path's end (SR) and how they ended otherwise.
//!
//! ```sh
//! cargo run --release -p tracking-bench --example frozen_stack -- \
//!     realistic-tiles 30 models/realistic-fill.safetensors
//! ```

use std::path::Path;

use anyhow::{Context, bail};
use rl_policy::{Actor, FastNet, Sampling, obs_to_tensor};
use tracking_baselines::learned::{self, CommandScales};
use tracking_bench::eval::Split;
use tracking_env::{EndReason, Scenario, TrackingEnv};

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [scenario, episodes, model] = args.as_slice() else {
        bail!("usage: frozen_stack SCENARIO EPISODES MODEL.safetensors");
    };
    let n: u64 = episodes.parse().context("EPISODES must be a number")?;
    let sc = Scenario::load(scenario, None)?;
    let base = sc.seed + Split::Validation.offset();
    let (net, sidecar) = FastNet::load(Path::new(model))?;
    let stack = learned::frame_stack_of(&sidecar)?;
    if stack.frames() != 3 {
        bail!("this probe reads three-frame models (a ground fill is fine)");
    }
    // The network's actions are fractions of the scales it learned at, flown at the
    // scenario's (as `LearnedController::for_scenario`).
    let (learned_at, flies_at) = (
        CommandScales::from_sidecar(&sidecar)?,
        CommandScales::of(&sc),
    );
    let mut env = TrackingEnv::new(sc)?;
    let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(0);
    let mut scratch = Vec::new();
    println!("{scenario}, {n} validation episodes from seed {base}, {model}:");
    println!("input | SR | out of view | distance | lost | crash | collision");
    for frozen in [false, true] {
        let mut ends = std::collections::BTreeMap::<String, u64>::new();
        for k in 0..n {
            env.reset(base + k)?;
            let end = loop {
                let frame_len = env.frame().rgb.len();
                scratch.resize(3 * frame_len, 0);
                stack.write_rgb(&env.sensors(), &mut scratch);
                if frozen {
                    let (old, newest) = scratch.split_at_mut(2 * frame_len);
                    old[..frame_len].copy_from_slice(newest);
                    old[frame_len..].copy_from_slice(newest);
                }
                let t = obs_to_tensor(&scratch, 1, net.input_shape(), net.device())?;
                let mut a = net.act(&t, Sampling::Deterministic, &mut rng)?.actions;
                if let Some(from) = learned_at {
                    from.convert(&flies_at, &mut a);
                }
                if let Some(end) = env.step(&a)?.info.end {
                    break end;
                }
            };
            let key = match end {
                EndReason::StepLimit | EndReason::TargetFinished => "success".to_string(),
                other => format!("{other:?}"),
            };
            *ends.entry(key).or_default() += 1;
        }
        let get = |k: &str| ends.get(k).copied().unwrap_or(0);
        println!(
            "{} | {} of {n} | {} | {} | {} | {} | {}",
            if frozen {
                "newest frame x3"
            } else {
                "as trained"
            },
            get("success"),
            get("OutOfView"),
            get("Distance"),
            get("Lost"),
            get("Crash"),
            get("Collision"),
        );
    }
    Ok(())
}
