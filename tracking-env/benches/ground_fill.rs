//! The ground fill's cost per observation: the three frames of the paper's stack written
//! with their ground painted (`FrameStack::write_rgb` with a `GroundFill`, one colour or
//! each pixel's luma), against the plain stack, on a frame of the occlusion-and-light split.
#![allow(missing_docs)] // criterion_group! generates undocumented items

use std::hint::black_box;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use tracking_env::{FrameStack, GroundFill, GroundPaint, Scenario, TrackingEnv};

fn bench(c: &mut Criterion) {
    let sc = Scenario::shipped("suite-occlusion-light").unwrap().unwrap();
    let mut env = TrackingEnv::new(sc).unwrap();
    env.reset(740_000).unwrap();
    for _ in 0..20 {
        env.step(&[0.3, 0.0]).unwrap();
    }
    let filled = |paint| FrameStack {
        ground: Some(GroundFill {
            paint,
            ..GroundFill::default()
        }),
        ..FrameStack::PAPER
    };
    let mut out = vec![0u8; 3 * env.frame().rgb.len()];
    let mut g = c.benchmark_group("ground_fill");
    g.throughput(Throughput::Elements(1));
    for (name, stack) in [
        ("plain_3x64x64", FrameStack::PAPER),
        ("filled_3x64x64", filled(GroundPaint::Flat)),
        ("luma_3x64x64", filled(GroundPaint::Luminance)),
    ] {
        g.bench_function(name, |b| {
            b.iter(|| {
                stack.write_rgb(black_box(&env.sensors()), &mut out);
                black_box(out[0])
            })
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
