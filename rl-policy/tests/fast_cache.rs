//! The fast engine's rollout cache: each new frame encoded once across calls, with the
//! uncached pass's results, new weights noticed, and template stacks held over.

use candle_core::{Device, Tensor};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rl_policy::*;

mod common;
use common::*;

#[test]
fn the_rollout_cache_gives_the_uncached_result_and_notices_new_weights() {
    let cfg = TrackerNetConfig::default();
    let state = random_state(&cfg, 3);
    let f = FastNet::from_state(cfg, &state).unwrap();
    let x = obs(&cfg, 4, true, 8);
    f.set_options(FastOptions {
        share_frames: true,
        cache_frames: false,
        ..FastOptions::default()
    });
    let plain = vals(f.forward(&x, BnMode::Eval).unwrap().z.as_ref().unwrap());
    f.set_options(FastOptions::default());
    let first = vals(f.forward(&x, BnMode::Eval).unwrap().z.as_ref().unwrap());
    let cached = vals(f.forward(&x, BnMode::Eval).unwrap().z.as_ref().unwrap());
    assert_eq!(plain, first);
    assert_eq!(plain, cached);
    // New encoder weights: the cache must not serve stale maps.
    let mut st = state;
    let w = vals(&st["enc.conv3b.bias"]);
    st.insert(
        "enc.conv3b.bias".into(),
        Tensor::from_vec(vec![w[0] + 0.5], 1, &Device::Cpu).unwrap(),
    );
    let params = flat_params(&f);
    let g = FastNet::from_state(cfg, &st).unwrap();
    let new_flat = flat_params(&g).as_tensor().clone();
    params.set(&new_flat).unwrap();
    let after = vals(f.forward(&x, BnMode::Eval).unwrap().z.as_ref().unwrap());
    for (a, p) in after.iter().zip(&plain) {
        assert!((a - p - 0.5).abs() < 1e-5);
    }
}

/// Windows of `f` frames over `streams` streams of `frames`, stream `e` at `t + e`.
fn windows(cfg: &TrackerNetConfig, frames: &[Vec<f32>], streams: usize, t: usize) -> Tensor {
    let f = cfg.frames;
    let v: Vec<f32> = (0..streams)
        .flat_map(|e| (0..f).flat_map(move |k| frames[(t + 3 * e + k) % frames.len()].clone()))
        .collect();
    let s = cfg.image_size;
    Tensor::from_vec(v, (streams, f, cfg.channels, s, s), &Device::Cpu).unwrap()
}

#[test]
fn the_rollout_cache_gives_the_uncached_result_while_frames_come_and_go() {
    let cfg = TrackerNetConfig::default();
    let state = random_state(&cfg, 5);
    let cached = FastNet::from_state(cfg, &state).unwrap();
    let plain = FastNet::from_state(cfg, &state).unwrap();
    plain.set_options(FastOptions {
        cache_frames: false,
        ..FastOptions::default()
    });
    let mut rng = ChaCha8Rng::seed_from_u64(6);
    let n = cfg.channels * cfg.image_size * cfg.image_size;
    let frames: Vec<Vec<f32>> = (0..40)
        .map(|_| (0..n).map(|_| rng.random::<f32>()).collect())
        .collect();
    // Rolling windows (two frames of three held over), a jump (nothing held), a batch
    // far smaller than the cache's slots (they are packed), and a larger one again.
    let calls = [
        (4, 0),
        (4, 1),
        (4, 2),
        (4, 9),
        (4, 10),
        (1, 11),
        (1, 12),
        (6, 12),
        (6, 13),
    ];
    for (i, &(streams, t)) in calls.iter().enumerate() {
        let x = windows(&cfg, &frames, streams, t);
        let got = vals(
            cached
                .forward(&x, BnMode::Eval)
                .unwrap()
                .z
                .as_ref()
                .unwrap(),
        );
        let want = vals(plain.forward(&x, BnMode::Eval).unwrap().z.as_ref().unwrap());
        assert!(
            got.iter()
                .zip(&want)
                .all(|(a, b)| a.to_bits() == b.to_bits()),
            "call {i}: the cached maps differ"
        );
    }
}

/// A four-frame network on template stacks (each stream's first frame, then its last
/// three, as `FrameStack::TEMPLATE` feeds it): the rollout cache holds the template
/// across calls and gives the uncached actions.
#[test]
fn the_rollout_cache_gives_the_uncached_result_on_template_stacks() {
    let cfg = TrackerNetConfig {
        frames: 4,
        ..TrackerNetConfig::default()
    };
    let state = random_state(&cfg, 7);
    let cached = FastNet::from_state(cfg, &state).unwrap();
    let plain = FastNet::from_state(cfg, &state).unwrap();
    plain.set_options(FastOptions {
        cache_frames: false,
        ..FastOptions::default()
    });
    let mut rng = ChaCha8Rng::seed_from_u64(8);
    let n = cfg.channels * cfg.image_size * cfg.image_size;
    let streams = 3;
    let frames: Vec<Vec<Vec<f32>>> = (0..streams)
        .map(|_| {
            (0..12)
                .map(|_| (0..n).map(|_| rng.random::<f32>()).collect())
                .collect()
        })
        .collect();
    for t in 0..8 {
        let mut v = Vec::new();
        for s in &frames {
            v.extend_from_slice(&s[0]);
            for k in 0..3 {
                v.extend_from_slice(&s[t + k]);
            }
        }
        let x = Tensor::from_vec(v, (streams, 4, cfg.channels, 64, 64), &Device::Cpu).unwrap();
        let got = cached.forward(&x, BnMode::Eval).unwrap();
        let want = plain.forward(&x, BnMode::Eval).unwrap();
        for (name, a, b) in [
            ("mean", &got.mean, &want.mean),
            ("z", got.z.as_ref().unwrap(), want.z.as_ref().unwrap()),
        ] {
            let e = rel(&vals(a), &vals(b), 1e-3);
            assert!(e < 1e-5, "call {t}: {name} differs by {e:e}");
        }
    }
}
