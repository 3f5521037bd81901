#![allow(missing_docs)]
//! The fast engine: batch-1 inference with and without the rollout frame cache, a batch of
//! 16 rollout observations (with Conv4b in the frequency domain, the default, and direct),
//! and a training step on 64 samples in runs of 32 steps and on
//! 64 consecutive steps in shuffled order (a plain shuffle's overlapping stacks, grouped by
//! content; the 640-sample figures, with PyTorch's beside them: `--example bench_fast`).

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use rl_policy::train_step::{BenchBatch, adam, bench_step};
use rl_policy::*;

fn inference(c: &mut Criterion) {
    let cfg = TrackerNetConfig::default();
    let net = FastNet::new(cfg, 0).unwrap();
    let mut g = c.benchmark_group("fast_inference");
    g.sample_size(30);
    let one = BenchBatch::chunked(&cfg, 1, 1, 1, &Device::Cpu).unwrap();
    g.throughput(Throughput::Elements(1));
    net.set_options(FastOptions {
        share_frames: true,
        cache_frames: false,
        ..FastOptions::default()
    });
    g.bench_function("batch_1_uncached", |b| {
        b.iter(|| net.forward(&one.obs, BnMode::Eval).unwrap())
    });
    // Sixteen streams advanced one frame per call: the cache serves two frames of three.
    net.set_options(FastOptions::default());
    let stream = BenchBatch::chunked(&cfg, 64, 64, 2, &Device::Cpu).unwrap();
    let steps: Vec<Tensor> = (0..48)
        .map(|t| stream.obs.narrow(0, t, 16).unwrap().contiguous().unwrap())
        .collect();
    g.throughput(Throughput::Elements(16));
    let mut t = 0;
    g.bench_function("batch_16_rollout_cached", |b| {
        b.iter(|| {
            t = (t + 1) % steps.len();
            net.forward(&steps[t], BnMode::Eval).unwrap()
        })
    });
    // The same calls with Conv4b's direct convolution (the frequency domain's gain beside).
    net.set_options(FastOptions {
        spectral_conv4b: false,
        ..FastOptions::default()
    });
    g.bench_function("batch_16_rollout_cached_direct_conv4b", |b| {
        b.iter(|| {
            t = (t + 1) % steps.len();
            net.forward(&steps[t], BnMode::Eval).unwrap()
        })
    });
    g.finish();
}

fn training(c: &mut Criterion) {
    let cfg = TrackerNetConfig::default();
    let net = FastNet::new(cfg, 0).unwrap();
    let mut opt = adam(&net, 5e-5).unwrap();
    let batch = BenchBatch::chunked(&cfg, 64, 32, 2, &Device::Cpu).unwrap();
    let mut g = c.benchmark_group("fast_train_step");
    g.sample_size(10);
    g.throughput(Throughput::Elements(64));
    g.bench_function("minibatch_64_runs_of_32", |b| {
        b.iter(|| bench_step(&net, &mut opt, &batch).unwrap())
    });
    // The same steps in a fixed shuffled order: no two neighbours in the batch are
    // neighbours in time, so only the content hash finds the shared frames.
    let order: Vec<u32> = (0..64u32).map(|i| (i * 37) % 64).collect();
    let idx = Tensor::from_vec(order, 64, &Device::Cpu).unwrap();
    let consecutive = BenchBatch::chunked(&cfg, 64, 64, 3, &Device::Cpu).unwrap();
    let shuffled = BenchBatch {
        obs: consecutive.obs.index_select(&idx, 0).unwrap(),
        ..consecutive
    };
    g.bench_function("minibatch_64_shuffled_steps", |b| {
        b.iter(|| bench_step(&net, &mut opt, &shuffled).unwrap())
    });
    g.finish();
}

criterion_group!(benches, inference, training);
criterion_main!(benches);
