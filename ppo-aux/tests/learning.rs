//! PPO with the auxiliary segmentation loss learns the blob task; resumed runs continue
//! exactly; a NaN stops training cleanly.

use candle_core::Device;
use ppo_aux::blob::{BlobEnv, BlobPolicy, evaluate_blob};
use ppo_aux::*;
use rl_policy::Policy;

fn small_config() -> PpoConfig {
    PpoConfig {
        num_steps: 64,
        learning_rate: 3e-3,
        update_epochs: 4,
        minibatch_size: 64,
        checkpoint_every: 4,
        total_iterations: 10,
        max_grad_norm: Some(0.5),
        seed: 3,
        // The blob policy has no W map: a motion-in-depth loss left on would be an error.
        aux_dep: false,
        ..PpoConfig::default()
    }
}

fn tmp(tag: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("ppo-aux-{tag}-{}", std::process::id()));
    std::fs::remove_dir_all(&d).ok();
    d
}

#[test]
fn ppo_with_the_segmentation_loss_improves_the_return() {
    let cfg = small_config();
    let policy = BlobPolicy::new(cfg.seed, &Device::Cpu).unwrap();
    let before = evaluate_blob(&policy, 16, 1000).unwrap();
    let mut trainer = PpoTrainer::new(policy, cfg.clone()).unwrap();
    let mut env = BlobEnv::new(4);
    let dir = tmp("learn");
    let opts = RunOptions {
        out_dir: dir.clone(),
        checkpoint_every: cfg.checkpoint_every,
        total_iterations: cfg.total_iterations,
        progress: false,
    };
    let log = train(&mut trainer, &mut env, &opts, &mut |_| {}).unwrap();
    let after = evaluate_blob(trainer.policy(), 16, 1000).unwrap();
    let seg_first = log[0].seg_loss;
    let seg_last = log.last().unwrap().seg_loss;
    println!("return {before:.2} -> {after:.2}; seg loss {seg_first:.3} -> {seg_last:.3}");
    // The optimum is about 29 (centred after a step or two of 32); doing nothing lets the
    // square drift out (about 12).
    assert!(after > before + 10.0, "return {before:.2} -> {after:.2}");
    assert!(
        seg_last < 0.5 * seg_first,
        "seg loss {seg_first} -> {seg_last}"
    );
    // The run wrote its metrics and checkpoints.
    let lines = metrics::read_jsonl(&dir.join("metrics.jsonl")).unwrap();
    assert_eq!(lines.len(), 10);
    assert!(dir.join("metrics.csv").exists());
    assert!(run::checkpoint_path(&dir, 10).exists());
    std::fs::remove_dir_all(dir).ok();
}

#[test]
fn a_resumed_run_continues_exactly_as_an_uninterrupted_one() {
    let cfg = PpoConfig {
        total_iterations: 8,
        chunk_len: 4,
        ..small_config()
    };
    let opts = |dir: &std::path::Path, total| RunOptions {
        out_dir: dir.to_path_buf(),
        checkpoint_every: cfg.checkpoint_every,
        total_iterations: total,
        progress: false,
    };
    // Uninterrupted: 8 iterations.
    let d1 = tmp("straight");
    let mut t1 = PpoTrainer::new(BlobPolicy::new(1, &Device::Cpu).unwrap(), cfg.clone()).unwrap();
    let full = train(&mut t1, &mut BlobEnv::new(2), &opts(&d1, 8), &mut |_| {}).unwrap();
    // Interrupted after 4, resumed from the checkpoint in a fresh trainer and environment.
    let d2 = tmp("resumed");
    let mut t2 = PpoTrainer::new(BlobPolicy::new(1, &Device::Cpu).unwrap(), cfg.clone()).unwrap();
    train(&mut t2, &mut BlobEnv::new(2), &opts(&d2, 4), &mut |_| {}).unwrap();
    let ckpt = run::latest_checkpoint(&d2).unwrap();
    let mut t3 = PpoTrainer::resume(BlobPolicy::new(99, &Device::Cpu).unwrap(), &ckpt).unwrap();
    assert_eq!(t3.iteration(), 4);
    let rest = train(&mut t3, &mut BlobEnv::new(2), &opts(&d2, 8), &mut |_| {}).unwrap();
    for (a, b) in full[4..].iter().zip(&rest) {
        assert_eq!(a.policy_loss, b.policy_loss, "iteration {}", a.iteration);
        assert_eq!(a.value_loss, b.value_loss);
        assert_eq!(a.seg_loss, b.seg_loss);
        assert_eq!(a.episodic_return, b.episodic_return);
    }
    for ((n, a), (_, b)) in t1
        .policy()
        .named_vars()
        .iter()
        .zip(t3.policy().named_vars())
    {
        let (a, b): (Vec<f32>, Vec<f32>) = (
            a.as_tensor().flatten_all().unwrap().to_vec1().unwrap(),
            b.as_tensor().flatten_all().unwrap().to_vec1().unwrap(),
        );
        assert_eq!(a, b, "{n} differs after resume");
    }
    // A damaged checkpoint is a typed error.
    std::fs::write(&ckpt, b"garbage").unwrap();
    assert!(PpoTrainer::resume(BlobPolicy::new(1, &Device::Cpu).unwrap(), &ckpt).is_err());
    std::fs::remove_dir_all(d1).ok();
    std::fs::remove_dir_all(d2).ok();
}

#[test]
fn a_nan_loss_stops_training_and_keeps_the_last_good_checkpoint() {
    let cfg = PpoConfig {
        total_iterations: 4,
        checkpoint_every: 1,
        ..small_config()
    };
    let dir = tmp("nan");
    let opts = RunOptions {
        out_dir: dir.clone(),
        checkpoint_every: 1,
        total_iterations: 4,
        progress: false,
    };
    let policy = BlobPolicy::new(1, &Device::Cpu).unwrap();
    let mut t = PpoTrainer::new(policy, cfg).unwrap();
    train(
        &mut t,
        &mut BlobEnv::new(2),
        &RunOptions {
            total_iterations: 1,
            ..opts.clone()
        },
        &mut |_| {},
    )
    .unwrap();
    // Poison a weight: the next update's loss is NaN.
    let (_, w) = t
        .policy()
        .named_vars()
        .iter()
        .find(|(n, _)| n == "value.weight")
        .unwrap();
    let poisoned = (w.as_tensor() * f64::NAN).unwrap();
    w.set(&poisoned).unwrap();
    let err = train(&mut t, &mut BlobEnv::new(2), &opts, &mut |_| {}).unwrap_err();
    assert!(
        matches!(err, Error::NonFinite { .. } | Error::Policy(_)),
        "{err}"
    );
    // Only the first (good) checkpoint is on disk, and it loads.
    let last = run::latest_checkpoint(&dir).unwrap();
    assert!(
        last.ends_with("iter-000001.safetensors"),
        "{}",
        last.display()
    );
    assert!(PpoTrainer::resume(BlobPolicy::new(1, &Device::Cpu).unwrap(), &last).is_ok());
    std::fs::remove_dir_all(dir).ok();
}

#[test]
fn configs_parse_reject_unknown_keys_and_bad_values() {
    let c = PpoConfig::from_toml_str("num_steps = 128\nchunk_len = 8\n").unwrap();
    assert_eq!((c.num_steps, c.chunk_len, c.minibatch_size), (128, 8, 640));
    assert!(matches!(
        PpoConfig::from_toml_str("num_step = 128"),
        Err(Error::Config(_))
    ));
    assert!(matches!(
        PpoConfig::from_toml_str("gamma = 1.5"),
        Err(Error::InvalidConfig { field: "gamma", .. })
    ));
    assert!(matches!(
        PpoConfig::from_toml_str("chunk_len = 3"),
        Err(Error::InvalidConfig {
            field: "chunk_len",
            ..
        })
    ));
    // The defaults are Table 1's.
    let d = PpoConfig::default();
    assert_eq!(
        (d.num_steps, d.update_epochs, d.minibatch_size),
        (2048, 2, 640)
    );
    assert_eq!((d.gamma, d.gae_lambda, d.clip_coef), (0.99, 0.98, 0.2));
    assert_eq!((d.learning_rate, d.seg_coef, d.dep_coef), (5e-5, 1.0, 0.05));
}
