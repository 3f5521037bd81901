//! [`GroundFill`]: the ground of the network's frames painted one colour or turned grey,
//! keyed on depth.

use ppo_aux::VecEnv;
use proptest::prelude::*;
use tracking_env::vec_env::episode_seed;
use tracking_env::*;

const GREY: [u8; 3] = [128, 128, 128];

fn filled() -> FrameStack {
    FrameStack {
        ground: Some(GroundFill::default()),
        ..FrameStack::PAPER
    }
}

/// The newest frame of `stack` for the env's sensors now.
fn newest(env: &TrackingEnv, stack: FrameStack) -> Vec<u8> {
    let n = env.frame().rgb.len();
    let mut out = vec![0u8; stack.frames() * n];
    stack.write_rgb(&env.sensors(), &mut out);
    out[(stack.frames() - 1) * n..].to_vec()
}

#[test]
fn without_a_fill_the_stack_writes_the_observation_unchanged() {
    let mut env = TrackingEnv::new(Scenario::default()).unwrap();
    env.reset(5).unwrap();
    for _ in 0..4 {
        env.step(&[0.4, 0.2]).unwrap();
    }
    let mut want = vec![0u8; 3 * env.frame().rgb.len()];
    env.observation()
        .write_rgb_stacked(FrameStack::PAPER, &mut want);
    let mut got = vec![0u8; want.len()];
    FrameStack::PAPER.write_rgb(&env.sensors(), &mut got);
    assert_eq!(got, want);
}

#[test]
fn the_ground_is_painted_and_the_person_is_not() {
    let mut env = TrackingEnv::new(Scenario::default()).unwrap();
    for seed in 0..5 {
        env.reset(seed).unwrap();
        for _ in 0..10 {
            env.step(&[0.3, 0.0]).unwrap();
        }
        let f = env.frame().clone();
        let out = newest(&env, filled());
        let far = env.camera_model().config.far;
        let (mut person, mut person_kept, mut ground, mut ground_painted) = (0, 0, 0, 0);
        for k in 0..f.depth.len() {
            let px = &out[3 * k..3 * k + 3];
            if f.depth[k] >= far {
                assert_eq!(px, &f.rgb[3 * k..3 * k + 3], "the sky is kept");
            } else if f.mask[k] > 0 {
                person += 1;
                person_kept += usize::from(px == &f.rgb[3 * k..3 * k + 3]);
            } else {
                // The paper's scene: nothing but the person stands on the ground.
                ground += 1;
                ground_painted += usize::from(px == GREY);
            }
        }
        assert!(
            person > 50,
            "seed {seed}: the person is in view ({person} px)"
        );
        assert!(
            person_kept * 10 >= person * 8,
            "seed {seed}: {person_kept} of {person} person pixels kept (only the feet go)"
        );
        assert!(
            ground_painted * 100 >= ground * 99,
            "seed {seed}: {ground_painted} of {ground} ground pixels painted"
        );
    }
}

/// BT.601 luma, in floating point: the integer version in the crate must round to it.
fn luma(px: &[u8]) -> f32 {
    0.299 * f32::from(px[0]) + 0.587 * f32::from(px[1]) + 0.114 * f32::from(px[2])
}

#[test]
fn the_luminance_paint_greys_exactly_the_pixels_the_flat_paint_paints() {
    let sc = Scenario::load("realistic-tiles", None).unwrap();
    let mut env = TrackingEnv::new(sc).unwrap();
    let grey = FrameStack {
        ground: Some(GroundFill {
            paint: GroundPaint::Luminance,
            ..GroundFill::default()
        }),
        ..FrameStack::PAPER
    };
    // A colour no rendered pixel has marks what the flat paint paints.
    let marker = FrameStack {
        ground: Some(GroundFill {
            colour: [1, 254, 3],
            ..GroundFill::default()
        }),
        ..FrameStack::PAPER
    };
    for seed in 0..3 {
        env.reset(seed).unwrap();
        for _ in 0..5 {
            env.step(&[0.3, 0.0]).unwrap();
        }
        let f = env.frame().clone();
        let (flat, lum) = (newest(&env, marker), newest(&env, grey));
        let mut painted = 0;
        for k in 0..f.depth.len() {
            let (orig, px) = (&f.rgb[3 * k..3 * k + 3], &lum[3 * k..3 * k + 3]);
            if flat[3 * k..3 * k + 3] == [1, 254, 3] {
                painted += 1;
                assert!(
                    px[0] == px[1] && px[1] == px[2],
                    "seed {seed}: {px:?} is grey"
                );
                let want = luma(orig);
                assert!(
                    (f32::from(px[0]) - want).abs() <= 1.0,
                    "seed {seed}: {orig:?} -> {px:?}, luma {want}"
                );
            } else {
                assert_eq!(px, orig, "seed {seed}: a pixel off the ground is kept");
            }
        }
        assert!(
            painted > 1000,
            "seed {seed}: the ground is in view ({painted} px)"
        );
    }
}

#[test]
fn the_vectorised_env_writes_the_filled_stack() {
    let sc = Scenario {
        step_limit: 6,
        ..Scenario::default()
    };
    let mut venv = TrackingVecEnv::new(&sc, 2, 1)
        .unwrap()
        .with_frame_stack(filled());
    let ol = venv.spec().obs_len();
    let mut single = TrackingEnv::new(sc).unwrap();
    single.reset(episode_seed(3, 0, 0)).unwrap();
    let s = venv.reset(3).unwrap();
    let mut want = vec![0u8; ol];
    filled().write_rgb(&single.sensors(), &mut want);
    assert_eq!(&s.obs[..ol], &want[..]);
    for k in 0..6 {
        let s = venv.step(&[0.4, 0.3, 0.4, 0.3]).unwrap();
        single.step(&[0.4, 0.3]).unwrap();
        let mut want = vec![0u8; ol];
        filled().write_rgb(&single.sensors(), &mut want);
        if k < 5 {
            assert_eq!(&s.obs[..ol], &want[..], "step {k}");
        } else {
            assert!(s.truncated[0]);
            assert_eq!(&s.final_obs[..ol], &want[..], "the final observation");
        }
    }
}

#[test]
fn bad_fills_are_config_errors_naming_the_key() {
    for (fill, key) in [
        (
            GroundFill {
                min_height: f32::NAN,
                ..GroundFill::default()
            },
            "min_height",
        ),
        (
            GroundFill {
                min_height: -0.1,
                ..GroundFill::default()
            },
            "min_height",
        ),
        (
            GroundFill {
                near_range: 0.0,
                ..GroundFill::default()
            },
            "near_range",
        ),
    ] {
        let stack = FrameStack {
            ground: Some(fill),
            ..FrameStack::PAPER
        };
        let e = stack.validate().unwrap_err().to_string();
        assert!(e.contains(key), "{e}");
    }
    assert!(filled().validate().is_ok() && FrameStack::PAPER.validate().is_ok());
}

#[test]
fn a_fill_reads_from_toml_and_old_stacks_have_none() {
    let s: FrameStack = toml::from_str("ground = { min_height = 0.5 }").unwrap();
    assert_eq!(s.ground.unwrap().min_height, 0.5);
    assert_eq!(s.ground.unwrap().colour, GREY);
    let old: FrameStack = serde_json::from_str(r#"{"template": false}"#).unwrap();
    assert_eq!(old, FrameStack::PAPER);
    assert!(toml::from_str::<FrameStack>("ground = { colour = [1, 2] }").is_err());
    assert!(toml::from_str::<FrameStack>("ground = { min_heigth = 0.5 }").is_err());
    assert_eq!(s.ground.unwrap().paint, GroundPaint::Flat);
    let l: FrameStack = toml::from_str(r#"ground = { paint = "luminance" }"#).unwrap();
    assert_eq!(l.ground.unwrap().paint, GroundPaint::Luminance);
    let e = toml::from_str::<FrameStack>(r#"ground = { paint = "sepia" }"#).unwrap_err();
    assert!(e.to_string().contains("luminance"), "{e}");
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(16))]

    /// Whatever the episode and the light, a pixel is either kept or painted the fill's
    /// colour, the sky is never painted, a higher threshold paints at least as much, and
    /// the luma paint greys the same pixels to their own luma.
    #[test]
    fn pixels_are_kept_or_painted_and_the_threshold_is_monotone(
        seed in 0u64..10_000,
        steps in 0usize..20,
        h in 0.05f32..1.0,
    ) {
        let sc = Scenario::load("realistic-clutter", None).unwrap();
        let mut env = TrackingEnv::new(sc).unwrap();
        env.reset(seed).unwrap();
        for _ in 0..steps {
            if env.step(&[0.3, 0.1]).unwrap().terminated {
                break;
            }
        }
        let f = env.frame().clone();
        let far = env.camera_model().config.far;
        let colour = [1, 2, 3];
        let at = |min_height: f32| newest(&env, FrameStack {
            ground: Some(GroundFill { min_height, colour, ..GroundFill::default() }),
            ..FrameStack::PAPER
        });
        let (lo, hi) = (at(h), at(h + 0.5));
        let grey = newest(&env, FrameStack {
            ground: Some(GroundFill { min_height: h, paint: GroundPaint::Luminance, ..GroundFill::default() }),
            ..FrameStack::PAPER
        });
        for k in 0..f.depth.len() {
            let orig = &f.rgb[3 * k..3 * k + 3];
            for out in [&lo, &hi] {
                let px = &out[3 * k..3 * k + 3];
                prop_assert!(px == orig || px == colour);
                if f.depth[k] >= far {
                    prop_assert_eq!(px, orig);
                }
            }
            if lo[3 * k..3 * k + 3] == colour && orig != colour {
                prop_assert_eq!(&hi[3 * k..3 * k + 3], &colour[..]);
            }
            // The luma paint greys the pixels the flat paint paints, and only those.
            let g = &grey[3 * k..3 * k + 3];
            if lo[3 * k..3 * k + 3] == colour && orig != colour {
                prop_assert!(g[0] == g[1] && g[1] == g[2]);
                prop_assert!((f32::from(g[0]) - luma(orig)).abs() <= 1.0);
            } else if orig != colour {
                prop_assert_eq!(g, orig);
            }
        }
    }
}
