//! Integration tests across the crates: the environment's conformance, its physics and
//! labels, the vectorised env and the CLI.

use ppo_aux::VecEnv;
use tracking_env::HighLevel;
use tracking_env::episode::run_episode;
use tracking_env::vec_env::episode_seed;
use tracking_env::*;

/// The training scenario with a short step limit for quick tests.
fn scenario(step_limit: u32) -> Scenario {
    Scenario {
        step_limit,
        ..Scenario::default()
    }
}

#[test]
fn seeded_reset_is_deterministic_and_observations_fit_their_space() {
    let mut a = TrackingEnv::new(scenario(50)).unwrap();
    let mut b = TrackingEnv::new(scenario(50)).unwrap();
    let mut obs_a = vec![0u8; 3 * 64 * 64 * 3];
    let mut obs_b = obs_a.clone();
    a.reset(7).unwrap().0.write_rgb(&mut obs_a);
    b.reset(7).unwrap().0.write_rgb(&mut obs_b);
    assert_eq!(obs_a, obs_b);
    assert!(a.observation_space().contains_u8(&obs_a));
    assert!(a.action_space().contains(&[0.5, -1.0]));
    assert!(!a.action_space().contains(&[0.5]));
    // The first observation repeats the first frame three times.
    let n = 64 * 64 * 3;
    assert_eq!(obs_a[..n], obs_a[n..2 * n]);
    assert_eq!(obs_a[..n], obs_a[2 * n..]);
    for k in 0..50 {
        let action = [((k as f32) * 0.37).sin(), ((k as f32) * 0.11).cos()];
        let sa = a.step(&action).unwrap();
        let (ra, ta, ua, ia) = (sa.reward, sa.terminated, sa.truncated, sa.info);
        sa.obs.write_rgb(&mut obs_a);
        assert!(a.observation_space().contains_u8(&obs_a));
        let sb = b.step(&action).unwrap();
        sb.obs.write_rgb(&mut obs_b);
        assert_eq!(obs_a, obs_b, "step {k}");
        assert_eq!(
            (ra.to_bits(), ta, ua),
            (sb.reward.to_bits(), sb.terminated, sb.truncated)
        );
        assert_eq!(ia, sb.info);
        assert!(!(ta && ua), "terminated and truncated at once");
        assert!((0.0..=1.0).contains(&ra));
        if ta || ua {
            break;
        }
    }
    let mut c = TrackingEnv::new(scenario(50)).unwrap();
    c.reset(8).unwrap().0.write_rgb(&mut obs_b);
    a.reset(7).unwrap().0.write_rgb(&mut obs_a);
    assert_ne!(obs_a, obs_b, "different seeds give different episodes");
}

#[test]
fn a_hovering_quadrotor_loses_the_walking_target() {
    let mut env = TrackingEnv::new(scenario(4000)).unwrap();
    env.reset(1).unwrap();
    let mut last = None;
    for _ in 0..4000 {
        let s = env.step(&[0.0, 0.0]).unwrap();
        if s.terminated || s.truncated {
            assert!(s.terminated);
            last = s.info.end;
            break;
        }
    }
    let end = last.expect("the episode ends");
    assert!(
        matches!(end, EndReason::Distance | EndReason::OutOfView),
        "{end:?}"
    );
    // It hovered: the altitude stayed near 2 m.
    assert!((env.quad_state().position.z - 2.0).abs() < 0.05);
}

#[test]
fn the_oracle_tracks_the_target_to_the_end() {
    let sc =
        Scenario::from_path(concat!(env!("CARGO_MANIFEST_DIR"), "/scenarios/train.toml")).unwrap();
    let mut env = TrackingEnv::new(sc.clone()).unwrap();
    let mut oracle = Oracle::for_scenario(&sc);
    for seed in 0..3 {
        let m = run_episode(&mut env, &mut oracle as &mut dyn HighLevel, 0, seed, None).unwrap();
        assert!(m.success, "seed {seed}: {m:?}");
        assert!(
            m.mean_abs_rho_err < 0.3,
            "seed {seed}: {}",
            m.mean_abs_rho_err
        );
    }
}

#[test]
fn labels_match_the_renderers_masks() {
    let sc = scenario(200);
    let mut venv = TrackingVecEnv::new(&sc, 2, 1).unwrap();
    let spec = venv.spec();
    venv.reset(3).unwrap();
    let actions = [0.3, 0.0, 0.3, 0.1];
    for _ in 0..5 {
        venv.step(&actions).unwrap();
    }
    let step = venv.step(&actions).unwrap();
    let masks = step.masks.to_vec();
    let obs = step.obs.to_vec();
    let mid = step.log_motion_in_depth.to_vec();
    for (i, env) in venv.envs().enumerate() {
        let f = env.frame();
        let n = 64 * 64;
        let newest = &masks[i * spec.mask_len() + 2 * n..(i + 1) * spec.mask_len()];
        assert_eq!(newest, &f.mask[..]);
        assert_eq!(
            &obs[i * spec.obs_len() + 2 * n * 3..(i + 1) * spec.obs_len()],
            &f.rgb[..]
        );
        assert!(f.target_pixels > 0);
        // Target pixels are the mask's ones.
        assert_eq!(
            newest.iter().map(|&m| m as u32).sum::<u32>(),
            f.target_pixels
        );
        let m = &mid[i * 144..(i + 1) * 144];
        assert!(m.iter().all(|v| v.is_finite()));
        assert!(
            m.iter().any(|v| *v != 0.0),
            "the target's cells carry motion in depth"
        );
    }
}

#[test]
fn the_vec_env_is_identical_whatever_the_thread_count() {
    let sc = scenario(300);
    let run = |threads: usize| {
        let mut venv = TrackingVecEnv::new(&sc, 5, threads).unwrap();
        let mut log = Vec::new();
        let s = venv.reset(11).unwrap();
        log.push(s.obs.to_vec());
        for k in 0..120 {
            let a: Vec<f32> = (0..10).map(|j| ((k * 7 + j) as f32 * 0.13).sin()).collect();
            let s = venv.step(&a).unwrap();
            log.push(s.obs.to_vec());
            log.push(s.rewards.iter().flat_map(|r| r.to_le_bytes()).collect());
            log.push(
                s.terminated
                    .iter()
                    .chain(s.truncated)
                    .map(|&b| b as u8)
                    .collect(),
            );
            log.push(s.masks.to_vec());
        }
        log
    };
    let one = run(1);
    assert!(one == run(2), "2 threads differ from 1");
    // 3 threads over 5 environments: uneven chunks.
    assert!(one == run(3), "3 threads differ from 1");
}

#[test]
fn autoreset_returns_the_final_observation_and_a_fresh_episode() {
    let sc = scenario(8);
    let mut venv = TrackingVecEnv::new(&sc, 2, 2).unwrap();
    let spec = venv.spec();
    venv.reset(5).unwrap();
    let mut before = Vec::new();
    for k in 0..8 {
        let s = venv.step(&[0.1, 0.0, 0.1, 0.0]).unwrap();
        if k < 7 {
            assert!(!s.truncated[0] && !s.terminated[0]);
            before = s.obs[..spec.obs_len()].to_vec();
        } else {
            assert!(
                s.truncated[0] && !s.terminated[0],
                "the step limit truncates"
            );
            // The final observation continues the episode; the returned one is a new reset.
            let fin = &s.final_obs[..spec.obs_len()];
            let n = 64 * 64 * 3;
            assert_eq!(
                &fin[..2 * n],
                &before[n..],
                "final obs shifts the frame history"
            );
            let mut fresh = TrackingEnv::new(sc.clone()).unwrap();
            let mut expect = vec![0u8; spec.obs_len()];
            fresh
                .reset(episode_seed(5, 0, 1))
                .unwrap()
                .0
                .write_rgb(&mut expect);
            assert_eq!(&s.obs[..spec.obs_len()], &expect[..]);
        }
    }
}

#[test]
fn bad_actions_and_scenarios_are_typed_errors() {
    let mut env = TrackingEnv::new(scenario(10)).unwrap();
    assert!(env.step(&[0.0, 0.0]).is_err(), "step before reset");
    env.reset(0).unwrap();
    assert!(matches!(env.step(&[f32::NAN, 0.0]), Err(Error::Action(_))));
    assert!(matches!(env.step(&[0.0]), Err(Error::Action(_))));
    let err = Scenario::from_toml_str("step_limt = 10\n", "bad.toml")
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("bad.toml") && err.contains("step_limt"),
        "{err}"
    );
    let err = Scenario::from_toml_str("distance_band = [4.0, 2.0]\n", "band.toml")
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("band.toml") && err.contains("distance_band"),
        "{err}"
    );
    let err = Scenario::from_path("/nonexistent/scenario.toml")
        .unwrap_err()
        .to_string();
    assert!(err.contains("/nonexistent/scenario.toml"), "{err}");
    let mut venv = TrackingVecEnv::new(&scenario(10), 2, 1).unwrap();
    venv.reset(0).unwrap();
    assert!(venv.step(&[0.0; 3]).is_err());
}

#[test]
fn motor_mode_has_four_actions_and_flies() {
    let sc = Scenario {
        action: ActionMode::Motor,
        step_limit: 20,
        ..Scenario::default()
    };
    let mut env = TrackingEnv::new(sc).unwrap();
    assert_eq!(env.action_dim(), 4);
    env.reset(2).unwrap();
    // Four equal thrusts slightly above hover: the vehicle climbs, it does not crash.
    let p = quad_dynamics::QuadParams::hummingbird();
    let u = (p.hover_rotor_speed() / p.rotor_speed_max).powi(2) as f32 * 1.05;
    let a = 2.0 * u - 1.0;
    let z0 = env.quad_state().position.z;
    for _ in 0..5 {
        let s = env.step(&[a; 4]).unwrap();
        assert!(s.info.end != Some(EndReason::Crash));
    }
    assert!(env.quad_state().position.z > z0);
}

/// Random props: drawn per episode from its seed (the scene is rebuilt at every reset,
/// never accumulated), visible in the camera, and `max_count = 0` changes nothing.
#[test]
fn random_props_are_drawn_per_episode_and_deterministic() {
    use tracking_env::props::RandomProps;
    let with = |max_count| Scenario {
        random_props: Some(RandomProps {
            max_count,
            ..RandomProps::default()
        }),
        ..scenario(20)
    };
    let first = |env: &mut TrackingEnv, seed| {
        let mut o = vec![0u8; 3 * 64 * 64 * 3];
        env.reset(seed).unwrap().0.write_rgb(&mut o);
        o
    };
    let mut plain = TrackingEnv::new(scenario(20)).unwrap();
    let mut none = TrackingEnv::new(with(0)).unwrap();
    let mut props = TrackingEnv::new(with(8)).unwrap();
    let mut differs = 0;
    for seed in 0..10 {
        let p = first(&mut plain, seed);
        assert_eq!(p, first(&mut none, seed), "seed {seed}");
        let a = first(&mut props, seed);
        first(&mut props, seed + 100);
        assert_eq!(
            a,
            first(&mut props, seed),
            "seed {seed}: the scene is rebuilt"
        );
        differs += usize::from(a != p);
    }
    assert!(differs >= 5, "props seen in {differs} of 10 first frames");
    let bad = Scenario {
        random_props: Some(RandomProps {
            min_offset: -1.0,
            ..RandomProps::default()
        }),
        ..scenario(20)
    };
    assert!(matches!(TrackingEnv::new(bad), Err(Error::Config(_))));
}

/// The probe scenarios under `scenarios/unseen/` and `train-varied` parse and run.
#[test]
fn the_unseen_probe_scenarios_load_and_run() {
    let root = env!("CARGO_MANIFEST_DIR");
    let mut files: Vec<_> = std::fs::read_dir(format!("{root}/scenarios/unseen"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    files.push(format!("{root}/scenarios/train-varied.toml").into());
    assert!(files.len() >= 5);
    for f in files {
        let mut sc = Scenario::from_path(&f).unwrap();
        sc.step_limit = 30;
        let mut oracle = Oracle::for_scenario(&sc);
        let mut env = TrackingEnv::new(sc).unwrap();
        let m = run_episode(&mut env, &mut oracle, 0, 3, None).unwrap();
        assert_eq!(m.steps, 30, "{}: the oracle holds the person", f.display());
    }
}
