//! The safety rules on the shipped model and real simulator frames: stale frames, gaps and
//! a clean restart, stamps out of order, bad images, failing and NaN controllers, a person
//! out of sight; and the node in closed loop flying the same episode as the controller
//! alone.

use tracking_env::{ControlInput, HighLevel, Scenario, TrackingEnv, run_episode};
use tracking_node::{
    Command, Encoding, Error, Hold, ImageRef, NodeConfig, NodeInSim, Presentation, TrackingNode,
};

/// The first `n` frames of an oracle episode of the paper's `train` scenario.
fn frames(n: usize) -> Vec<Vec<u8>> {
    let sc = Scenario::default();
    let mut env = TrackingEnv::new(sc.clone()).unwrap();
    let mut oracle = tracking_env::Oracle::for_scenario(&sc);
    env.reset(3).unwrap();
    let mut v = vec![env.frame().rgb.clone()];
    while v.len() < n {
        let a = oracle.act(env.info()).to_vec();
        env.step(&a).unwrap();
        v.push(env.frame().rgb.clone());
    }
    v
}

fn img(rgb: &[u8]) -> ImageRef<'_> {
    ImageRef::packed(64, 64, Encoding::Rgb8, rgb)
}

fn node() -> TrackingNode {
    TrackingNode::new(NodeConfig::default()).unwrap()
}

#[test]
fn it_holds_until_a_frame_comes_and_flies_on_the_person() {
    let f = frames(3);
    let mut n = node();
    assert_eq!(n.on_tick(0.0).hold, Some(Hold::NoFrame));
    let d = n.on_frame(&img(&f[0]), 0.0, 0.01).unwrap();
    assert!(d.restarted && d.hold.is_none(), "{d:?}");
    assert!(
        d.target_cells.unwrap() > 0,
        "the segmentation head sees the person"
    );
    let d = n.on_frame(&img(&f[1]), 0.1, 0.11).unwrap();
    assert!(!d.restarted && d.hold.is_none());
    assert_eq!(
        n.on_tick(0.15).command,
        d.command,
        "ticks repeat the last command"
    );
}

#[test]
fn a_stale_frame_holds_and_the_next_good_one_restarts() {
    let f = frames(4);
    let mut n = node();
    n.on_frame(&img(&f[0]), 0.0, 0.0).unwrap();
    let d = n.on_frame(&img(&f[1]), 0.1, 0.5).unwrap();
    assert!(matches!(d.hold, Some(Hold::StaleFrame { age_s }) if (age_s - 0.4).abs() < 1e-9));
    assert_eq!(d.command, Command::HOLD);
    let d = n.on_frame(&img(&f[2]), 0.6, 0.61).unwrap();
    assert!(d.restarted && d.hold.is_none());
}

#[test]
fn a_gap_holds_and_resumes_as_a_fresh_episode() {
    let f = frames(6);
    // Flown straight through, from frame 3 on as if it were the first.
    let mut fresh = node();
    let want = fresh.on_frame(&img(&f[3]), 0.0, 0.0).unwrap();
    let want2 = fresh.on_frame(&img(&f[4]), 0.1, 0.1).unwrap();
    let mut n = node();
    for (k, fr) in f[..3].iter().enumerate() {
        n.on_frame(&img(fr), k as f64 * 0.1, k as f64 * 0.1)
            .unwrap();
    }
    assert!(n.on_tick(0.3).hold.is_none());
    let d = n.on_tick(0.2 + 0.51);
    assert!(matches!(d.hold, Some(Hold::Gap { .. })), "{d:?}");
    assert_eq!(d.command, Command::HOLD);
    assert!(matches!(n.on_tick(0.9).hold, Some(Hold::Gap { .. })));
    let d = n.on_frame(&img(&f[3]), 1.0, 1.0).unwrap();
    assert!(d.restarted);
    // The network sees what a fresh node sees; the command ramps from the hold.
    assert_eq!(d.target_cells, want.target_cells);
    let d2 = n.on_frame(&img(&f[4]), 1.1, 1.1).unwrap();
    assert_eq!(d2.target_cells, want2.target_cells);
    assert!(d2.command.forward.abs() <= want2.command.forward.abs() + 1e-12);
}

#[test]
fn duplicate_and_out_of_order_stamps_and_bad_images_change_nothing() {
    let f = frames(3);
    let mut n = node();
    let d = n.on_frame(&img(&f[0]), 1.0, 1.0).unwrap();
    for stamp in [1.0, 0.5] {
        assert!(matches!(
            n.on_frame(&img(&f[1]), stamp, 1.05),
            Err(Error::StampNotIncreasing { .. })
        ));
    }
    assert!(matches!(
        n.on_frame(
            &ImageRef::packed(64, 64, Encoding::Rgb8, &f[1][..100]),
            1.1,
            1.1
        ),
        Err(Error::Image(_))
    ));
    assert!(matches!(
        n.on_frame(&img(&f[1]), f64::NAN, 1.1),
        Err(Error::Image(_))
    ));
    assert!("mono8".parse::<Encoding>().is_err());
    assert_eq!(n.last(), &d, "nothing changed");
    assert!(n.on_frame(&img(&f[1]), 1.1, 1.1).unwrap().hold.is_none());
}

/// Frames of an episode that turns away from the person at 1 rad/s and keeps going for
/// `n` steps out of sight (a patience of 150 steps): `(rgb, person's pixels)`.
fn turning_away(n: usize) -> Vec<(Vec<u8>, u32)> {
    let sc = Scenario {
        c_yaw: 1.0,
        lost_patience_steps: Some(150),
        ..Scenario::default()
    };
    let mut env = TrackingEnv::new(sc).unwrap();
    env.reset(4).unwrap();
    let mut v = vec![(env.frame().rgb.clone(), env.frame().target_pixels)];
    while v.len() < n {
        env.step(&[0.0, 1.0]).unwrap();
        v.push((env.frame().rgb.clone(), env.frame().target_pixels));
    }
    v
}

#[test]
fn a_person_out_of_sight_holds_after_n_frames_and_flying_resumes_on_sight() {
    let f = turning_away(60);
    let first_unseen = f
        .iter()
        .position(|x| x.1 == 0)
        .expect("the person leaves the view");
    let n_lost = NodeConfig::default().safety.lost_frames as usize;
    assert!(first_unseen + n_lost + 3 < f.len());
    let mut n = node();
    let mut t = 0.0;
    let mut step = |n: &mut TrackingNode, rgb: &[u8]| {
        t += 0.05;
        n.on_frame(&img(rgb), t, t).unwrap()
    };
    let ds: Vec<_> = f.iter().map(|(rgb, _)| step(&mut n, rgb)).collect();
    // Out of sight: a hold from the lost_frames-th unseen frame at the latest, and every
    // unseen frame from then on.
    let held_from = ds
        .iter()
        .position(|d| matches!(d.hold, Some(Hold::TargetLost { .. })))
        .expect("a hold for the lost person");
    assert!(
        held_from <= first_unseen + n_lost,
        "{held_from} vs {first_unseen}"
    );
    assert!(
        ds[first_unseen + n_lost..]
            .iter()
            .all(|d| d.hold.is_some() && d.command == Command::HOLD)
    );
    // While the person was in full view it flew.
    assert!(ds[..first_unseen.min(5)].iter().all(|d| d.hold.is_none()));
    // Back in sight (the first frame again, and again): it flies.
    let (rgb, _) = &f[0];
    let mut again = step(&mut n, rgb);
    for _ in 0..3 {
        if again.hold.is_none() {
            break;
        }
        again = step(&mut n, rgb);
    }
    assert!(again.hold.is_none(), "{again:?}");
}

/// A controller that fails (`Err`) or answers NaN on a schedule.
struct Faulty(u32);
impl HighLevel for Faulty {
    fn reset(&mut self, _: &ControlInput<'_>) {}
    fn act(&mut self, _: &ControlInput<'_>) -> tracking_env::Result<Vec<f32>> {
        self.0 += 1;
        match self.0 % 3 {
            0 => Err(tracking_env::Error::Config("forward pass failed".into())),
            1 => Ok(vec![f32::NAN, 0.5]),
            _ => Ok(vec![1.0, 1.0]),
        }
    }
}

#[test]
fn a_failed_or_nan_forward_pass_holds_and_limits_always_hold() {
    let f = frames(1);
    let cfg = NodeConfig::default();
    let mut n = TrackingNode::with_controller(cfg.clone(), Box::new(Faulty(0))).unwrap();
    let mut t = 0.0;
    for k in 0..9 {
        t += 0.1;
        let d = n.on_frame(&img(&f[0]), t, t).unwrap();
        assert!(d.command.forward.abs() <= cfg.limits.max_speed);
        assert!(d.command.yaw_rate.abs() <= cfg.limits.max_yaw_rate);
        match k % 3 {
            0 => assert!(
                matches!(&d.hold, Some(Hold::ControllerFailed { reason }) if reason.contains("NaN")),
                "{d:?}"
            ),
            1 => {
                assert!(d.hold.is_none() && d.command.forward > 0.0, "{d:?}");
                // Slewed from the hold: 4 m/s^2 for 0.1 s.
                assert!((d.command.forward - 0.4).abs() < 1e-9, "{d:?}");
            }
            _ => assert!(
                matches!(&d.hold, Some(Hold::ControllerFailed { reason }) if reason.contains("forward pass failed"))
            ),
        }
    }
}

#[test]
fn bad_settings_and_privileged_or_missing_controllers_are_refused() {
    for c in [
        "oracle",
        "oracle-clear",
        "no-such-model",
        "/tmp/missing.safetensors",
        // The node has the colour stream only: no depth for the guard.
        "learned+guard",
    ] {
        assert!(
            TrackingNode::new(NodeConfig {
                controller: c.into(),
                ..NodeConfig::default()
            })
            .is_err(),
            "{c}"
        );
    }
    assert!(
        TrackingNode::new(NodeConfig {
            controller: "kcf".into(),
            ..NodeConfig::default()
        })
        .is_err(),
        "a tracker needs the person picked"
    );
    // A network that reads ground-filled frames needs the depth image too.
    let dir = std::env::temp_dir().join("tracking-node-filled-model");
    std::fs::create_dir_all(&dir).unwrap();
    let model = dir.join("filled.safetensors");
    rl_policy::FastNet::new(rl_policy::TrackerNetConfig::default(), 1)
        .unwrap()
        .to_reference()
        .unwrap()
        .save_with(
            &model,
            0,
            1,
            &Default::default(),
            serde_json::json!({ "frame_stack": { "ground": {} } }),
        )
        .unwrap();
    let e = TrackingNode::new(NodeConfig {
        controller: model.display().to_string(),
        ..NodeConfig::default()
    })
    .unwrap_err()
    .to_string();
    assert!(e.contains("depth image"), "{e}");
    let plain = dir.join("plain.safetensors");
    rl_policy::FastNet::new(rl_policy::TrackerNetConfig::default(), 1)
        .unwrap()
        .to_reference()
        .unwrap()
        .save(&plain, 0, 1)
        .unwrap();
    assert!(
        TrackingNode::new(NodeConfig {
            controller: plain.display().to_string(),
            ..NodeConfig::default()
        })
        .is_ok(),
        "the same network without the fill flies"
    );
    let mut bad = NodeConfig::default();
    bad.limits.max_speed = f64::NAN;
    assert!(matches!(TrackingNode::new(bad), Err(Error::Config(_))));
    let mut bad = NodeConfig::default();
    bad.safety.max_gap_s = 0.0;
    assert!(matches!(TrackingNode::new(bad), Err(Error::Config(_))));
    let bad = NodeConfig {
        source_hfov_deg: Some(30.0),
        ..NodeConfig::default()
    };
    assert!(matches!(TrackingNode::new(bad), Err(Error::Config(_))));
    let dir = std::env::temp_dir().join("tracking-node-bad-config");
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join("node.toml");
    std::fs::write(&p, "c_fb = 0.8\nspeed = 3\n").unwrap();
    assert!(matches!(NodeConfig::from_toml_file(&p), Err(Error::Config(m)) if m.contains("speed")));
    assert!(matches!(
        NodeConfig::from_toml_file(&dir.join("absent.toml")),
        Err(Error::Io { .. })
    ));
}

#[test]
fn in_closed_loop_the_node_flies_the_controllers_own_episode() {
    // Accelerations loose enough never to bind: the node then changes nothing, even with
    // the frames sent enlarged and in BGR.
    let sc = Scenario::load("eval-25m", None).unwrap();
    let mut cfg = NodeConfig::for_scenario("learned", &sc);
    cfg.limits.max_accel = 1e6;
    cfg.limits.max_yaw_accel = 1e6;
    let mut node = NodeInSim::new(
        cfg,
        &sc,
        Presentation {
            upscale: 3,
            encoding: Encoding::Bgr8,
        },
    )
    .unwrap();
    let mut env = TrackingEnv::new(sc.clone()).unwrap();
    let mut direct = tracking_baselines::ControllerSpec::Model {
        name: "learned".into(),
        path: tracking_baselines::learned::shipped_model("learned").unwrap(),
    }
    .build(&sc)
    .unwrap();
    let seed = sc.seed + 20_000;
    let a = run_episode(&mut env, &mut direct, 0, seed, None).unwrap();
    let b = run_episode(&mut env, &mut node, 0, seed, None).unwrap();
    assert!(a.success, "{a:?}");
    assert_eq!(
        (a.steps, a.success, a.episode_return),
        (b.steps, b.success, b.episode_return)
    );
    assert!(node.decisions.iter().all(|d| d.hold.is_none()));
}
