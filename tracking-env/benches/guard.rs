//! The depth guard's cost per step: every pixel of the newest 64x64 depth image put in the
//! world and the nearest obstacle points kept (`DepthGuard::limit`), on a frame of the
//! look-alike split (four people in view or near it).
#![allow(missing_docs)] // criterion_group! generates undocumented items

use std::hint::black_box;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use tracking_env::{DepthGuard, Scenario, TrackingEnv};

fn bench(c: &mut Criterion) {
    let sc = Scenario::shipped("suite-lookalike").unwrap().unwrap();
    let mut env = TrackingEnv::new(sc.clone()).unwrap();
    env.reset(730_000).unwrap();
    for _ in 0..20 {
        env.step(&[0.3, 0.0]).unwrap();
    }
    let guard = DepthGuard::default();
    let mut g = c.benchmark_group("guard");
    g.throughput(Throughput::Elements(1));
    g.bench_function("limit_64x64", |b| {
        b.iter(|| {
            let mut a = [1.0f32, 0.0];
            guard
                .limit(black_box(&env.sensors()), sc.c_fb, &mut a)
                .unwrap();
            black_box(a)
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
