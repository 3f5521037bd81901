//! One walker step (speed draw, colours, arc-length lookup, spline evaluation and the posed
//! body), in steps/s.
#![allow(missing_docs)] // criterion_group! generates undocumented items

use std::hint::black_box;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use std::time::{Duration, Instant};

use target_walker::{TargetMotion, Walker, WalkerConfig};

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("walker");
    g.throughput(Throughput::Elements(1));
    // One step: the paper's randomisation (speed and colours redrawn), arc-length lookup,
    // spline evaluation and the posed body. Resets between episodes are not timed.
    let mut w = Walker::new(WalkerConfig::default()).unwrap();
    let mut seed = 0;
    g.bench_function("step", |b| {
        b.iter_custom(|iters| {
            let mut total = Duration::ZERO;
            let mut done = 0;
            while done < iters {
                if w.finished() {
                    seed += 1;
                    w.reset(seed).unwrap();
                }
                let start = Instant::now();
                while done < iters && !w.finished() {
                    w.step(black_box(0.05)).unwrap();
                    black_box(w.state().parts[0]);
                    done += 1;
                }
                total += start.elapsed();
            }
            total
        })
    });
    // One reset: a new random 10 m path and its arc-length table.
    let mut w = Walker::new(WalkerConfig::default()).unwrap();
    g.bench_function("reset_random_path", |b| {
        b.iter(|| {
            seed += 1;
            w.reset(black_box(seed)).unwrap();
        })
    });
    // Whole episodes of the paper's training target, per step (resets amortised).
    let mut w = Walker::new(WalkerConfig::default()).unwrap();
    g.bench_function("step_with_resets_amortised", |b| {
        b.iter(|| {
            if w.finished() {
                seed += 1;
                w.reset(seed).unwrap();
            }
            w.step(black_box(0.05)).unwrap();
            black_box(w.state().parts[0]);
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
