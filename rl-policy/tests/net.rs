//! The reference network: shapes, ranges, the Gaussian head, gradients, checkpoints and
//! batch-norm modes.

use std::collections::BTreeMap;

use candle_core::{D, Device, Tensor};
use rand::SeedableRng;
use rl_policy::checkpoint::{
    RUNNING_MEAN, read_sidecar, read_tensors, sidecar_path, write_tensors,
};
use rl_policy::*;

fn net(seed: u64) -> TrackerNet {
    TrackerNet::new(TrackerNetConfig::default(), seed, &Device::Cpu).unwrap()
}

fn random_obs(b: usize, seed: u64) -> Tensor {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let bytes: Vec<u8> = (0..b * 3 * 64 * 64 * 3)
        .map(|_| rand::Rng::random(&mut rng))
        .collect();
    obs_to_tensor(&bytes, b, (3, 3, 64, 64), &Device::Cpu).unwrap()
}

fn values(t: &Tensor) -> Vec<f32> {
    t.flatten_all().unwrap().to_vec1().unwrap()
}

#[test]
fn the_parameter_count_is_documented() {
    let n = net(0);
    // 356,623 weights (the PyTorch reference's count) + 2 log-std values.
    assert_eq!(n.parameter_count(), 356_625);
    assert_eq!(TrackerNetConfig::default().parameter_count(), 356_625);
    assert_eq!(
        TrackerNetConfig::end_to_end().parameter_count(),
        // Two more outputs of FC2c (64 weights and a bias each) and two more log-stds.
        356_625 + 2 * 64 + 2 + 2
    );
    let names: Vec<&str> = n.named_vars().iter().map(|(k, _)| k.as_str()).collect();
    let mut sorted = names.clone();
    sorted.sort();
    assert_eq!(names, sorted, "variables are in sorted name order");
}

#[test]
fn every_stage_has_its_shape() {
    let n = net(1);
    let obs = random_obs(2, 1);
    assert_eq!(obs.dims(), &[2, 3, 3, 64, 64]);
    let z1 = n
        .encode(&obs.reshape((6, 3, 64, 64)).unwrap(), BnMode::Eval)
        .unwrap();
    assert_eq!(z1.dims(), &[6, 1, 64, 64]);
    let out = n.forward(&obs, BnMode::Eval).unwrap();
    assert_eq!(out.mean.dims(), &[2, 2]);
    assert_eq!(out.value.dims(), &[2]);
    assert_eq!(out.z.as_ref().unwrap().dims(), &[2, 3, 64, 64]);
    assert_eq!(out.w.as_ref().unwrap().dims(), &[2, 16, 12, 12]);
    let e2e = TrackerNet::new(TrackerNetConfig::end_to_end(), 1, &Device::Cpu).unwrap();
    assert_eq!(
        e2e.forward(&obs, BnMode::Eval).unwrap().mean.dims(),
        &[2, 4]
    );
    // A wrong observation shape is a typed error, not a panic.
    let bad = Tensor::zeros((2, 3, 3, 32, 32), DType::F32, &Device::Cpu).unwrap();
    assert!(matches!(
        n.forward(&bad, BnMode::Eval),
        Err(Error::Shape { .. })
    ));
}

#[test]
fn outputs_are_in_range_and_actions_clipped() {
    // A large log-std makes raw samples leave [-1, 1]; the actions must not.
    let cfg = TrackerNetConfig {
        init_log_std: 1.5,
        ..TrackerNetConfig::default()
    };
    let n = TrackerNet::new(cfg, 2, &Device::Cpu).unwrap();
    let obs = random_obs(4, 2);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
    let acted = n.act(&obs, Sampling::Stochastic, &mut rng).unwrap();
    assert!(acted.raw.iter().any(|x| x.abs() > 1.0));
    assert!(acted.actions.iter().all(|x| (-1.0..=1.0).contains(x)));
    for (a, r) in acted.actions.iter().zip(&acted.raw) {
        assert_eq!(*a, r.clamp(-1.0, 1.0));
    }
    let out = &acted.output;
    assert!(values(&out.mean).iter().all(|x| x.abs() < 1.0));
    assert!(
        values(out.w.as_ref().unwrap())
            .iter()
            .all(|x| x.abs() <= 1.0)
    );
    assert!(values(&out.value).iter().all(|x| x.is_finite()));
    let det = n.act(&obs, Sampling::Deterministic, &mut rng).unwrap();
    assert_eq!(det.raw, values(&out.mean));
}

#[test]
fn log_prob_and_entropy_match_the_closed_form() {
    let n = TrackerNet::new(
        TrackerNetConfig {
            init_log_std: -0.7,
            ..TrackerNetConfig::default()
        },
        3,
        &Device::Cpu,
    )
    .unwrap();
    let obs = random_obs(3, 3);
    let actions = [0.3f32, -0.2, 1.4, 0.0, -2.0, 0.9];
    let a = Tensor::from_slice(&actions, (3, 2), &Device::Cpu).unwrap();
    let ev = n.evaluate(&obs, &a, BnMode::Eval).unwrap();
    let mean = values(&ev.output.mean);
    let lp = values(&ev.log_prob);
    let ent = values(&ev.entropy);
    let sigma = (-0.7f64).exp();
    for b in 0..3 {
        let mut want = 0.0;
        for i in 0..2 {
            let z = (actions[b * 2 + i] as f64 - mean[b * 2 + i] as f64) / sigma;
            want += -0.5 * z * z - sigma.ln() - 0.5 * (2.0 * std::f64::consts::PI).ln();
        }
        assert!((lp[b] as f64 - want).abs() < 1e-5, "{} vs {want}", lp[b]);
        let h = 2.0 * (0.5 + 0.5 * (2.0 * std::f64::consts::PI).ln() + sigma.ln());
        assert!((ent[b] as f64 - h).abs() < 1e-5);
    }
    // act's log-probabilities are those of evaluate for the same raw samples.
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(4);
    let acted = n.act(&obs, Sampling::Stochastic, &mut rng).unwrap();
    let raw = Tensor::from_slice(&acted.raw, (3, 2), &Device::Cpu).unwrap();
    let ev = n.evaluate(&obs, &raw, BnMode::Eval).unwrap();
    for (x, y) in values(&ev.log_prob).iter().zip(&acted.log_prob) {
        assert!((x - y).abs() < 1e-5);
    }
}

#[test]
fn every_parameter_receives_a_gradient_from_the_total_loss() {
    let n = net(5);
    let obs = random_obs(4, 5);
    let a = Tensor::from_slice(
        &[0.1f32, -0.3, 0.5, 0.2, -0.9, 0.4, 0.0, 0.7],
        (4, 2),
        &Device::Cpu,
    )
    .unwrap();
    let ev = n.evaluate(&obs, &a, BnMode::Train).unwrap();
    let z = ev.output.z.as_ref().unwrap();
    let w = ev.output.w.as_ref().unwrap();
    // Targets for the auxiliary terms: a square mask and a constant log motion-in-depth.
    let mask = Tensor::zeros((4, 3, 64, 64), DType::F32, &Device::Cpu)
        .unwrap()
        .slice_assign(
            &[0..4, 0..3, 20..40, 25..35],
            &Tensor::ones((4, 3, 20, 10), DType::F32, &Device::Cpu).unwrap(),
        )
        .unwrap();
    let p = candle_nn::ops::sigmoid(z).unwrap();
    let bce = ((&mask * p.log().unwrap()).unwrap()
        + ((1.0 - &mask).unwrap() * (1.0 - &p).unwrap().log().unwrap()).unwrap())
    .unwrap()
    .mean_all()
    .unwrap()
    .neg()
    .unwrap();
    let dep = (w - 0.1).unwrap().sqr().unwrap().mean_all().unwrap();
    let pg = ev.log_prob.mean_all().unwrap().neg().unwrap();
    let vl = ev.value.sqr().unwrap().mean_all().unwrap();
    let ent = ev.entropy.mean_all().unwrap();
    let total = (pg + vl + bce + dep - (ent * 0.01).unwrap()).unwrap();
    let grads = total.backward().unwrap();
    for (name, var) in n.named_vars() {
        let g = grads
            .get(var.as_tensor())
            .unwrap_or_else(|| panic!("no gradient for {name}"));
        let norm: f32 = g.sqr().unwrap().sum_all().unwrap().to_scalar().unwrap();
        assert!(norm > 0.0 && norm.is_finite(), "{name}: |g|^2 = {norm}");
    }
}

#[test]
fn the_same_seed_gives_the_same_network_bit_for_bit() {
    let (a, b, c) = (net(7), net(7), net(8));
    for ((na, va), ((_, vb), (_, vc))) in a
        .named_vars()
        .iter()
        .zip(b.named_vars().iter().zip(c.named_vars()))
    {
        assert_eq!(values(va.as_tensor()), values(vb.as_tensor()), "{na}");
        if !na.ends_with("bias") && na != "log_std" && na != "enc.bn.weight" {
            assert_ne!(values(va.as_tensor()), values(vc.as_tensor()), "{na}");
        }
    }
}

#[test]
fn batch_norm_modes_behave_as_documented() {
    let n = net(9);
    let obs = random_obs(4, 9);
    let frames = obs.reshape((12, 3, 64, 64)).unwrap();
    // Eval mode: each frame's output does not depend on the rest of the batch, and the
    // running statistics do not move.
    let (m0, v0) = n.batch_norm().running_stats();
    let all = n.encode(&frames, BnMode::Eval).unwrap();
    let one = n
        .encode(&frames.narrow(0, 5, 1).unwrap(), BnMode::Eval)
        .unwrap();
    let d = (all.narrow(0, 5, 1).unwrap() - &one)
        .unwrap()
        .abs()
        .unwrap()
        .max_keepdim(D::Minus1)
        .unwrap();
    assert!(values(&d).iter().all(|x| *x < 1e-5));
    assert_eq!(values(&n.batch_norm().running_stats().0), values(&m0));
    // Train mode: the running averages move by momentum 0.1 towards the batch statistics
    // of the post-ReLU features (unbiased variance).
    n.encode(&frames, BnMode::Train).unwrap();
    let (m1, v1) = n.batch_norm().running_stats();
    let conv = n
        .named_vars()
        .iter()
        .find(|(k, _)| k == "enc.conv1a.weight")
        .unwrap()
        .1
        .clone();
    let bias = n
        .named_vars()
        .iter()
        .find(|(k, _)| k == "enc.conv1a.bias")
        .unwrap()
        .1
        .clone();
    let h = frames
        .conv2d(conv.as_tensor(), 1, 1, 1, 1)
        .unwrap()
        .broadcast_add(&bias.as_tensor().reshape((1, 32, 1, 1)).unwrap())
        .unwrap()
        .relu()
        .unwrap();
    let h: Vec<f32> = values(&h.transpose(0, 1).unwrap().contiguous().unwrap());
    let per = h.len() / 32;
    for c in 0..32 {
        let xs = &h[c * per..(c + 1) * per];
        let mean = xs.iter().map(|&x| x as f64).sum::<f64>() / per as f64;
        let var = xs.iter().map(|&x| (x as f64 - mean).powi(2)).sum::<f64>() / (per as f64 - 1.0);
        let want_m = 0.9 * values(&m0)[c] as f64 + 0.1 * mean;
        let want_v = 0.9 * values(&v0)[c] as f64 + 0.1 * var;
        assert!((values(&m1)[c] as f64 - want_m).abs() < 1e-4 * (1.0 + want_m.abs()));
        assert!((values(&v1)[c] as f64 - want_v).abs() < 1e-4 * (1.0 + want_v.abs()));
    }
    // Train mode normalises with the batch: a frame's output depends on its companions.
    let t_all = n.encode(&frames, BnMode::Train).unwrap();
    let t_one = n
        .encode(&frames.narrow(0, 0, 2).unwrap(), BnMode::Train)
        .unwrap();
    let d = (t_all.narrow(0, 0, 2).unwrap() - t_one)
        .unwrap()
        .abs()
        .unwrap()
        .sum_all()
        .unwrap();
    assert!(d.to_scalar::<f32>().unwrap() > 1e-3);
}

fn tmpdir(tag: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("rl-policy-test-{tag}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn save_then_load_gives_identical_outputs() {
    let n = net(11);
    let obs = random_obs(2, 11);
    n.encode(&obs.reshape((6, 3, 64, 64)).unwrap(), BnMode::Train)
        .unwrap(); // move BN stats
    let dir = tmpdir("roundtrip");
    let path = dir.join("model.safetensors");
    n.save(&path, 1234, 11).unwrap();
    let (m, side, rest) = TrackerNet::load(&path, &Device::Cpu).unwrap();
    assert!(rest.is_empty());
    assert_eq!(
        (side.step, side.seed, side.parameter_count),
        (1234, 11, 356_625)
    );
    let (a, b) = (
        n.forward(&obs, BnMode::Eval).unwrap(),
        m.forward(&obs, BnMode::Eval).unwrap(),
    );
    assert_eq!(values(&a.mean), values(&b.mean));
    assert_eq!(values(&a.value), values(&b.value));
    assert_eq!(values(a.z.as_ref().unwrap()), values(b.z.as_ref().unwrap()));
    assert!(TrackerNet::load_expecting(&path, &TrackerNetConfig::default(), &Device::Cpu).is_ok());
    std::fs::remove_dir_all(dir).ok();
}

#[test]
fn damaged_or_mismatched_checkpoints_are_typed_errors() {
    let n = net(12);
    let dir = tmpdir("damaged");
    let path = dir.join("model.safetensors");
    n.save(&path, 0, 12).unwrap();
    let msg = |r: Result<(
        TrackerNet,
        Sidecar,
        std::collections::HashMap<String, Tensor>,
    )>| match r {
        Err(Error::Checkpoint { message, .. }) => message,
        Err(e) => panic!("wrong error kind: {e}"),
        Ok(_) => panic!("loaded a bad checkpoint"),
    };
    // Another architecture.
    let e2e = TrackerNetConfig::end_to_end();
    assert!(msg(TrackerNet::load_expecting(&path, &e2e, &Device::Cpu)).contains("architecture"));
    // A truncated weights file.
    let bytes = std::fs::read(&path).unwrap();
    let cut = dir.join("cut.safetensors");
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
    std::fs::copy(sidecar_path(&path), sidecar_path(&cut)).unwrap();
    assert!(msg(TrackerNet::load(&cut, &Device::Cpu)).contains("safetensors"));
    // A missing tensor.
    let mut t: BTreeMap<String, Tensor> = read_tensors(&path, &Device::Cpu)
        .unwrap()
        .into_iter()
        .collect();
    t.remove("fc1.weight");
    let miss = dir.join("miss.safetensors");
    let side = read_sidecar(&path).unwrap();
    write_tensors(&miss, &t, &side).unwrap();
    assert!(msg(TrackerNet::load(&miss, &Device::Cpu)).contains("fc1.weight"));
    // A wrong shape.
    t.insert(
        RUNNING_MEAN.into(),
        Tensor::zeros(3, DType::F32, &Device::Cpu).unwrap(),
    );
    t.insert(
        "fc1.weight".into(),
        Tensor::zeros((128, 10), DType::F32, &Device::Cpu).unwrap(),
    );
    write_tensors(&miss, &t, &side).unwrap();
    assert!(msg(TrackerNet::load(&miss, &Device::Cpu)).contains("shape"));
    // One flipped bit in a weight (not the header): the digest refuses the file.
    let mut flipped = std::fs::read(&path).unwrap();
    let k = flipped.len() - 5;
    flipped[k] ^= 0x10;
    let bad = dir.join("flipped.safetensors");
    std::fs::write(&bad, &flipped).unwrap();
    std::fs::copy(sidecar_path(&path), sidecar_path(&bad)).unwrap();
    assert!(msg(TrackerNet::load(&bad, &Device::Cpu)).contains("digest mismatch"));
    let side_bytes = std::fs::read(sidecar_path(&path)).unwrap();
    assert!(
        msg(TrackerNet::load_from_bytes(
            &flipped,
            &side_bytes,
            &bad,
            &Device::Cpu
        ))
        .contains("digest mismatch")
    );
    // A sidecar without a digest (from before digests) is refused until one is recorded.
    let mut old = read_sidecar(&path).unwrap();
    old.weights_sha256 = None;
    let legacy = dir.join("legacy.safetensors");
    std::fs::copy(&path, &legacy).unwrap();
    std::fs::write(sidecar_path(&legacy), serde_json::to_vec(&old).unwrap()).unwrap();
    assert!(msg(TrackerNet::load(&legacy, &Device::Cpu)).contains("no content digest"));
    checkpoint::add_digest(&legacy).unwrap();
    assert!(TrackerNet::load(&legacy, &Device::Cpu).is_ok());
    // A corrupt sidecar; a missing file.
    std::fs::write(sidecar_path(&miss), b"{not json").unwrap();
    assert!(msg(TrackerNet::load(&miss, &Device::Cpu)).contains("sidecar"));
    assert!(matches!(
        TrackerNet::load(&dir.join("absent.safetensors"), &Device::Cpu),
        Err(Error::Io { .. })
    ));
    std::fs::remove_dir_all(dir).ok();
}
