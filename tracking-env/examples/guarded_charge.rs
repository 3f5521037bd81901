//! The depth guard at work: a controller that only charges (full speed ahead) at a person
//! who stands 3 m away, flown bare and behind the [`DepthGuard`]; prints the closest the
//! vehicle came and whether it collided.
//!
//! ```sh
//! cargo run --release -p tracking-env --example guarded_charge
//! ```

use tracking_env::target_walker::SpeedProfile;
use tracking_env::{ControlInput, DepthGuard, Guarded, HighLevel, Result, Scenario, TrackingEnv};

/// Full speed ahead, never turning.
struct Charge;

impl HighLevel for Charge {
    fn reset(&mut self, _input: &ControlInput<'_>) {}
    fn act(&mut self, _input: &ControlInput<'_>) -> Result<Vec<f32>> {
        Ok(vec![1.0, 0.0])
    }
}

/// The closest horizontal distance to the person, m, and whether the vehicle collided.
fn fly(ctrl: &mut dyn HighLevel, sc: &Scenario) -> Result<(f64, bool)> {
    let mut env = TrackingEnv::new(sc.clone())?;
    env.reset(3)?;
    ctrl.reset(&env.control_input(ctrl));
    let (mut least, mut hit) = (f64::INFINITY, false);
    loop {
        let a = ctrl.act(&env.control_input(ctrl))?;
        let step = env.step(&a)?;
        least = least.min(step.info.rho);
        hit |= step.info.collision;
        if step.terminated || step.truncated {
            return Ok((least, hit));
        }
    }
}

fn main() -> Result<()> {
    // The suite's single-person split (2.5 m/s), the person standing, nothing ending early.
    let mut sc = Scenario::load("suite-single", None)?;
    sc.walker.speed = SpeedProfile::Constant { speed: 0.0 };
    sc.randomisation.speed = false;
    sc.end_on_collision = false;
    sc.lost_patience_steps = Some(1000);
    sc.distance_band = [0.1, 10.0];
    sc.step_limit = 150;
    let (bare, hit) = fly(&mut Charge, &sc)?;
    println!("bare:    closest {bare:.2} m, collided: {hit}");
    let guard = DepthGuard::default();
    let mut guarded = Guarded::new(Charge, guard, &sc)?;
    let (least, hit) = fly(&mut guarded, &sc)?;
    println!(
        "guarded: closest {least:.2} m, collided: {hit} (hold {} m, gain {} 1/s)",
        guard.hold_distance, guard.gain
    );
    Ok(())
}
