#![allow(missing_docs)]
//! The trainer's own cost: GAE over a Table 1 rollout (2 actors x 2048 steps), and one
//! full iteration (rollout + update) of the blob task. The paper network's iteration is
//! `tracking-bench bench-iteration`.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use ppo_aux::blob::{BlobEnv, BlobPolicy};
use ppo_aux::gae::gae;
use ppo_aux::{PpoConfig, PpoTrainer, Trainer};

fn gae_bench(c: &mut Criterion) {
    let n = 2048;
    let rewards: Vec<f32> = (0..n).map(|i| (i as f32 * 0.37).sin()).collect();
    let values: Vec<f32> = (0..n).map(|i| (i as f32 * 0.11).cos()).collect();
    let next: Vec<f32> = values
        .iter()
        .skip(1)
        .chain([0.0f32].iter())
        .copied()
        .collect();
    let ended: Vec<bool> = (0..n).map(|i| i % 300 == 299).collect();
    let mut g = c.benchmark_group("gae");
    g.throughput(Throughput::Elements(2 * n as u64));
    g.bench_function("2x2048_steps", |b| {
        b.iter(|| {
            for _ in 0..2 {
                std::hint::black_box(gae(&rewards, &values, &next, &ended, &ended, 0.99, 0.98));
            }
        })
    });
    g.finish();
}

fn blob_iteration(c: &mut Criterion) {
    let cfg = PpoConfig {
        num_steps: 64,
        minibatch_size: 64,
        update_epochs: 2,
        aux_dep: false,
        ..PpoConfig::default()
    };
    let policy = BlobPolicy::new(0, &candle_core::Device::Cpu).unwrap();
    let mut t = PpoTrainer::new(policy, cfg).unwrap();
    let mut env = BlobEnv::new(4);
    let mut g = c.benchmark_group("blob_iteration");
    g.sample_size(10);
    g.throughput(Throughput::Elements(256));
    g.bench_function("4x64_steps_2_epochs", |b| {
        b.iter(|| t.iterate(&mut env).unwrap())
    });
    g.finish();
}

criterion_group!(benches, gae_bench, blob_iteration);
criterion_main!(benches);
