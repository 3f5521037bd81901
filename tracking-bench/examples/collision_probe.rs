//! Where a controller's collisions come from: flies a controller (a model by name or path,
//! `realistic+guard`, `oracle`: any `ControllerSpec`) on a scenario's validation
//! seeds and sorts every collision by whom it was with and whether the vehicle could see
//! them, printing the last steps before each (the controller's command against the
//! privileged teacher's).
//!
//! ```sh
//! cargo run --release -p tracking-bench --example collision_probe -- \
//!     realistic-clutter 60 realistic+guard
//! ```
//!
//! Categories: `target in view` (the vehicle flew into the person it follows, who is in
//! the frame), `target out of view` (the person it follows, beside or behind it), `other in view`
//! (another person, within the camera's horizontal field of view at the collision: the
//! vehicle could have seen them), `other out of view` (another person approaching from
//! outside it), `prop or crash`.

use anyhow::{Context, bail};
use tracking_baselines::ControllerSpec;
use tracking_bench::eval::Split;
use tracking_env::{HighLevel, Oracle, Scenario, TrackingEnv};

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [scenario, episodes, rest @ ..] = args.as_slice() else {
        bail!("usage: collision_probe SCENARIO EPISODES [CONTROLLER]");
    };
    let n: u64 = episodes.parse().context("EPISODES must be a number")?;
    let spec: ControllerSpec = rest.first().map_or("realistic", String::as_str).parse()?;
    let sc = Scenario::load(scenario, None)?;
    let base = sc.seed + Split::Validation.offset();
    let mut ctrl = spec.build(&sc)?;
    let mut teacher = Oracle::for_scenario(&sc);
    let radius = sc.collision_radius;
    let mut env = TrackingEnv::new(sc)?;
    let half_fov = (f64::from(env.camera_model().hfov_deg()) / 2.0).to_radians();
    let mut counts = [0usize; 5];
    const NAMES: [&str; 5] = [
        "target in view",
        "target out of view",
        "other in view",
        "other out of view",
        "prop or crash",
    ];
    for k in 0..n {
        env.reset(base + k)?;
        ctrl.reset(&env.control_input(&ctrl));
        teacher.reset();
        let mut window: Vec<String> = Vec::new();
        loop {
            let a = ctrl.act(&env.control_input(&ctrl))?;
            let o = teacher.act(env.info());
            let info = env.step(&a)?.info;
            let (rho, phi) = env.target_polar();
            window.push(format!(
                "  step {:3}: command ({:+.2}, {:+.2}) teacher ({:+.2}, {:+.2}) target {rho:.2} m {phi:+.2} rad, {} px; other {}",
                info.step,
                a[0],
                a[1],
                o[0],
                o[1],
                info.target_pixels,
                info.nearest_other
                    .map_or("-".into(), |(d, b)| format!("{d:.2} m {b:+.2} rad")),
            ));
            if info.collision {
                let cat = if info.nearest_person >= radius {
                    4
                } else if (rho - info.nearest_person).abs() < 1e-9 {
                    usize::from(info.target_pixels == 0)
                } else if info.nearest_other.is_some_and(|(_, b)| b.abs() <= half_fov) {
                    2
                } else {
                    3
                };
                counts[cat] += 1;
                println!("episode {k} (seed {}): {}", base + k, NAMES[cat]);
                for line in window.iter().rev().take(6).rev() {
                    println!("{line}");
                }
                break;
            }
            if info.end.is_some() {
                break;
            }
        }
    }
    let total: usize = counts.iter().sum();
    print!("{scenario}: {total} collisions in {n} validation episodes:");
    for (name, c) in NAMES.iter().zip(counts) {
        print!(" {name} {c};");
    }
    println!();
    Ok(())
}
