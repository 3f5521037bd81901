//! Checkpoint averaging (`checkpoint::average`) and the batch-norm re-estimation of the
//! fast engine (`FastNet::estimate_running_stats`, `set_running_stats`).

use std::path::PathBuf;

use candle_core::{DType, Device, Tensor};
use rl_policy::checkpoint::{RUNNING_MEAN, RUNNING_VAR};
use rl_policy::*;

mod common;
use common::*;

struct Dir(PathBuf);

impl Dir {
    fn new(tag: &str) -> Self {
        let d = std::env::temp_dir().join(format!("rl-policy-avg-{tag}-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        Self(d)
    }
}

impl Drop for Dir {
    fn drop(&mut self) {
        std::fs::remove_dir_all(&self.0).ok();
    }
}

/// Saves a network of random weights (seed `seed`) and returns its path.
fn saved(dir: &Dir, cfg: TrackerNetConfig, seed: u64) -> PathBuf {
    let net = FastNet::from_state(cfg, &random_state(&cfg, seed)).unwrap();
    let path = dir.0.join(format!("net-{seed}.safetensors"));
    net.to_reference().unwrap().save(&path, seed, seed).unwrap();
    path
}

#[test]
fn the_average_of_two_checkpoints_is_their_element_wise_mean() {
    let dir = Dir::new("mean");
    let cfg = small();
    let (a, b) = (saved(&dir, cfg, 1), saved(&dir, cfg, 2));
    let (mean, sidecar) = checkpoint::average(&[a.clone(), b.clone()]).unwrap();
    let (ta, tb) = (
        checkpoint::read_tensors(&a, &Device::Cpu).unwrap(),
        checkpoint::read_tensors(&b, &Device::Cpu).unwrap(),
    );
    assert!(mean.contains_key(RUNNING_MEAN) && mean.contains_key(RUNNING_VAR));
    for (name, t) in &mean {
        let (x, y, m) = (vals(&ta[name]), vals(&tb[name]), vals(t));
        for ((x, y), m) in x.iter().zip(&y).zip(&m) {
            assert!(
                (m - (x + y) / 2.0).abs() <= 1e-6 * (1.0 + x.abs() + y.abs()),
                "{name}"
            );
        }
    }
    assert_eq!(sidecar.step, 2, "the last checkpoint's sidecar");
    assert_eq!(sidecar.extra["averaged_from"].as_array().unwrap().len(), 2);
    // One checkpoint averages to itself, bit for bit.
    let (one, _) = checkpoint::average(std::slice::from_ref(&a)).unwrap();
    for (name, t) in &one {
        assert_eq!(vals(t), vals(&ta[name]), "{name}");
    }
}

#[test]
fn averaging_refuses_no_checkpoint_another_architecture_and_a_damaged_file() {
    let dir = Dir::new("refuse");
    let cfg = small();
    let a = saved(&dir, cfg, 1);
    assert!(matches!(checkpoint::average(&[]), Err(Error::Shape { .. })));
    let wider = TrackerNetConfig {
        feature_dim: 9,
        ..cfg
    };
    let c = saved(&dir, wider, 3);
    assert!(matches!(
        checkpoint::average(&[a.clone(), c]),
        Err(Error::Checkpoint { .. })
    ));
    let d = saved(&dir, cfg, 4);
    std::fs::write(&d, b"not a safetensors file").unwrap();
    assert!(checkpoint::average(&[a.clone(), d]).is_err());
    let missing = dir.0.join("missing.safetensors");
    assert!(checkpoint::average(&[a, missing]).is_err());
}

#[test]
fn estimated_statistics_make_evaluation_mode_normalise_as_the_batch_does() {
    let cfg = small();
    let net = FastNet::from_state(cfg, &random_state(&cfg, 5)).unwrap();
    let before = net.running_stats();
    let x = obs(&cfg, 6, false, 9);
    let (mean, var) = net
        .estimate_running_stats(std::slice::from_ref(&x))
        .unwrap();
    assert_eq!(
        net.running_stats(),
        before,
        "the network's own statistics are kept"
    );
    // Two copies of a batch estimate what the batch alone does.
    let (m2, v2) = net.estimate_running_stats(&[x.clone(), x.clone()]).unwrap();
    for (a, b) in mean.iter().chain(&var).zip(m2.iter().chain(&v2)) {
        assert!((a - b).abs() <= 1e-5 * (1.0 + a.abs()));
    }
    // With the batch's statistics as its running ones, evaluation mode gives the training
    // mode's outputs on that batch (to the unbiased variance's factor n / (n - 1)).
    // Compared on the map Z, which batch norm feeds directly.
    let z = |n: &FastNet, mode| vals(&n.forward(&x, mode).unwrap().z.unwrap());
    let train = z(&net, BnMode::Train);
    net.set_running_stats(&mean, &var).unwrap();
    let eval = z(&net, BnMode::Eval);
    let stale = z(
        &FastNet::from_state(cfg, &random_state(&cfg, 5)).unwrap(),
        BnMode::Eval,
    );
    assert!(
        rel(&eval, &train, 1e-3) < 1e-3,
        "{}",
        rel(&eval, &train, 1e-3)
    );
    assert!(
        rel(&stale, &train, 1e-3) > 1e-2,
        "{}",
        rel(&stale, &train, 1e-3)
    );
}

#[test]
fn bad_statistics_are_refused_and_the_old_ones_kept() {
    let cfg = small();
    let net = FastNet::from_state(cfg, &random_state(&cfg, 6)).unwrap();
    let before = net.running_stats();
    let c = cfg.encoder_channels;
    let ok = vec![0.5f32; c];
    assert!(matches!(
        net.set_running_stats(&ok[1..], &ok),
        Err(Error::Shape { .. })
    ));
    let mut nan = ok.clone();
    nan[0] = f32::NAN;
    assert!(matches!(
        net.set_running_stats(&ok, &nan),
        Err(Error::NonFinite(_))
    ));
    let mut negative = ok.clone();
    negative[1] = -1.0;
    assert!(net.set_running_stats(&ok, &negative).is_err());
    assert!(net.estimate_running_stats(&[]).is_err());
    let wrong = Tensor::zeros((2, 3, 3, 8, 8), DType::F32, &Device::Cpu).unwrap();
    assert!(net.estimate_running_stats(&[wrong]).is_err());
    assert_eq!(net.running_stats(), before);
}

mod properties {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #![proptest_config(ProptestConfig { cases: 6, ..ProptestConfig::default() })]

        /// The average lies between its checkpoints, element by element, and does not
        /// depend on their order beyond rounding.
        #[test]
        fn the_average_lies_between_its_checkpoints(s1 in 0u64..500, s2 in 500u64..1000) {
            let dir = Dir::new(&format!("prop-{s1}-{s2}"));
            let cfg = small();
            let (a, b) = (saved(&dir, cfg, s1), saved(&dir, cfg, s2));
            let (ab, _) = checkpoint::average(&[a.clone(), b.clone()]).unwrap();
            let (ba, _) = checkpoint::average(&[b.clone(), a.clone()]).unwrap();
            let ta = checkpoint::read_tensors(&a, &Device::Cpu).unwrap();
            let tb = checkpoint::read_tensors(&b, &Device::Cpu).unwrap();
            for (name, t) in &ab {
                let (x, y, m, n) = (vals(&ta[name]), vals(&tb[name]), vals(t), vals(&ba[name]));
                for i in 0..m.len() {
                    let tol = 1e-6 * (1.0 + x[i].abs() + y[i].abs());
                    prop_assert!(m[i] >= x[i].min(y[i]) - tol && m[i] <= x[i].max(y[i]) + tol);
                    prop_assert!((m[i] - n[i]).abs() <= tol);
                }
            }
        }
    }
}
