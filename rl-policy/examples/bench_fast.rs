//! Times [`FastNet`], the fused CPU engine, on the figures of the PyTorch bench
//! (`rl-policy/scripts/torch_bench.py`, run by `scripts/compare_torch.sh`), with and
//! without frame sharing.
//!
//! `cargo run --release -p rl-policy --example bench_fast -- [--train-batch 640]
//! [--chunk-len 32] [--envs 16] [--reps 5] [--torch-json FILE]... [--b1-only | --rollout-only
//! | --train-only | --conv4b-ab]`
//!
//! - batch-1 inference: one 3-frame observation, nothing cached (every frame encoded), and
//!   again with the rollout cache (one new frame per call), on rayon's pool (as many
//!   threads as the PyTorch bench's `--threads`: the ratio's figure, with the engine's
//!   default `LoneSample::Auto`), again there with each of the two ways it picks from
//!   fixed (`Split`, `Inline`), and on one core;
//! - rollout inference: `--envs` streams stepped together, one new frame each per step,
//!   on rayon's pool (all cores), with and without the cache;
//! - the training step: forward + backward + Adam on the stand-in loss of the PyTorch
//!   bench, minibatch `--train-batch`, made of runs of `--chunk-len` consecutive steps
//!   (frames shared) and of independent observations (nothing shared: PyTorch's work);
//! - the process's peak resident memory after all of it;
//! - with `--conv4b-ab`, only the cached rollout with Conv4b in the frequency domain and
//!   direct (`FastOptions::spectral_conv4b`), in alternating rounds, and the median of
//!   the rounds' ratios.
//!
//! With `--torch-json` (files written by `scripts/torch_bench.py`, run just before on the
//! same machine) it prints the ratios, and when one of them is torch.compile's the last
//! line is `train_unshared_ratio=.. train_shared_samples_per_s=.. infer_b1_ratio=..
//! rollout_ratio=.. peak_mem_mb=..` (ratios against torch.compile); otherwise
//! `train_samples_per_s=.. infer_b1_ms=.. rollout_obs_per_s=.. peak_mem_mb=..`.

use std::time::Instant;

use rand::{Rng, SeedableRng};
use rl_policy::train_step::{BenchBatch, adam, bench_step, peak_rss_mb};
use rl_policy::*;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    v[v.len() / 2]
}

struct Args(Vec<String>);

impl Args {
    fn usize(&self, name: &str, default: usize) -> usize {
        self.0
            .iter()
            .position(|a| a == name)
            .and_then(|i| self.0.get(i + 1))
            .and_then(|v| v.parse().ok())
            .unwrap_or(default)
    }
    fn has(&self, name: &str) -> bool {
        self.0.iter().any(|a| a == name)
    }
    fn all(&self, name: &str) -> Vec<String> {
        self.0
            .windows(2)
            .filter(|w| w[0] == name)
            .map(|w| w[1].clone())
            .collect()
    }
}

/// `envs` frame streams: `frames` random frames each, advanced one frame per step.
struct Streams {
    per: usize,
    f: usize,
    envs: usize,
    pool: Vec<f32>,
    t: usize,
}

impl Streams {
    fn new(cfg: &TrackerNetConfig, envs: usize, seed: u64) -> Self {
        let per = cfg.channels * cfg.image_size * cfg.image_size;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        // 64 distinct frames per stream, cycled.
        let pool = (0..envs * 64 * per).map(|_| rng.random::<f32>()).collect();
        Self {
            per,
            f: cfg.frames,
            envs,
            pool,
            t: 0,
        }
    }

    fn next(&mut self, cfg: &TrackerNetConfig) -> Result<Tensor> {
        self.t += 1;
        let mut v = Vec::with_capacity(self.envs * self.f * self.per);
        for e in 0..self.envs {
            for k in 0..self.f {
                let i = (self.t + k) % 64;
                let start = (e * 64 + i) * self.per;
                v.extend_from_slice(&self.pool[start..start + self.per]);
            }
        }
        let s = cfg.image_size;
        Ok(Tensor::from_vec(
            v,
            (self.envs, self.f, cfg.channels, s, s),
            &Device::Cpu,
        )?)
    }
}

fn main() -> Result<()> {
    let args = Args(std::env::args().collect());
    let train_batch = args.usize("--train-batch", 640);
    let chunk_len = args.usize("--chunk-len", 32);
    let envs = args.usize("--envs", 16);
    let reps = args.usize("--reps", 5).max(1);
    let cfg = TrackerNetConfig::default();
    let net = FastNet::new(cfg, 0)?;
    println!(
        "parameters={} threads={} avx512f={}",
        net.parameter_count(),
        rayon::current_num_threads(),
        std::is_x86_feature_detected!("avx512f")
    );
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);

    if args.has("--conv4b-ab") {
        // Conv4b in the frequency domain against the direct convolution, in alternating
        // rounds of the cached rollout: the machine's drift cancels in each round's ratio.
        let mut s = Streams::new(&cfg, envs, 3);
        let steps = 40;
        let xs: Vec<Tensor> = (0..steps).map(|_| s.next(&cfg)).collect::<Result<_>>()?;
        let (mut spec, mut direct, mut gain) = (Vec::new(), Vec::new(), Vec::new());
        for _ in 0..reps {
            let mut secs = [0f64; 2];
            for (k, on) in [true, false].into_iter().enumerate() {
                net.set_options(FastOptions {
                    spectral_conv4b: on,
                    ..FastOptions::default()
                });
                net.act(&xs[0], Sampling::Stochastic, &mut rng)?;
                let t = Instant::now();
                for x in &xs {
                    net.act(x, Sampling::Stochastic, &mut rng)?;
                }
                secs[k] = t.elapsed().as_secs_f64();
            }
            spec.push((steps * envs) as f64 / secs[0]);
            direct.push((steps * envs) as f64 / secs[1]);
            gain.push(secs[1] / secs[0]);
        }
        net.set_options(FastOptions::default());
        println!(
            "rollout_spectral_obs_per_s={:.0} rollout_direct_obs_per_s={:.0} spectral_gain={:.3} (medians of {reps} alternating rounds; gain: per-round ratio)",
            median(spec),
            median(direct),
            median(gain)
        );
        return Ok(());
    }

    // The training step.
    let train = |chunk: usize| -> Result<f64> {
        let mut opt = adam(&net, 5e-5)?;
        let batch = BenchBatch::chunked(&cfg, train_batch, chunk, 3, &Device::Cpu)?;
        bench_step(&net, &mut opt, &batch)?;
        let mut ts = Vec::new();
        for _ in 0..reps {
            let t = Instant::now();
            bench_step(&net, &mut opt, &batch)?;
            ts.push(t.elapsed().as_secs_f64());
        }
        Ok(train_batch as f64 / median(ts))
    };
    if args.has("--train-only") {
        println!("train_unshared_samples_per_s={:.1}", train(1)?);
        return Ok(());
    }

    // A one-thread pool, for the one-core figures.
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .map_err(|e| Error::Shape {
            what: "thread pool",
            expected: "one thread".into(),
            got: e.to_string(),
        })?;
    // Batch-1 inference on rayon's pool (the threads PyTorch is given), then on one core.
    // `lone`: FastOptions::lone_sample (`Auto` by default, the ratio's figure); the fixed
    // ways are timed on rayon's pool too.
    let b1 = |lone: LoneSample| -> Result<(f64, f64)> {
        net.set_options(FastOptions {
            share_frames: true,
            cache_frames: false,
            lone_sample: lone,
            ..FastOptions::default()
        });
        let x = BenchBatch::random(&net.to_reference()?, 1, 1, &Device::Cpu)?.obs;
        for _ in 0..20 {
            net.forward(&x, BnMode::Eval)?;
        }
        let mut t1 = Vec::new();
        for _ in 0..reps {
            let t = Instant::now();
            for _ in 0..100 {
                net.forward(&x, BnMode::Eval)?;
            }
            t1.push(t.elapsed().as_secs_f64() / 100.0);
        }
        net.set_options(FastOptions {
            lone_sample: lone,
            ..FastOptions::default()
        });
        let mut s = Streams::new(&cfg, 1, 2);
        let xs: Vec<Tensor> = (0..100).map(|_| s.next(&cfg)).collect::<Result<_>>()?;
        let mut t2 = Vec::new();
        for _ in 0..reps {
            let t = Instant::now();
            for x in &xs {
                net.forward(x, BnMode::Eval)?;
            }
            t2.push(t.elapsed().as_secs_f64() / xs.len() as f64);
        }
        net.set_options(FastOptions::default());
        Ok((1e3 * median(t1), 1e3 * median(t2)))
    };
    let (infer_b1_ms, infer_b1_cached_ms) = b1(LoneSample::Auto)?;
    let (split_ms, split_cached_ms) = b1(LoneSample::Split)?;
    let (inline_ms, inline_cached_ms) = b1(LoneSample::Inline)?;
    let (infer_b1_1core_ms, infer_b1_1core_cached_ms) = one.install(|| b1(LoneSample::Auto))?;
    println!(
        "infer_b1_ms={infer_b1_ms:.3} infer_b1_cached_ms={infer_b1_cached_ms:.3} ({} threads, lone_sample auto) infer_b1_1core_ms={infer_b1_1core_ms:.3} infer_b1_1core_cached_ms={infer_b1_1core_cached_ms:.3} (all 3 frames encoded; cached: one new frame per call)",
        rayon::current_num_threads()
    );
    println!(
        "lone_sample: split {split_ms:.3} ms ({split_cached_ms:.3} cached), inline {inline_ms:.3} ms ({inline_cached_ms:.3} cached)"
    );

    // Rollout inference: envs streams, stochastic actions.
    let mut rollout = |cache: bool| -> Result<f64> {
        net.set_options(FastOptions {
            share_frames: true,
            cache_frames: cache,
            ..FastOptions::default()
        });
        let mut s = Streams::new(&cfg, envs, 3);
        let steps = 40;
        let xs: Vec<Tensor> = (0..steps).map(|_| s.next(&cfg)).collect::<Result<_>>()?;
        net.act(&xs[0], Sampling::Stochastic, &mut rng)?;
        let mut r = Vec::new();
        for _ in 0..reps.min(3) {
            let t = Instant::now();
            for x in &xs {
                net.act(x, Sampling::Stochastic, &mut rng)?;
            }
            r.push((steps * envs) as f64 / t.elapsed().as_secs_f64());
        }
        Ok(median(r))
    };
    if args.has("--b1-only") {
        return Ok(());
    }
    let rollout_cached = rollout(true)?;
    if args.has("--rollout-only") {
        println!("rollout_obs_per_s={rollout_cached:.0}");
        return Ok(());
    }
    let rollout_plain = rollout(false)?;
    net.set_options(FastOptions::default());
    println!(
        "rollout_obs_per_s={rollout_cached:.0} (frame cache, {envs} envs) rollout_uncached_obs_per_s={rollout_plain:.0}"
    );

    let train_shared = train(chunk_len)?;
    let train_plain = train(1)?;
    let peak = peak_rss_mb().unwrap_or(f64::NAN);
    println!(
        "train_unshared_samples_per_s={train_plain:.1} (independent observations) train_samples_per_s={train_shared:.1} (runs of {chunk_len} steps) minibatch={train_batch}"
    );
    // The same rates as arithmetic (direct-convolution FLOPs, `Flops`): against the
    // machine's FMA peak (`examples/fma_peak.rs`).
    let fl = cfg.flops();
    let f = cfg.frames as f64;
    let shared = (chunk_len as f64 + f - 1.0) / chunk_len as f64;
    let gf = |rate: f64, flops: f64| rate * flops / 1e9;
    println!(
        "gflops: rollout {:.1} ({:.1} MFLOP/obs, 1 new frame) uncached {:.1} ({:.1} MFLOP/obs); train {:.1} ({:.1} MFLOP/sample, {shared:.3} frames) unshared {:.1} ({:.1} MFLOP/sample)",
        gf(rollout_cached, fl.forward(1.0)),
        fl.forward(1.0) / 1e6,
        gf(rollout_plain, fl.forward(f)),
        fl.forward(f) / 1e6,
        gf(train_shared, fl.training(shared)),
        fl.training(shared) / 1e6,
        gf(train_plain, fl.training(f)),
        fl.training(f) / 1e6,
    );

    // (a, c, d) against torch.compile, for the last line.
    let mut compiled: Option<(f64, f64, f64)> = None;
    for path in args.all("--torch-json") {
        let text = std::fs::read_to_string(&path).map_err(|e| Error::Io {
            path: path.clone(),
            source: e,
        })?;
        let v: serde_json::Value = serde_json::from_str(&text).map_err(|e| Error::Checkpoint {
            path: path.clone(),
            message: e.to_string(),
        })?;
        let key = format!("train_b{train_batch}");
        let t_train = v[&key]["items_per_s_median"]
            .as_f64()
            .or_else(|| v[&key]["median_s"].as_f64().map(|s| train_batch as f64 / s));
        let t_b1 = v["infer_b1"]["latency_ms_median"].as_f64();
        let t_b64 = v["infer_b64"]["median_s"].as_f64().map(|s| 64.0 / s);
        let label = format!(
            "torch{}{}",
            if v["compile"].as_bool() == Some(true) {
                "-compile"
            } else {
                "-eager"
            },
            v["threads"]
                .as_u64()
                .map(|t| format!("-{t}t"))
                .unwrap_or_default()
        );
        if let (Some(tt), Some(tb), Some(t64)) = (t_train, t_b1, t_b64) {
            if v["compile"].as_bool() == Some(true) {
                compiled = Some((train_plain / tt, tb / infer_b1_ms, rollout_cached / t64));
            }
            println!(
                "{label}: train {tt:.1} samples/s (ours/theirs {:.2}x shared, {:.2}x unshared), infer_b1 {tb:.3} ms (theirs/ours {:.2}x, {:.2}x against our one core), b64 {t64:.0} obs/s (our rollout {:.2}x)",
                train_shared / tt,
                train_plain / tt,
                tb / infer_b1_ms,
                tb / infer_b1_1core_ms,
                rollout_cached / t64
            );
        } else {
            println!("{label}: {path} lacks the expected fields");
        }
    }
    match compiled {
        // a = train, independent samples, ours / torch.compile; c = torch.compile batch-1
        // ms / ours; d = our rollout obs/s with its cache / torch.compile batch-64 obs/s.
        Some((a, c, d)) => println!(
            "train_unshared_ratio={a:.2} train_shared_samples_per_s={train_shared:.1} infer_b1_ratio={c:.2} rollout_ratio={d:.2} peak_mem_mb={peak:.0}"
        ),
        None => println!(
            "train_samples_per_s={train_shared:.1} infer_b1_ms={infer_b1_ms:.3} rollout_obs_per_s={rollout_cached:.0} peak_mem_mb={peak:.0}"
        ),
    }
    Ok(())
}
