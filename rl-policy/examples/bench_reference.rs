//! Times the candle reference network the way `scripts/torch_bench.py` times PyTorch: batch-1 latency, batch-64 throughput, and forward + backward + Adam on a
//! 640-sample minibatch, with the process's peak memory.
//!
//! `cargo run --release -p rl-policy --example bench_reference -- [--train-batch 640] [--reps 3]`

use std::time::Instant;

use rl_policy::train_step::{BenchBatch, adam, bench_step, peak_rss_mb};
use rl_policy::*;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    v[v.len() / 2]
}

fn main() -> Result<()> {
    let args: Vec<String> = std::env::args().collect();
    let arg = |name: &str, default: usize| -> usize {
        args.iter()
            .position(|a| a == name)
            .and_then(|i| args.get(i + 1))
            .and_then(|v| v.parse().ok())
            .unwrap_or(default)
    };
    let train_batch = arg("--train-batch", 640);
    let reps = arg("--reps", 3).max(1);
    let dev = Device::Cpu;
    let net = TrackerNet::new(TrackerNetConfig::default(), 0, &dev)?;
    println!("parameters={}", net.parameter_count());

    let b1 = BenchBatch::random(&net, 1, 1, &dev)?;
    for _ in 0..20 {
        net.forward(&b1.obs, BnMode::Eval)?;
    }
    let t1: Vec<f64> = (0..reps.max(5))
        .map(|_| {
            let t = Instant::now();
            for _ in 0..50 {
                net.forward(&b1.obs, BnMode::Eval).expect("forward");
            }
            t.elapsed().as_secs_f64() / 50.0
        })
        .collect();
    let infer_b1_ms = 1e3 * median(t1);
    println!("infer_b1_ms={infer_b1_ms:.3}");

    let b64 = BenchBatch::random(&net, 64, 2, &dev)?;
    net.forward(&b64.obs, BnMode::Eval)?;
    let t64: Vec<f64> = (0..reps)
        .map(|_| {
            let t = Instant::now();
            net.forward(&b64.obs, BnMode::Eval).expect("forward");
            t.elapsed().as_secs_f64()
        })
        .collect();
    let infer_b64 = 64.0 / median(t64);
    println!("infer_b64_obs_per_s={infer_b64:.1}");
    let mem_before = peak_rss_mb().unwrap_or(f64::NAN);

    let mut opt = adam(&net, 5e-5)?;
    let batch = BenchBatch::random(&net, train_batch, 3, &dev)?;
    bench_step(&net, &mut opt, &batch)?;
    let ts: Vec<f64> = (0..reps)
        .map(|_| {
            let t = Instant::now();
            bench_step(&net, &mut opt, &batch).expect("step");
            t.elapsed().as_secs_f64()
        })
        .collect();
    let train = train_batch as f64 / median(ts);
    let peak = peak_rss_mb().unwrap_or(f64::NAN);
    println!("peak_mem_before_training_mb={mem_before:.0}");
    println!(
        "train_samples_per_s={train:.1} infer_b1_ms={infer_b1_ms:.3} infer_b64_obs_per_s={infer_b64:.1} peak_mem_mb={peak:.0} (minibatch {train_batch})"
    );
    Ok(())
}
