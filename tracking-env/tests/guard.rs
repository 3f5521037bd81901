//! The depth guard: its distance against the true one, what it may change in a command,
//! and that it keeps a controller that only charges clear of a person who stands still.

use proptest::prelude::*;
use tracking_env::target_walker::SpeedProfile;
use tracking_env::{
    ActionMode, ControlInput, DepthGuard, Guarded, HighLevel, Hover, Scenario, TrackingEnv,
};

fn shipped(name: &str) -> Scenario {
    Scenario::shipped(name).unwrap().unwrap()
}

/// Full speed ahead, never turning: what a controller that has lost its sense of
/// distance does.
struct Charge;

impl HighLevel for Charge {
    fn reset(&mut self, _input: &ControlInput<'_>) {}
    fn act(&mut self, _input: &ControlInput<'_>) -> tracking_env::Result<Vec<f32>> {
        Ok(vec![1.0, 0.0])
    }
}

/// `suite-single` with the person standing where they start (3 m ahead).
fn standing() -> Scenario {
    let mut sc = shipped("suite-single");
    sc.walker.speed = SpeedProfile::Constant { speed: 0.0 };
    sc.randomisation.speed = false;
    sc.end_on_collision = false;
    sc.lost_patience_steps = Some(1000);
    sc.distance_band = [0.1, 10.0];
    sc.step_limit = 150;
    sc
}

/// The least horizontal distance to the person over an episode of `ctrl`, and whether it
/// collided.
fn closest(ctrl: &mut dyn HighLevel, seed: u64) -> (f64, bool) {
    let mut env = TrackingEnv::new(standing()).unwrap();
    env.reset(seed).unwrap();
    ctrl.reset(&env.control_input(ctrl));
    let (mut least, mut hit) = (f64::INFINITY, false);
    loop {
        let a = ctrl.act(&env.control_input(ctrl)).unwrap();
        let step = env.step(&a).unwrap();
        least = least.min(step.info.rho);
        hit |= step.info.collision;
        if step.terminated || step.truncated {
            return (least, hit);
        }
    }
}

#[test]
fn a_charging_controller_collides_and_the_guard_holds_it_off() {
    for seed in [3, 4] {
        let (bare, hit) = closest(&mut Charge, seed);
        assert!(
            hit && bare < 1.0,
            "seed {seed}: unguarded closest {bare:.2} m"
        );
        let g = DepthGuard::default();
        let mut guarded = Guarded::new(Charge, g, &standing()).unwrap();
        let (least, hit) = closest(&mut guarded, seed);
        assert!(
            !hit,
            "seed {seed}: the guarded vehicle collided ({least:.2} m)"
        );
        // Braking from 2.5 m/s carries it past the hold distance (measured from the
        // person's surface, about 0.25 m nearer than their centre), never into the 1 m
        // clearance; and it comes near rather than stopping far off.
        assert!(
            least > standing().collision_radius + 0.2 && least < g.hold_distance + 0.8,
            "seed {seed}: guarded closest {least:.2} m, hold {}",
            g.hold_distance
        );
    }
}

#[test]
fn the_guard_sees_the_person_and_not_the_ground() {
    let sc = standing();
    let mut env = TrackingEnv::new(sc).unwrap();
    let (_, info) = env.reset(7).unwrap();
    let d = DepthGuard::default().nearest(&env.sensors()).unwrap();
    // The nearest point of the person, not their centre; nothing nearer (the ground).
    assert!(
        d < info.rho && d > info.rho - 0.5,
        "{d} vs rho {}",
        info.rho
    );
    let sensors = env.sensors();
    let mut far = sensors.frame().clone();
    far.depth.fill(sensors.camera.config.far);
    let mut zeros = far.clone();
    // A depth sensor's no-return zeros are not obstacles either.
    zeros.depth.fill(0.0);
    for f in [&far, &zeros] {
        let mut s = sensors;
        s.obs.frames = [sensors.obs.frames[0], sensors.obs.frames[1], f];
        assert_eq!(DepthGuard::default().nearest(&s), None);
    }
}

#[test]
fn bad_settings_and_actions_are_typed_errors() {
    let sc = standing();
    for g in [
        DepthGuard {
            hold_distance: f64::NAN,
            ..DepthGuard::default()
        },
        DepthGuard {
            gain: 0.0,
            ..DepthGuard::default()
        },
        DepthGuard {
            min_height: -1.0,
            ..DepthGuard::default()
        },
        DepthGuard {
            min_points: 0,
            ..DepthGuard::default()
        },
        DepthGuard {
            min_points: DepthGuard::MAX_POINTS + 1,
            ..DepthGuard::default()
        },
    ] {
        assert!(g.validate().is_err(), "{g:?}");
        assert!(Guarded::new(Hover, g, &sc).is_err());
    }
    let mut motor = sc.clone();
    motor.action = ActionMode::Motor;
    assert!(Guarded::new(Hover, DepthGuard::default(), &motor).is_err());
    let mut env = TrackingEnv::new(sc.clone()).unwrap();
    env.reset(1).unwrap();
    let mut four = [0.0f32; 4];
    assert!(
        DepthGuard::default()
            .limit(&env.sensors(), sc.c_fb, &mut four)
            .is_err()
    );
    // A NaN command is left for the environment to reject, not replaced by the cap.
    let mut nan = [f32::NAN, 0.0];
    DepthGuard::default()
        .limit(&env.sensors(), sc.c_fb, &mut nan)
        .unwrap();
    assert!(nan[0].is_nan());
    assert!(env.step(&nan).is_err());
    let toml = "hold_distance = 1.8\nspeed = 2.0\n";
    assert!(toml::from_str::<DepthGuard>(toml).is_err());
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]

    /// On frames of a crowded episode, the guard only ever lowers the forward command, never
    /// touches the yaw rate, and lowers it only when something stands within reach.
    #[test]
    fn the_guard_only_lowers_the_forward_command(
        seed in 0u64..1000,
        steps in 0usize..40,
        fb in -1.0f32..1.0,
        yaw in -1.0f32..1.0,
        hold in 0.5f64..3.0,
        gain in 0.5f64..5.0,
    ) {
        let sc = shipped("suite-distractors");
        let g = DepthGuard { hold_distance: hold, gain, ..DepthGuard::default() };
        let mut env = TrackingEnv::new(sc.clone()).unwrap();
        env.reset(seed).unwrap();
        for _ in 0..steps {
            let s = env.step(&[0.3, 0.0]).unwrap();
            if s.terminated || s.truncated {
                break;
            }
        }
        let mut a = [fb, yaw];
        g.limit(&env.sensors(), sc.c_fb, &mut a).unwrap();
        prop_assert!(a[0] <= fb && a[0] >= -1.0);
        prop_assert_eq!(a[1], yaw);
        if a[0] < fb {
            let d = g.nearest(&env.sensors()).unwrap();
            prop_assert!(g.speed_cap(d) < f64::from(fb) * sc.c_fb + 1e-6);
        }
    }
}
