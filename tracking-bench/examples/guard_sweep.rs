//! Chooses the depth guard's settings on validation seeds: flies a model behind a grid of
//! [`DepthGuard`]s (and without one) on scenarios' validation seeds and prints SR, TR and
//! CR per setting and scenario, with the mean over the scenarios.
//!
//! ```sh
//! cargo run --release -p tracking-bench --example guard_sweep -- 30 models/realistic.safetensors \
//!     1.0,1.2,1.4,1.6 4,6,8 realistic-walk realistic-hairpin realistic-crowd realistic-lookalike realistic-clutter \
//!     realistic-paper realistic-stops
//! ```
//!
//! The grid is every `hold_distance` (m) of the first list by every `gain` (1/s) of the
//! second, the other fields at their defaults.

use std::path::Path;

use anyhow::{Context, bail};
use tracking_baselines::learned::LearnedController;
use tracking_bench::eval::Split;
use tracking_env::{DepthGuard, Scenario, Summary};

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [episodes, model, holds, gains, scenarios @ ..] = args.as_slice() else {
        bail!("usage: guard_sweep EPISODES MODEL.safetensors HOLDS GAINS SCENARIO...");
    };
    let list = |s: &str| -> anyhow::Result<Vec<f64>> {
        s.split(',')
            .map(|x| x.parse().with_context(|| format!("`{x}` is not a number")))
            .collect()
    };
    let (holds, gains) = (list(holds)?, list(gains)?);
    if scenarios.is_empty() {
        bail!("name at least one scenario");
    }
    let n: u64 = episodes.parse().context("EPISODES must be a number")?;
    let ctrl = LearnedController::load(Path::new(model))?;
    let scenarios: Vec<Scenario> = scenarios
        .iter()
        .map(|s| Scenario::load(s, None))
        .collect::<Result<_, _>>()?;
    let mut grid = vec![None];
    // Each setting is checked here, before any episode runs.
    for &hold_distance in &holds {
        for &gain in &gains {
            let g = DepthGuard {
                hold_distance,
                gain,
                ..DepthGuard::default()
            };
            g.validate()?;
            grid.push(Some(g));
        }
    }
    print!("{:<18}", "guard");
    for sc in &scenarios {
        print!(" | {:^20}", sc.name);
    }
    println!(" | {:^20}", "mean");
    for g in &grid {
        let label = g.map_or("none".to_string(), |g| {
            format!("hold {:.1} gain {:.0}", g.hold_distance, g.gain)
        });
        print!("{label:<18}");
        let mut sum = [0.0; 3];
        for sc in &scenarios {
            let base = sc.seed + Split::Validation.offset();
            let seeds: Vec<u64> = (0..n).map(|k| base + k).collect();
            let eps = ctrl.evaluate_guarded(sc, &seeds, g.as_ref())?;
            let s = Summary::of(&eps);
            let cells = [100.0 * s.sr, s.tr, 100.0 * s.cr];
            for (a, c) in sum.iter_mut().zip(cells) {
                *a += c;
            }
            print!(" | {:5.1} {:.3} {:5.1}", cells[0], cells[1], cells[2]);
        }
        let k = scenarios.len() as f64;
        println!(" | {:5.1} {:.3} {:5.1}", sum[0] / k, sum[1] / k, sum[2] / k);
    }
    Ok(())
}
