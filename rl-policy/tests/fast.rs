//! The fast engine against the reference candle graph: forward outputs, every parameter's
//! gradient in both batch-norm modes, with and without frame sharing, checkpoints, and
//! finite differences of the fused backward pass.

use std::collections::{BTreeMap, HashMap};

use candle_core::{DType, Device, Tensor, Var};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rl_policy::checkpoint::{RUNNING_MEAN, RUNNING_VAR};
use rl_policy::*;

mod common;
use common::*;

fn reference(cfg: TrackerNetConfig, state: &HashMap<String, Tensor>) -> TrackerNet {
    let mut w = BTreeMap::new();
    for (name, _) in cfg.parameter_shapes() {
        w.insert(name.clone(), state[&name].clone());
    }
    TrackerNet::from_tensors(
        cfg,
        w,
        Some((state[RUNNING_MEAN].clone(), state[RUNNING_VAR].clone())),
        &Device::Cpu,
    )
    .unwrap()
}

/// A fixed random linear functional of every output, so every output's gradient matters.
fn probe(out: &NetOutput, seed: u64) -> Tensor {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut total = Tensor::zeros((), DType::F32, &Device::Cpu).unwrap();
    for t in [
        &out.mean,
        &out.value,
        out.z.as_ref().unwrap(),
        out.w.as_ref().unwrap(),
    ] {
        let n = t.elem_count();
        let c: Vec<f32> = (0..n).map(|_| rng.random_range(-1.0..1.0f32)).collect();
        let c = Tensor::from_vec(c, t.dims(), &Device::Cpu).unwrap();
        total = (total + (t * c).unwrap().sum_all().unwrap()).unwrap();
    }
    total
}

fn compare(cfg: TrackerNetConfig, b: usize, consecutive: bool, mode: BnMode, share: bool) {
    compare_seeded(cfg, b, consecutive, mode, share, 7);
}

fn compare_seeded(
    cfg: TrackerNetConfig,
    b: usize,
    consecutive: bool,
    mode: BnMode,
    share: bool,
    seed: u64,
) {
    let x = obs(&cfg, b, consecutive, seed + 4);
    let tag = format!("b={b} consecutive={consecutive} {mode:?} share={share}");
    compare_on(cfg, &x, mode, share, seed, &tag);
}

/// Consecutive steps of one stream with the samples in a shuffled order, as a plain
/// minibatch shuffle draws them: every frame but the stream's ends occurs in up to `f`
/// samples, none of them neighbours.
fn obs_shuffled(cfg: &TrackerNetConfig, b: usize, seed: u64) -> Tensor {
    use rand::seq::SliceRandom;
    let x = obs(cfg, b, true, seed);
    let mut order: Vec<u32> = (0..b as u32).collect();
    order.shuffle(&mut ChaCha8Rng::seed_from_u64(seed + 1));
    let idx = Tensor::from_vec(order, b, &Device::Cpu).unwrap();
    x.index_select(&idx, 0).unwrap()
}

fn compare_on(cfg: TrackerNetConfig, x: &Tensor, mode: BnMode, share: bool, seed: u64, tag: &str) {
    let Err(at_x) = gradients_match(cfg, x, mode, share, seed, tag) else {
        return;
    };
    // A draw can put a ReLU's input within rounding of zero, where the two engines, summing
    // in different orders, land on different sides of the kink and each returns a correct
    // one-sided gradient (seed 303 of the architecture property: the reference at x gave the
    // gradient from below, the fast engine the one from above). Off the kink, on both sides,
    // they must agree; a real error does not go away with a 1e-5 change of the input.
    for s in [1.0 + 1e-5, 1.0 - 1e-5] {
        let xs = (x * s).unwrap();
        if let Err(e) = gradients_match(cfg, &xs, mode, share, seed, tag) {
            panic!("{at_x}\nand with the input scaled by {s}: {e}");
        }
    }
}

/// Forward outputs and running statistics must match (panics otherwise); the gradients'
/// mismatches come back as the error.
fn gradients_match(
    cfg: TrackerNetConfig,
    x: &Tensor,
    mode: BnMode,
    share: bool,
    seed: u64,
    tag: &str,
) -> std::result::Result<(), String> {
    let state = random_state(&cfg, seed);
    let r = reference(cfg, &state);
    let f = FastNet::from_state(cfg, &state).unwrap();
    f.set_options(FastOptions {
        share_frames: share,
        cache_frames: false,
        ..FastOptions::default()
    });
    let ro = r.forward(x, mode).unwrap();
    let fo = f.forward(x, mode).unwrap();
    for (name, a, e) in [
        ("mean", &fo.mean, &ro.mean),
        ("value", &fo.value, &ro.value),
        ("z", fo.z.as_ref().unwrap(), ro.z.as_ref().unwrap()),
        ("w", fo.w.as_ref().unwrap(), ro.w.as_ref().unwrap()),
    ] {
        let e_ = rel(&vals(a), &vals(e), 1e-3);
        assert!(
            e_ < 1e-4,
            "{tag}: forward {name} differs by {e_:e} (relative)"
        );
    }
    // Batch-norm running statistics move the same way.
    let (rm, rv) = r.batch_norm().running_stats();
    let (fm, fv) = f.running_stats();
    assert!(rel(&fm, &vals(&rm), 1e-3) < 1e-4, "{tag}: running mean");
    assert!(rel(&fv, &vals(&rv), 1e-3) < 1e-4, "{tag}: running var");
    // Gradients of every parameter.
    let rg = probe(&ro, 3).backward().unwrap();
    let fg = probe(&fo, 3).backward().unwrap();
    let fvars: HashMap<&str, &Var> = f
        .named_vars()
        .iter()
        .map(|(k, v)| (k.as_str(), v))
        .collect();
    let flat_grad = vals(fg.get(fvars["params"].as_tensor()).unwrap());
    let mut bad = Vec::new();
    // A tensor whose true gradient is zero up to rounding (Conv1a's bias under training-mode
    // batch norm when every pre-activation is positive) is compared against the scale of
    // the whole gradient, not its own.
    let global = r
        .named_vars()
        .iter()
        .filter(|(n, _)| n != "log_std")
        .map(|(_, v)| {
            vals(rg.get(v.as_tensor()).unwrap())
                .iter()
                .fold(0f32, |m, x| m.max(x.abs()))
        })
        .fold(0f32, f32::max);
    for (name, var) in r.named_vars() {
        if name == "log_std" {
            continue;
        }
        let want = vals(rg.get(var.as_tensor()).unwrap());
        let got = flat_grad[f.layout().range(name).unwrap()].to_vec();
        let e = rel(&got, &want, 1e-2 * global);
        if e >= 1e-3 {
            bad.push(format!(
                "{name} {e:e} got {:?} want {:?}",
                &got[..got.len().min(3)],
                &want[..want.len().min(3)]
            ));
        }
    }
    if bad.is_empty() {
        Ok(())
    } else {
        Err(format!("{tag}: gradients differ (relative): {bad:?}"))
    }
}

/// The draw on which the architecture property once failed (a channel dead over a whole
/// frame, so a tied max-pool): now kept alive by `random_state`.
#[test]
fn a_two_channel_architecture_matches_on_the_draw_that_once_tied() {
    let cfg = TrackerNetConfig {
        frames: 3,
        channels: 2,
        image_size: 29,
        encoder_channels: 2,
        attention_hidden: 3,
        temporal_channels: 3,
        w_channels: 1,
        feature_dim: 9,
        actor_hidden: [5, 4],
        critic_hidden: 3,
        action_dim: 1,
        init_log_std: 0.0,
    };
    compare_seeded(cfg, 1, false, BnMode::Eval, true, 185);
}

/// The draw on which the architecture property failed in CI: a ReLU input within rounding
/// of zero, where each engine returned a different one-sided gradient (off by 4e-3).
#[test]
fn an_architecture_on_a_relu_kink_matches_on_both_sides_of_it() {
    let cfg = TrackerNetConfig {
        frames: 3,
        channels: 3,
        image_size: 36,
        encoder_channels: 2,
        attention_hidden: 2,
        temporal_channels: 1,
        w_channels: 2,
        feature_dim: 6,
        actor_hidden: [5, 4],
        critic_hidden: 3,
        action_dim: 1,
        init_log_std: 0.0,
    };
    compare_seeded(cfg, 2, true, BnMode::Eval, true, 303);
}

#[test]
fn forward_and_gradients_match_the_reference_in_eval_mode() {
    compare(TrackerNetConfig::default(), 5, false, BnMode::Eval, true);
}

#[test]
fn conv4b_in_the_frequency_domain_gives_the_direct_result_within_rounding() {
    let cfg = TrackerNetConfig::default();
    let state = random_state(&cfg, 11);
    let f = FastNet::from_state(cfg, &state).unwrap();
    let x = obs(&cfg, 6, true, 12);
    let run = |spectral: bool| {
        f.set_options(FastOptions {
            cache_frames: false,
            spectral_conv4b: spectral,
            ..FastOptions::default()
        });
        f.forward(&x, BnMode::Eval).unwrap()
    };
    let (direct, spectral) = (run(false), run(true));
    for (name, a, e) in [
        ("mean", &spectral.mean, &direct.mean),
        ("value", &spectral.value, &direct.value),
        (
            "w",
            spectral.w.as_ref().unwrap(),
            direct.w.as_ref().unwrap(),
        ),
    ] {
        let e_ = rel(&vals(a), &vals(e), 1e-3);
        assert!(e_ < 1e-5, "{name} differs by {e_:e} (relative)");
    }
    // Where the frequency-domain path runs (AVX2 + FMA), the two really are different sums.
    #[cfg(target_arch = "x86_64")]
    if std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma") {
        let (a, b) = (
            vals(spectral.w.as_ref().unwrap()),
            vals(direct.w.as_ref().unwrap()),
        );
        assert!(a.iter().zip(&b).any(|(x, y)| x.to_bits() != y.to_bits()));
    }
}

#[test]
fn forward_and_gradients_match_the_reference_in_train_mode() {
    compare(TrackerNetConfig::default(), 5, false, BnMode::Train, true);
}

#[test]
fn shared_frames_give_the_reference_result_in_both_modes() {
    for mode in [BnMode::Eval, BnMode::Train] {
        compare(TrackerNetConfig::default(), 6, true, mode, true);
        compare(TrackerNetConfig::default(), 6, true, mode, false);
    }
}

#[test]
fn frames_shared_across_a_shuffled_minibatch_give_the_reference_result() {
    let cfg = TrackerNetConfig::default();
    let x = obs_shuffled(&cfg, 9, 21);
    for mode in [BnMode::Eval, BnMode::Train] {
        for share in [true, false] {
            compare_on(
                cfg,
                &x,
                mode,
                share,
                7,
                &format!("shuffled {mode:?} share={share}"),
            );
        }
    }
}

#[test]
fn kept_preactivations_change_no_bit_of_a_training_step() {
    let cfg = TrackerNetConfig::default();
    let state = random_state(&cfg, 41);
    let x = obs_shuffled(&cfg, 9, 42);
    // A first step on more frames, all kept, leaves the engine's buffer longer than the
    // second step uses.
    let x_big = obs_shuffled(&cfg, 14, 43);
    let run = |keep_mb: usize| {
        let f = FastNet::from_state(cfg, &state).unwrap();
        let first = f.forward(&x_big, BnMode::Train).unwrap();
        probe(&first, 5).backward().unwrap();
        f.set_options(FastOptions {
            keep_preactivations_mb: keep_mb,
            ..FastOptions::default()
        });
        let out = f.forward(&x, BnMode::Train).unwrap();
        let g = probe(&out, 5).backward().unwrap();
        let flat = flat_params(&f);
        let mut v = vals(&out.mean);
        v.extend(vals(&out.value));
        v.extend(vals(out.z.as_ref().unwrap()));
        v.extend(vals(out.w.as_ref().unwrap()));
        v.extend(vals(g.get(flat.as_tensor()).unwrap()));
        v.extend(f.running_stats().0);
        v.into_iter().map(f32::to_bits).collect::<Vec<u32>>()
    };
    // None kept, the first two distinct frames (1 MiB at 512 KiB a frame), all of them
    // (fewer in the second step than in the first).
    let none = run(0);
    for keep_mb in [1, 768] {
        assert!(
            run(keep_mb) == none,
            "keeping {keep_mb} MiB changed the step"
        );
    }
}

#[test]
fn batch_one_matches_the_reference_and_one_thread_bit_for_bit() {
    compare(TrackerNetConfig::default(), 1, false, BnMode::Eval, true);
    // On two threads a lone sample's encoder runs in halves and its convolutions in bands
    // of rows (`Split`), or everything on the calling thread (`Inline`), or whichever the
    // tuner picks (`Auto`, both within its first calls): the same sums every way.
    let cfg = TrackerNetConfig::default();
    let f = FastNet::from_state(cfg, &random_state(&cfg, 31)).unwrap();
    let x = obs(&cfg, 1, false, 32);
    let many = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .unwrap();
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let b = one.install(|| f.forward(&x, BnMode::Eval)).unwrap();
    let ways = [LoneSample::Split, LoneSample::Inline];
    for lone in ways.into_iter().chain([LoneSample::Auto; 4]) {
        f.set_options(FastOptions {
            lone_sample: lone,
            ..FastOptions::default()
        });
        let a = many.install(|| f.forward(&x, BnMode::Eval)).unwrap();
        let c = f.forward(&x, BnMode::Eval).unwrap();
        for (a, on) in [(a, "a two-thread pool"), (c, "the calling thread")] {
            for (name, u, v) in [
                ("mean", &a.mean, &b.mean),
                ("value", &a.value, &b.value),
                ("z", a.z.as_ref().unwrap(), b.z.as_ref().unwrap()),
                ("w", a.w.as_ref().unwrap(), b.w.as_ref().unwrap()),
            ] {
                let (u, v) = (vals(u), vals(v));
                assert!(
                    u.iter().zip(&v).all(|(p, q)| p.to_bits() == q.to_bits()),
                    "{name} differs between one thread and {on} ({lone:?})"
                );
            }
        }
    }
}

/// Central differences of the probe loss along random directions in the parameters of one
/// part of the network against the fused backward pass's directional derivative.
fn finite_differences(mode: BnMode, part: &str) {
    let cfg = small();
    let state = random_state(&cfg, 21);
    let f = FastNet::from_state(cfg, &state).unwrap();
    f.set_options(FastOptions {
        share_frames: true,
        cache_frames: false,
        ..FastOptions::default()
    });
    let x = obs(&cfg, 3, true, 5);
    let params = flat_params(&f);
    let theta = vals(params.as_tensor());
    // The probe's value in f64 on the host, so that rounding of the sum does not swamp
    // the difference.
    let coeffs: Vec<Vec<f32>> = {
        let out = f.forward(&x, mode).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        [
            &out.mean,
            &out.value,
            out.z.as_ref().unwrap(),
            out.w.as_ref().unwrap(),
        ]
        .iter()
        .map(|t| {
            (0..t.elem_count())
                .map(|_| rng.random_range(-1.0..1.0f32))
                .collect()
        })
        .collect()
    };
    let host_loss = |out: &NetOutput| -> f64 {
        [
            &out.mean,
            &out.value,
            out.z.as_ref().unwrap(),
            out.w.as_ref().unwrap(),
        ]
        .iter()
        .zip(&coeffs)
        .map(|(t, c)| {
            vals(t)
                .iter()
                .zip(c)
                .map(|(a, b)| *a as f64 * *b as f64)
                .sum::<f64>()
        })
        .sum()
    };
    let loss_at = |p: &[f32]| -> f64 {
        params
            .set(&Tensor::from_slice(p, p.len(), &Device::Cpu).unwrap())
            .unwrap();
        host_loss(&f.forward(&x, mode).unwrap())
    };
    params
        .set(&Tensor::from_slice(&theta, theta.len(), &Device::Cpu).unwrap())
        .unwrap();
    let out = f.forward(&x, mode).unwrap();
    let g = probe(&out, 9).backward().unwrap();
    let grad = vals(g.get(params.as_tensor()).unwrap());
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let in_part: Vec<bool> = (0..theta.len())
        .map(|i| {
            f.layout().slots.iter().any(|s| {
                (s.offset..s.offset + s.len).contains(&i)
                    && (s.name.starts_with("enc.") == (part == "encoder"))
            })
        })
        .collect();
    for trial in 0..4 {
        let v: Vec<f32> = in_part
            .iter()
            .map(|&p| {
                if p {
                    rng.random_range(-1.0..1.0f32)
                } else {
                    0.0
                }
            })
            .collect();
        let analytic: f64 = grad
            .iter()
            .zip(&v)
            .map(|(g, v)| (*g as f64) * (*v as f64))
            .sum();
        // Kinks (ReLU, max-pools) make the central difference's error O(eps), not O(eps^2):
        // with eps 1e-3 it is still ~10% here, at 1e-4 (the f64 probe keeps rounding
        // below that) a few tenths of a percent to ~1.5%.
        let central = |eps: f32| {
            let plus: Vec<f32> = theta.iter().zip(&v).map(|(t, d)| t + eps * d).collect();
            let minus: Vec<f32> = theta.iter().zip(&v).map(|(t, d)| t - eps * d).collect();
            (loss_at(&plus) - loss_at(&minus)) / (2.0 * eps as f64)
        };
        let fd = central(1e-4);
        // Relative to the derivative, or where it is small by cancellation, to the size its
        // terms would sum to with random signs.
        let typical: f64 = grad
            .iter()
            .zip(&v)
            .map(|(g, v)| ((*g as f64) * (*v as f64)).powi(2))
            .sum::<f64>()
            .sqrt();
        let err = (fd - analytic).abs() / analytic.abs().max(typical);
        assert!(
            err < 3e-2,
            "{part} {mode:?} trial {trial}: finite difference {fd} vs backward {analytic}"
        );
    }
}

#[test]
fn the_encoder_backward_matches_finite_differences() {
    finite_differences(BnMode::Eval, "encoder");
    finite_differences(BnMode::Train, "encoder");
}

#[test]
fn the_temporal_backward_matches_finite_differences() {
    finite_differences(BnMode::Eval, "temporal");
    finite_differences(BnMode::Train, "temporal");
}

#[test]
fn checkpoints_round_trip_between_the_engines() {
    let cfg = TrackerNetConfig::default();
    let state = random_state(&cfg, 4);
    let mut f = FastNet::from_state(cfg, &state).unwrap();
    let r = f.to_reference().unwrap();
    let dir = std::env::temp_dir().join(format!("rl-policy-fast-ckpt-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("net.safetensors");
    r.save(&path, 7, 1).unwrap();
    let (g, sidecar) = FastNet::load(&path).unwrap();
    assert_eq!(sidecar.step, 7);
    let x = obs(&cfg, 2, false, 1);
    let a = vals(&f.forward(&x, BnMode::Eval).unwrap().mean);
    let b = vals(&g.forward(&x, BnMode::Eval).unwrap().mean);
    assert_eq!(a, b);
    // A damaged file is a typed error.
    std::fs::write(&path, b"not a safetensors file").unwrap();
    assert!(FastNet::load(&path).is_err());
    // Bad shapes and non-finite values are refused, and the network keeps its weights.
    let mut bad = state.clone();
    bad.insert(
        "fc1.bias".into(),
        Tensor::zeros(3, DType::F32, &Device::Cpu).unwrap(),
    );
    assert!(matches!(f.load_state(&bad), Err(Error::Shape { .. })));
    let mut nan = state;
    nan.insert(
        "fc1.bias".into(),
        Tensor::from_vec(vec![f32::NAN; 128], 128, &Device::Cpu).unwrap(),
    );
    assert!(matches!(f.load_state(&nan), Err(Error::NonFinite(_))));
    let c = vals(&f.forward(&x, BnMode::Eval).unwrap().mean);
    assert_eq!(a, c);
    std::fs::remove_dir_all(&dir).ok();
}

fn updates_stay_finite(n: usize) {
    use rl_policy::train_step::{BenchBatch, adam, bench_step};
    let cfg = TrackerNetConfig::default();
    let f = FastNet::new(cfg, 5).unwrap();
    // Table 1's learning rate.
    let mut opt = adam(&f, 5e-5).unwrap();
    let mut first = None;
    let mut last = 0.0;
    for i in 0..n {
        let batch = BenchBatch::chunked(&cfg, 32, 1, 100 + (i % 8) as u64, &Device::Cpu).unwrap();
        let loss = bench_step(&f, &mut opt, &batch).unwrap();
        assert!(loss.is_finite(), "update {i}: loss {loss}");
        first.get_or_insert(loss);
        last = loss;
    }
    let params = vals(flat_params(&f).as_tensor());
    assert!(params.iter().all(|v| v.is_finite()));
    let (m, v) = f.running_stats();
    assert!(m.iter().chain(&v).all(|x| x.is_finite()));
    // Eight batches seen over and over: the stand-in loss goes down.
    assert!(last < first.unwrap(), "loss {} -> {last}", first.unwrap());
}

#[test]
fn a_hundred_updates_on_minibatches_of_32_stay_finite() {
    updates_stay_finite(100);
}

/// The full figure; `cargo test --release -p rl-policy --test fast -- --ignored`.
#[test]
#[ignore = "about two minutes; run with --ignored"]
fn a_thousand_updates_on_minibatches_of_32_stay_finite() {
    updates_stay_finite(1000);
}

mod properties {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #![proptest_config(ProptestConfig { cases: 8, ..ProptestConfig::default() })]

        /// Any architecture the config accepts: the same outputs and gradients as the
        /// reference, in evaluation mode. Training mode is left to the default architecture's
        /// tests: on some tiny ones (one input channel, 29-pixel frames) Conv1a's bias has a
        /// true gradient of zero (batch norm removes it; central differences give ~1e-3)
        /// that both implementations return as rounding noise of the gradient's own size
        /// (-11.5 and -12.8 in one case), so there is nothing to compare.
        #[test]
        fn the_fast_engine_is_the_reference_for_any_architecture(
            frames in 2usize..4, channels in 1usize..4, image_size in 29usize..40,
            enc in 1usize..6, hid in 1usize..4, tc in 1usize..5, wc in 1usize..3,
            fd in 1usize..10, action_dim in 1usize..5, b in 1usize..4, consecutive in any::<bool>(),
            seed in 0u64..1000,
        ) {
            let train = false;
            let cfg = TrackerNetConfig {
                frames, channels, image_size, encoder_channels: enc, attention_hidden: hid,
                temporal_channels: tc, w_channels: wc, feature_dim: fd, actor_hidden: [5, 4],
                critic_hidden: 3, action_dim, init_log_std: 0.0,
            };
            let mode = if train { BnMode::Train } else { BnMode::Eval };
            compare_seeded(cfg, b, consecutive, mode, true, seed);
        }
    }
}

#[test]
fn the_same_seed_gives_the_same_updates_bit_for_bit() {
    use rl_policy::train_step::{BenchBatch, adam, bench_step};
    let cfg = TrackerNetConfig::default();
    let run = || {
        let f = FastNet::new(cfg, 11).unwrap();
        let mut opt = adam(&f, 5e-5).unwrap();
        for i in 0..3 {
            let batch = BenchBatch::chunked(&cfg, 64, 16, 40 + i, &Device::Cpu).unwrap();
            bench_step(&f, &mut opt, &batch).unwrap();
        }
        let p = vals(flat_params(&f).as_tensor());
        (p, f.running_stats())
    };
    let (a, sa) = run();
    let (b, sb) = run();
    assert!(
        a.iter().zip(&b).all(|(x, y)| x.to_bits() == y.to_bits()),
        "parameters differ"
    );
    assert_eq!(sa, sb);
}
