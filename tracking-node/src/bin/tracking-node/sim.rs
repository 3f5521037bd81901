//! `tracking-node sim`: episodes flown through the node in closed loop.

use anyhow::Context;
use tracking_env::{EpisodeMetrics, Scenario, TrackingEnv, run_episode};
use tracking_node::sim::quantile;
use tracking_node::{Encoding, NodeInSim, Presentation};

use crate::output::NodeArgs;

#[derive(clap::Args)]
pub struct Args {
    #[command(flatten)]
    node: NodeArgs,
    /// The scenario flown (a shipped name or a TOML file).
    #[arg(long, default_value = "eval-25m")]
    scenario: String,
    /// Episodes, seeds `scenario.seed + seed_offset + k` (20,000: the test split).
    #[arg(long, default_value_t = 5)]
    episodes: usize,
    /// The seeds' offset from the scenario's seed.
    #[arg(long, default_value_t = 20_000)]
    seed_offset: u64,
    /// Each rendered pixel is sent as an N x N block (the node resizes it back).
    #[arg(long, default_value_t = 1)]
    upscale: u32,
    /// The encoding sent: rgb8, bgr8, rgba8, bgra8.
    #[arg(long, default_value = "rgb8")]
    encoding: String,
    /// Also flies each seed with the controller directly (no node), for comparison.
    #[arg(long)]
    direct: bool,
}

fn line(what: &str, m: &EpisodeMetrics) -> String {
    format!(
        "{what} seed={} steps={} success={} end={:?}",
        m.seed, m.steps, m.success, m.end
    )
}

pub fn run(a: &Args) -> anyhow::Result<()> {
    let sc =
        Scenario::load(&a.scenario, None).with_context(|| format!("scenario {}", a.scenario))?;
    let config = a.node.config()?;
    let encoding: Encoding = a.encoding.parse()?;
    let mut node = NodeInSim::new(
        config.clone(),
        &sc,
        Presentation {
            upscale: a.upscale,
            encoding,
        },
    )?;
    let mut env = TrackingEnv::new(sc.clone())?;
    let mut done = 0;
    for k in 0..a.episodes {
        let seed = sc.seed + a.seed_offset + k as u64;
        let m = run_episode(&mut env, &mut node, k, seed, None)?;
        done += usize::from(m.success);
        println!("{}", line("node", &m));
        if a.direct {
            let spec: tracking_baselines::ControllerSpec = config.controller.parse()?;
            let mut ctrl = spec.build(&sc)?;
            let d = run_episode(&mut env, &mut ctrl, k, seed, None)?;
            println!("{}", line("direct", &d));
        }
    }
    let holds = node.decisions.iter().filter(|d| d.hold.is_some()).count();
    // The segmentation head's target cells per frame (networks only): what the lost-person
    // rule's threshold is set against.
    let mut cells: Vec<u32> = node
        .decisions
        .iter()
        .filter_map(|d| d.target_cells)
        .collect();
    if !cells.is_empty() {
        let min = config.safety.min_target_pixels;
        let (mut run, mut longest) = (0u32, 0u32);
        for &c in &cells {
            run = if c < min { run + 1 } else { 0 };
            longest = longest.max(run);
        }
        cells.sort_unstable();
        let at = |q: f64| cells[((q * cells.len() as f64) as usize).min(cells.len() - 1)];
        println!(
            "target_cells_min={} p1={} median={} longest_run_below_{min}={longest}",
            cells[0],
            at(0.01),
            at(0.5)
        );
    }
    let lat = &node.latencies;
    println!(
        "completed={done}/{} frames={} holds={holds} latency_p50_ms={:.3} latency_p99_ms={:.3} latency_max_ms={:.3}",
        a.episodes,
        lat.len(),
        quantile(lat, 0.5).as_secs_f64() * 1e3,
        quantile(lat, 0.99).as_secs_f64() * 1e3,
        quantile(lat, 1.0).as_secs_f64() * 1e3,
    );
    Ok(())
}
