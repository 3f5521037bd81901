//! How well a model's segmentation map Z finds the person at each distance: flies the model
//! on a scenario's validation seeds and, per 0.5 m bin of the true distance, prints the
//! mean soft intersection-over-union of `sigmoid(Z)` (Eq. 13) in the newest frame with the
//! true target mask (`sum min(s, m) / sum max(s, m)`: no threshold, since the trained maps
//! mark the person at about 0.4 against a background near 0), and the map's mass
//! `sum sigmoid(Z)` against the person's true area. The network
//! sees the person only through Z, so a distance where Z misses the person is one where
//! the policy cannot know how near they are.
//!
//! ```sh
//! cargo run --release -p tracking-bench --example segmentation_by_distance -- \
//!     realistic-stops 30 models/realistic.safetensors
//! ```

use std::path::Path;

use anyhow::{Context, bail};
use rl_policy::{Actor, FastNet, Sampling, obs_to_tensor};
use tracking_baselines::learned::{self, CommandScales};
use tracking_bench::eval::Split;
use tracking_env::{Scenario, TrackingEnv};

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [scenario, episodes, rest @ ..] = args.as_slice() else {
        bail!("usage: segmentation_by_distance SCENARIO EPISODES [MODEL.safetensors]");
    };
    let n: u64 = episodes.parse().context("EPISODES must be a number")?;
    let model = rest
        .first()
        .map_or("models/realistic.safetensors", String::as_str);
    let sc = Scenario::load(scenario, None)?;
    let base = sc.seed + Split::Validation.offset();
    let (net, sidecar) = FastNet::load(Path::new(model))?;
    let stack = learned::frame_stack_of(&sidecar)?;
    // The network's actions are fractions of the scales it learned at, flown at the
    // scenario's (as `LearnedController::for_scenario`).
    let (learned_at, flies_at) = (
        CommandScales::from_sidecar(&sidecar)?,
        CommandScales::of(&sc),
    );
    if stack.frames() != 3 {
        bail!("this probe reads three-frame models (a ground fill is fine)");
    }
    let mut env = TrackingEnv::new(sc)?;
    let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(0);
    let mut scratch = Vec::new();
    // Per bin: samples, sum of IoU, predicted area, true area.
    let mut bins = [(0usize, 0.0f64, 0.0f64, 0.0f64); 10];
    for k in 0..n {
        env.reset(base + k)?;
        loop {
            let obs = env.observation();
            let len = 3 * obs.first.rgb.len();
            scratch.resize(len, 0);
            // The frames as the model reads them (its ground painted, if it was trained so).
            stack.write_rgb(&env.sensors(), &mut scratch);
            let t = obs_to_tensor(&scratch, 1, net.input_shape(), net.device())?;
            let acted = net.act(&t, Sampling::Deterministic, &mut rng)?;
            let z: Vec<f32> = acted
                .output
                .z
                .context("the network gives no map Z")?
                .flatten_all()?
                .to_vec1()?;
            let hw = z.len() / 3;
            let mask = &obs.frames[2].mask;
            let truth = mask.iter().filter(|&&m| m > 0).count();
            let (rho, _) = env.target_polar();
            if truth > 0 {
                let (mut inter, mut union, mut pred) = (0.0f64, 0.0f64, 0.0f64);
                for (zi, &m) in z[2 * hw..].iter().zip(mask.iter()) {
                    let p = 1.0 / (1.0 + f64::from(-*zi).exp());
                    let t = f64::from(u8::from(m > 0));
                    pred += p;
                    inter += p.min(t);
                    union += p.max(t);
                }
                let b = ((rho / 0.5) as usize).min(bins.len() - 1);
                bins[b].0 += 1;
                bins[b].1 += inter / union.max(1.0);
                bins[b].2 += pred;
                bins[b].3 += truth as f64;
            }
            let mut a = acted.actions;
            if let Some(from) = learned_at {
                from.convert(&flies_at, &mut a);
            }
            if env.step(&a)?.info.end.is_some() {
                break;
            }
        }
    }
    println!("{scenario}, {n} validation episodes, {model}:");
    println!("distance m | frames | soft IoU | map mass px | true px");
    for (b, &(c, iou, pred, truth)) in bins.iter().enumerate() {
        if c > 0 {
            let c = c as f64;
            println!(
                "{:.1}-{:.1} | {c} | {:.2} | {:.0} | {:.0}",
                b as f64 * 0.5,
                b as f64 * 0.5 + 0.5,
                iou / c,
                pred / c,
                truth / c
            );
        }
    }
    Ok(())
}
