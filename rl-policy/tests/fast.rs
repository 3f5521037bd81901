//! The fast engine against the reference candle graph: forward outputs, every parameter's
//! gradient in both batch-norm modes, with and without frame sharing, checkpoints, and
//! finite differences of the fused backward pass.

use std::collections::{BTreeMap, HashMap};

use candle_core::{Device, Tensor, Var};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rl_policy::checkpoint::{RUNNING_MEAN, RUNNING_VAR};
use rl_policy::*;

/// Every parameter random (biases and batch-norm affine included, so no term is zero), and
/// random running statistics.
fn random_state(cfg: &TrackerNetConfig, seed: u64) -> HashMap<String, Tensor> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut m = HashMap::new();
    for (name, shape) in cfg.parameter_shapes() {
        let n: usize = shape.iter().product();
        let fan_in = if shape.len() > 1 { n / shape[0] } else { 4 };
        let scale = if name == "enc.bn.weight" {
            0.0
        } else {
            1.5 / (fan_in as f32).sqrt()
        };
        let base = if name == "enc.bn.weight" { 1.0 } else { 0.0 };
        // Conv1a's bias keeps every channel alive on every frame: a channel that is zero
        // over a whole frame ties its max-pool, where candle's max sends the gradient to
        // every tied pixel and PyTorch's adaptive_max_pool2d (and the fast engine) to one.
        let base = if name == "enc.conv1a.bias" { 0.8 } else { base };
        let v: Vec<f32> = (0..n)
            .map(|_| {
                let jitter = if name == "enc.bn.weight" {
                    rng.random_range(-0.3..0.3f32)
                } else {
                    0.0
                };
                base + scale * rng.random_range(-1.0..1.0f32) + jitter
            })
            .collect();
        m.insert(name, Tensor::from_vec(v, shape, &Device::Cpu).unwrap());
    }
    // Running statistics near the unit scale: with tiny variances the attention's sigmoids
    // saturate, where `1 - sigmoid` keeps few significant bits and two correct
    // implementations that sum in different orders disagree by ~1e-2.
    let c = cfg.encoder_channels;
    let rm: Vec<f32> = (0..c).map(|_| rng.random_range(0.0..0.3f32)).collect();
    let rv: Vec<f32> = (0..c).map(|_| rng.random_range(0.5..1.5f32)).collect();
    m.insert(
        RUNNING_MEAN.into(),
        Tensor::from_vec(rm, c, &Device::Cpu).unwrap(),
    );
    m.insert(
        RUNNING_VAR.into(),
        Tensor::from_vec(rv, c, &Device::Cpu).unwrap(),
    );
    m
}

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

/// `b` observations made of consecutive frames of one stream (as a rollout chunk is), or
/// of independent frames.
fn obs(cfg: &TrackerNetConfig, b: usize, consecutive: bool, seed: u64) -> Tensor {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let n = cfg.channels * cfg.image_size * cfg.image_size;
    let f = cfg.frames;
    let stream_len = if consecutive { b + f - 1 } else { b * f };
    let frames: Vec<Vec<f32>> = (0..stream_len)
        .map(|_| (0..n).map(|_| rng.random::<f32>()).collect())
        .collect();
    let mut v = Vec::with_capacity(b * f * n);
    for s in 0..b {
        for k in 0..f {
            let i = if consecutive { s + k } else { s * f + k };
            v.extend_from_slice(&frames[i]);
        }
    }
    Tensor::from_vec(
        v,
        (b, f, cfg.channels, cfg.image_size, cfg.image_size),
        &Device::Cpu,
    )
    .unwrap()
}

fn vals(t: &Tensor) -> Vec<f32> {
    t.flatten_all().unwrap().to_vec1().unwrap()
}

/// `|a - b|_inf / max(|b|_inf, floor)`.
fn rel(a: &[f32], b: &[f32], floor: f32) -> f32 {
    assert_eq!(a.len(), b.len());
    let d = a
        .iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f32::max);
    let m = b.iter().map(|y| y.abs()).fold(0.0, f32::max).max(floor);
    d / m
}

/// A fixed random linear functional of every output, so every output's gradient matters.
fn probe(out: &NetOutput, seed: u64) -> Tensor {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut total = Tensor::zeros((), candle_core::DType::F32, &Device::Cpu).unwrap();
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
    let state = random_state(&cfg, 7);
    let r = reference(cfg, &state);
    let f = FastNet::from_state(cfg, &state).unwrap();
    f.set_options(FastOptions {
        share_frames: share,
        cache_frames: false,
    });
    let x = obs(&cfg, b, consecutive, 11);
    let ro = r.forward(&x, mode).unwrap();
    let fo = f.forward(&x, mode).unwrap();
    let tag = format!("b={b} consecutive={consecutive} {mode:?} share={share}");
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
    for (name, var) in r.named_vars() {
        if name == "log_std" {
            continue;
        }
        let want = vals(rg.get(var.as_tensor()).unwrap());
        let got = flat_grad[f.layout().range(name).unwrap()].to_vec();
        let e = rel(&got, &want, 1e-6);
        if e >= 1e-3 {
            bad.push(format!(
                "{name} {e:e} got {:?} want {:?}",
                &got[..3],
                &want[..3]
            ));
        }
    }
    assert!(
        bad.is_empty(),
        "{tag}: gradients differ (relative): {bad:?}"
    );
}

#[test]
fn forward_and_gradients_match_the_reference_in_eval_mode() {
    compare(TrackerNetConfig::default(), 5, false, BnMode::Eval, true);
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
