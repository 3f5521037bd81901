//! Splits a controller's episodes by the ground they drew: flies `CONTROLLER` (any name
//! `rollout` takes, `realistic+guard` say) on seeds `FIRST..FIRST + EPISODES` of a
//! scenario with random light and prints SR / TR / CR per ground kind (grass, tiles, the
//! scenario's fixed ground), with 95% Wilson intervals on SR.
//!
//! ```sh
//! cargo run --release -p tracking-bench --example failures_by_ground -- \
//!     realistic+guard suite-occlusion-light 740000 50
//! ```
//!
//! The ground of each seed comes from resetting the environment on it
//! ([`TrackingEnv::episode_light`]), so the episodes flown and the grounds read are the same.

use anyhow::{Context, bail};
use tracking_baselines::registry::ControllerSpec;
use tracking_bench::eval::wilson;
use tracking_env::cam_render::GroundTexture;
use tracking_env::{Scenario, Summary, TrackingEnv};

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [controller, scenario, first, episodes] = args.as_slice() else {
        bail!("usage: failures_by_ground CONTROLLER SCENARIO FIRST_SEED EPISODES");
    };
    let spec: ControllerSpec = controller.parse()?;
    let scenario = Scenario::load(scenario, None)?;
    if scenario.lighting.is_none() {
        bail!(
            "`{}` has no [lighting]: every episode has the same ground",
            scenario.name
        );
    }
    let first: u64 = first.parse().context("FIRST_SEED must be a number")?;
    let n: u64 = episodes.parse().context("EPISODES must be a number")?;
    let seeds: Vec<u64> = (first..first + n).collect();
    let mut env = TrackingEnv::new(scenario.clone())?;
    let mut kinds = Vec::with_capacity(seeds.len());
    for &s in &seeds {
        env.reset(s)?;
        kinds.push(match env.episode_light().and_then(|l| l.ground) {
            Some(GroundTexture::Tiles { .. }) => "tiles",
            Some(GroundTexture::Grass { .. }) => "grass",
            None => "fixed",
        });
    }
    let eps = spec.episodes(&scenario, &seeds, &mut |_| {})?;
    println!(
        "{} on {}, seeds {first}..{}: SR % [95% interval] / TR / CR %",
        spec.name(),
        scenario.name,
        first + n
    );
    println!("ground | episodes | SR | TR | CR");
    for kind in ["grass", "tiles", "fixed", "all"] {
        let part: Vec<_> = eps
            .iter()
            .zip(&kinds)
            .filter(|(_, k)| kind == "all" || **k == kind)
            .map(|(e, _)| e.clone())
            .collect();
        if part.is_empty() {
            continue;
        }
        let s = Summary::of(&part);
        let (lo, hi) = wilson((s.sr * part.len() as f64).round(), part.len() as f64);
        println!(
            "{kind} | {} | {:.0} [{:.0}, {:.0}] | {:.2} | {:.0}",
            part.len(),
            100.0 * s.sr,
            100.0 * lo,
            100.0 * hi,
            s.tr,
            100.0 * s.cr
        );
    }
    Ok(())
}
