#![allow(missing_docs)]
//! The reference network in candle: batch-1 and batch-64 inference, and a training step on
//! a minibatch of 64 (the 640-sample step and peak memory: `--example bench_reference`).

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use rl_policy::train_step::{BenchBatch, adam, bench_step};
use rl_policy::*;

fn inference(c: &mut Criterion) {
    let net = TrackerNet::new(TrackerNetConfig::default(), 0, &Device::Cpu).unwrap();
    let mut g = c.benchmark_group("reference_inference");
    g.sample_size(20);
    for b in [1usize, 64] {
        let batch = BenchBatch::random(&net, b, 1, &Device::Cpu).unwrap();
        g.throughput(Throughput::Elements(b as u64));
        g.bench_function(format!("batch_{b}"), |bench| {
            bench.iter(|| net.forward(&batch.obs, BnMode::Eval).unwrap())
        });
    }
    g.finish();
}

fn training(c: &mut Criterion) {
    let net = TrackerNet::new(TrackerNetConfig::default(), 0, &Device::Cpu).unwrap();
    let mut opt = adam(&net, 5e-5).unwrap();
    let batch = BenchBatch::random(&net, 64, 2, &Device::Cpu).unwrap();
    let mut g = c.benchmark_group("reference_train_step");
    g.sample_size(10);
    g.throughput(Throughput::Elements(64));
    g.bench_function("minibatch_64", |bench| {
        bench.iter(|| bench_step(&net, &mut opt, &batch).unwrap())
    });
    g.finish();
}

criterion_group!(benches, inference, training);
criterion_main!(benches);
