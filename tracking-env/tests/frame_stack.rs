//! [`FrameStack`]: the episode's first frame travels with every observation, and the
//! vectorised env writes the stack it is given.

use ppo_aux::VecEnv;
use tracking_env::vec_env::episode_seed;
use tracking_env::*;

fn scenario(step_limit: u32) -> Scenario {
    Scenario {
        step_limit,
        ..Scenario::default()
    }
}

#[test]
fn the_first_frame_is_kept_for_the_whole_episode() {
    let mut env = TrackingEnv::new(scenario(20)).unwrap();
    let (obs, _) = env.reset(3).unwrap();
    let first = obs.frames[2].rgb.clone();
    assert_eq!(obs.first.rgb, first);
    for _ in 0..5 {
        let s = env.step(&[0.3, 0.2]).unwrap();
        assert_eq!(s.obs.first.rgb, first);
    }
    assert_ne!(
        env.observation().frames[2].rgb,
        first,
        "the quadrotor has moved"
    );
    // The next episode has its own.
    let (obs, _) = env.reset(4).unwrap();
    assert_eq!(obs.first.rgb, obs.frames[2].rgb);
    assert_ne!(obs.first.rgb, first);
}

#[test]
fn the_template_stack_puts_the_first_frame_before_the_last_three() {
    let sc = scenario(6);
    let plain = TrackingVecEnv::new(&sc, 2, 1).unwrap();
    let mut venv = TrackingVecEnv::new(&sc, 2, 1)
        .unwrap()
        .with_frame_stack(FrameStack::TEMPLATE);
    assert_eq!(venv.frame_stack(), FrameStack::TEMPLATE);
    let (spec, p) = (venv.spec(), plain.spec());
    assert_eq!((spec.frames, p.frames), (4, 3));
    assert_eq!(spec.obs_len(), 4 * p.obs_len() / 3);
    assert_eq!(spec.mask_len(), 4 * p.mask_len() / 3);
    let n = 64 * 64 * 3;
    let m = 64 * 64;
    let ol = spec.obs_len();
    let s = venv.reset(9).unwrap();
    let first: Vec<u8> = s.obs[..n].to_vec();
    // After a reset all four frames are the first.
    for k in 1..4 {
        assert_eq!(&s.obs[k * n..(k + 1) * n], &first[..]);
    }
    let mut single = TrackingEnv::new(sc.clone()).unwrap();
    single.reset(episode_seed(9, 0, 0)).unwrap();
    for k in 0..6 {
        let s = venv.step(&[0.4, 0.3, 0.4, 0.3]).unwrap();
        let sa = single.step(&[0.4, 0.3]).unwrap();
        if k < 5 {
            let mut want = vec![0u8; ol];
            sa.obs.write_rgb_stacked(FrameStack::TEMPLATE, &mut want);
            assert_eq!(&s.obs[..ol], &want[..], "step {k}");
            assert_eq!(&s.obs[..n], &first[..], "the template stays");
            let mut masks = vec![0u8; spec.mask_len()];
            sa.obs.write_masks_stacked(FrameStack::TEMPLATE, &mut masks);
            assert_eq!(&s.masks[..spec.mask_len()], &masks[..]);
            assert_eq!(&masks[m..], {
                let mut three = vec![0u8; 3 * m];
                sa.obs.write_masks(&mut three);
                three
            });
        } else {
            // Autoreset: the final observation keeps the old template, the new one its own.
            assert!(s.truncated[0]);
            assert_eq!(&s.final_obs[..n], &first[..]);
            let mut fresh = TrackingEnv::new(sc.clone()).unwrap();
            let mut want = vec![0u8; ol];
            fresh
                .reset(episode_seed(9, 0, 1))
                .unwrap()
                .0
                .write_rgb_stacked(FrameStack::TEMPLATE, &mut want);
            assert_eq!(&s.obs[..ol], &want[..]);
        }
    }
}

#[test]
fn a_frame_stack_reads_from_toml_and_refuses_unknown_keys() {
    let s: FrameStack = toml::from_str("template = true").unwrap();
    assert_eq!(s, FrameStack::TEMPLATE);
    assert_eq!(toml::from_str::<FrameStack>("").unwrap(), FrameStack::PAPER);
    assert!(toml::from_str::<FrameStack>("templat = true").is_err());
    assert_eq!(FrameStack::PAPER.frames(), 3);
    assert_eq!(FrameStack::TEMPLATE.frames(), 4);
}
