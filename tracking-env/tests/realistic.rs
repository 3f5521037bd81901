//! The realistic world: other people, patience, collisions, light and camera effects, the
//! step response at the suite's command scales, and bad values in every numeric key.

use proptest::prelude::*;
use tracking_env::scenario::SHIPPED;
use tracking_env::{EndReason, Oracle, Scenario, TrackingEnv, run_episode};

fn shipped(name: &str) -> Scenario {
    Scenario::shipped(name).unwrap().unwrap()
}

/// Every numeric leaf of a TOML table, as a path of keys and indices.
fn numeric_paths(v: &toml::Value, path: &mut Vec<String>, out: &mut Vec<Vec<String>>) {
    match v {
        toml::Value::Float(_) => out.push(path.clone()),
        toml::Value::Table(t) => {
            for (k, x) in t {
                path.push(k.clone());
                numeric_paths(x, path, out);
                path.pop();
            }
        }
        toml::Value::Array(a) => {
            for (i, x) in a.iter().enumerate() {
                path.push(i.to_string());
                numeric_paths(x, path, out);
                path.pop();
            }
        }
        _ => {}
    }
}

fn set(v: &mut toml::Value, path: &[String], to: f64) {
    let mut cur = v;
    for k in path {
        cur = match cur {
            toml::Value::Table(t) => t.get_mut(k).unwrap(),
            toml::Value::Array(a) => &mut a[k.parse::<usize>().unwrap()],
            _ => unreachable!(),
        };
    }
    *cur = toml::Value::Float(to);
}

/// NaN or an infinity in any floating-point key of any shipped scenario (every section
/// written out in full, defaults included) is an error naming the scenario, not a run.
#[test]
fn non_finite_values_in_every_numeric_key_are_errors() {
    let mut checked = 0;
    for (name, _) in SHIPPED {
        let sc = shipped(name);
        let full = toml::Value::try_from(&sc).unwrap();
        let mut paths = Vec::new();
        numeric_paths(&full, &mut Vec::new(), &mut paths);
        assert!(
            paths.len() > 20,
            "{name}: only {} numeric keys",
            paths.len()
        );
        for p in &paths {
            for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
                let mut v = full.clone();
                set(&mut v, p, bad);
                let text = toml::to_string(&v).unwrap();
                let r = Scenario::from_toml_str(&text, name);
                assert!(r.is_err(), "{name}: `{}` = {bad} was accepted", p.join("."));
                checked += 1;
            }
        }
    }
    assert!(checked > 500, "{checked}");
}

/// The oracle follows the person at walking pace to the end of the single-target and
/// hairpin splits (the scales 2.5 m/s and 1 rad/s are enough for the task).
#[test]
fn the_oracle_completes_the_walking_pace_splits() {
    for name in ["suite-single", "suite-hairpin"] {
        let sc = shipped(name);
        let mut env = TrackingEnv::new(sc.clone()).unwrap();
        let mut oracle = Oracle::for_scenario(&sc);
        let n = 12;
        let mut sr = 0;
        for k in 0..n {
            let m = run_episode(&mut env, &mut oracle, k, 555_000 + k as u64, None).unwrap();
            sr += usize::from(m.sr);
            assert!(m.tracking_rate > 0.0 && m.tracking_rate <= 1.0);
        }
        assert!(sr >= n - 1, "{name}: oracle SR {sr}/{n}");
    }
}

/// A crossing person hides part of the target (occlusion is measured), distractors are
/// never in the mask, and the look-alike split's episodes repeat per seed.
#[test]
fn a_crossing_person_occludes_and_never_enters_the_mask() {
    let sc = shipped("suite-lookalike");
    let mut env = TrackingEnv::new(sc.clone()).unwrap();
    let mut alone = sc.clone();
    alone.distractors = None;
    let mut env_alone = TrackingEnv::new(alone).unwrap();
    let mut occluded_episodes = 0;
    for seed in 0..8u64 {
        let (obs, _) = env.reset(seed).unwrap();
        let with = obs.frames[2].mask.clone();
        let (obs, _) = env_alone.reset(seed).unwrap();
        // The same vehicle and target: the distractors can only hide target pixels.
        for (a, b) in with.iter().zip(&obs.frames[2].mask) {
            assert!(a <= b, "seed {seed}: a distractor pixel in the mask");
        }
        let mut oracle = Oracle::for_scenario(&sc);
        let mut hidden = false;
        env.reset(seed).unwrap();
        loop {
            let a = oracle.act(env.info());
            let s = env.step(&a).unwrap();
            let i = s.info;
            assert!(i.target_pixels <= i.unoccluded_pixels || i.unoccluded_pixels == 0);
            hidden |= i.unoccluded_pixels > 0 && i.target_pixels * 10 < i.unoccluded_pixels * 9;
            if s.terminated || s.truncated {
                break;
            }
        }
        occluded_episodes += usize::from(hidden);
    }
    assert!(
        occluded_episodes >= 6,
        "{occluded_episodes} of 8 episodes occluded"
    );
}

/// The same seed gives the same frames with distractors, light and camera effects on.
#[test]
fn realistic_episodes_repeat_per_seed() {
    let sc = shipped("suite-occlusion-light");
    let run = || {
        let mut env = TrackingEnv::new(sc.clone()).unwrap();
        let mut oracle = Oracle::for_scenario(&sc);
        env.reset(42).unwrap();
        let mut frames = Vec::new();
        for _ in 0..60 {
            let a = oracle.act(env.info());
            let s = env.step(&a).unwrap();
            frames.push((s.obs.frames[2].rgb.clone(), s.info));
            if s.terminated || s.truncated {
                break;
            }
        }
        frames
    };
    let a = run();
    assert_eq!(a, run());
    // The effects and light change the image: not the paper's scene.
    let mut plain = sc.clone();
    plain.lighting = None;
    plain.effects = Default::default();
    let mut env = TrackingEnv::new(plain).unwrap();
    let (obs, _) = env.reset(42).unwrap();
    assert_ne!(obs.frames[2].rgb, a[0].0);
}

/// With a patience of N steps, a controller that never moves loses the person and the
/// episode ends `Lost` once it has been lost for N + 1 consecutive steps.
#[test]
fn patience_ends_the_episode_after_n_lost_steps() {
    let sc = shipped("suite-single");
    let n = sc.lost_patience_steps.unwrap();
    let mut env = TrackingEnv::new(sc).unwrap();
    env.reset(3).unwrap();
    let mut last = None;
    let mut max_lost = 0;
    for _ in 0..500 {
        let s = env.step(&[0.0, 0.0]).unwrap();
        max_lost = max_lost.max(s.info.lost_steps);
        if s.terminated || s.truncated {
            last = Some(s.info);
            break;
        }
    }
    let last = last.expect("the episode ended");
    assert_eq!(last.end, Some(EndReason::Lost));
    assert_eq!(last.lost_steps, n + 1);
    assert_eq!(max_lost, n + 1);
    assert!(!last.tracked);
}

/// The suite's scales flown by the cascaded PID: a full forward command reaches 2.5 m/s
/// within 2 s with the tilt at its limit (0.35 rad) and no more, and a full yaw command
/// reaches 1 rad/s within 0.5 s, at the held altitude.
#[test]
fn the_cascaded_pid_flies_the_suite_scales() {
    let mut sc = shipped("suite-single");
    sc.lost_patience_steps = Some(100_000);
    sc.end_on_collision = false;
    sc.collision_radius = 0.0;
    let mut env = TrackingEnv::new(sc.clone()).unwrap();
    env.reset(1).unwrap();
    let (mut t_speed, mut max_tilt) = (None, 0.0f64);
    for k in 1..=60 {
        env.step(&[1.0, 0.0]).unwrap();
        let s = env.quad_state();
        let v = s.velocity.xy().norm();
        let up = s.attitude * quad_dynamics::math::Vec3::z();
        max_tilt = max_tilt.max(up.z.clamp(-1.0, 1.0).acos());
        if t_speed.is_none() && v >= 0.95 * sc.c_fb {
            t_speed = Some(k as f64 * sc.control_period);
        }
        assert!(
            (s.position.z - sc.altitude).abs() < 0.3,
            "altitude {}",
            s.position.z
        );
    }
    let t_speed = t_speed.expect("reaches 95% of 2.5 m/s");
    assert!(t_speed <= 2.0, "{t_speed} s to 2.4 m/s");
    assert!(max_tilt > 0.3 && max_tilt < 0.37, "tilt {max_tilt}");
    let mut env = TrackingEnv::new(sc.clone()).unwrap();
    env.reset(1).unwrap();
    let mut t_yaw = None;
    for k in 1..=20 {
        env.step(&[0.0, 1.0]).unwrap();
        let r = env.quad_state().body_rates.z;
        if t_yaw.is_none() && r >= 0.95 * sc.c_yaw {
            t_yaw = Some(k as f64 * sc.control_period);
        }
    }
    let t_yaw = t_yaw.expect("reaches 95% of 1 rad/s");
    assert!(t_yaw <= 0.5, "{t_yaw} s to 0.95 rad/s");
}

/// Bad distractor, light and effects settings are typed errors naming the key.
#[test]
fn bad_realistic_settings_name_their_key() {
    let base = include_str!("../scenarios/suite-lookalike.toml");
    for (from, to, key) in [
        ("count = 3", "count = -1", "count"),
        ("count = 3", "count = 40", "distractors.count"),
        (
            "crossing_speed = [1.0, 1.5]",
            "crossing_speed = [1.0, nan]",
            "crossing_speed",
        ),
        (
            "crossing_time = [3.0, 12.0]",
            "crossing_time = [600.0, 700.0]",
            "crossing_time",
        ),
        ("min = 0.8", "min = -0.8", "speed"),
        (
            "lost_patience_steps = 50",
            "lost_patience_steps = -5",
            "lost_patience_steps",
        ),
        (
            "collision_radius = 1.0",
            "collision_radius = nan",
            "collision_radius",
        ),
        (
            "start_bearing_max_deg = 15.0",
            "start_bearing_max_deg = 400.0",
            "start_bearing",
        ),
        (
            "start_bearing_max_deg = 15.0",
            "start_bearing_max_deg = 15.0\nstart_distance_jitter = 3.0",
            "start_distance_jitter",
        ),
        (
            "start_bearing_max_deg = 15.0",
            "start_bearing_max_deg = 15.0\nstart_distance_jitter = -0.5",
            "start_distance_jitter",
        ),
    ] {
        assert!(base.contains(from), "{from}");
        let text = base.replace(from, to);
        let e = Scenario::from_toml_str(&text, "test")
            .unwrap_err()
            .to_string();
        assert!(e.contains(key), "{to}: {e}");
    }
    let light = format!("{base}\n[lighting]\nambient = [0.5, 0.1]\n");
    let e = Scenario::from_toml_str(&light, "test")
        .unwrap_err()
        .to_string();
    assert!(e.contains("lighting.ambient"), "{e}");
    let fx = format!("{base}\n[effects]\nnoise_std = -2.0\n");
    let e = Scenario::from_toml_str(&fx, "test")
        .unwrap_err()
        .to_string();
    assert!(e.contains("effects.noise_std"), "{e}");
}

#[test]
fn mixed_environments_each_get_their_own_oracle() {
    use ppo_aux::VecEnv;
    // The paper's scales (0.8 m/s, 0.1 rad/s) beside the suite's (2.5 m/s, 1 rad/s): the
    // same true state asks for the same physical command, so different normalised ones.
    let paper = shipped("train");
    let suite = shipped("suite-single");
    let envs = vec![
        TrackingEnv::new(paper.clone()).unwrap(),
        TrackingEnv::new(suite.clone()).unwrap(),
    ];
    let mut venv = tracking_env::TrackingVecEnv::from_envs(envs, 1).unwrap();
    venv.reset(3).unwrap();
    let mut got = [0.0f32; 4];
    venv.expert_actions(&mut got).unwrap();
    let suite_info = *venv.envs().nth(1).unwrap().info();
    let first_scales = Oracle::for_scenario(&paper).act(&suite_info);
    assert_ne!(
        &got[2..],
        &first_scales,
        "the suite's environment was taught at the first environment's scales"
    );
    for (k, sc) in [paper, suite].into_iter().enumerate() {
        let info = *venv.envs().nth(k).unwrap().info();
        let want = Oracle::for_scenario(&sc).act(&info);
        assert_eq!(&got[2 * k..2 * k + 2], &want, "environment {k}");
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]

    /// The start distance is drawn within `start_distance +- start_distance_jitter`, the
    /// same for the same seed; with no jitter it is `start_distance` exactly.
    #[test]
    fn the_start_distance_stays_within_its_jitter(
        seed in 0u64..1_000_000,
        jitter in 0.0f64..2.5,
    ) {
        let mut sc = shipped("realistic-walk");
        sc.start_distance_jitter = jitter;
        sc.validate().unwrap();
        let mut env = TrackingEnv::new(sc.clone()).unwrap();
        env.reset(seed).unwrap();
        let d = env.target_polar().0;
        prop_assert!((d - sc.start_distance).abs() <= jitter + 1e-9, "{d}");
        env.reset(seed + 1).unwrap();
        env.reset(seed).unwrap();
        prop_assert_eq!(env.target_polar().0, d);
        if jitter == 0.0 {
            prop_assert!((d - sc.start_distance).abs() < 1e-9, "{d}");
        }
    }
}

/// A jitter draws different start distances across seeds (the training family's
/// `realistic-stops` starts 1.5-4.5 m behind the person).
#[test]
fn a_jittered_start_spreads_over_its_range() {
    let sc = shipped("realistic-stops");
    assert!(sc.start_distance_jitter > 0.0);
    let mut env = TrackingEnv::new(sc.clone()).unwrap();
    let d: Vec<f64> = (0..40)
        .map(|s| {
            env.reset(s).unwrap();
            env.target_polar().0
        })
        .collect();
    let (lo, hi) = d
        .iter()
        .fold((f64::MAX, f64::MIN), |(a, b), &x| (a.min(x), b.max(x)));
    let j = sc.start_distance_jitter;
    assert!(lo >= sc.start_distance - j - 1e-9 && hi <= sc.start_distance + j + 1e-9);
    assert!(hi - lo > j, "{lo}..{hi}");
}
