//! One RK4 substep of the Crazyflie and Hummingbird presets, in substeps/s.
#![allow(missing_docs)] // criterion_group! generates undocumented items

use std::hint::black_box;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use quad_dynamics::prelude::*;

fn bench_substep(c: &mut Criterion) {
    let mut g = c.benchmark_group("rk4_substep");
    g.throughput(Throughput::Elements(1));
    for (name, aero) in [
        ("crazyflie", false),
        ("crazyflie_aero", true),
        ("hummingbird_aero", true),
    ] {
        let params = if name.starts_with("crazyflie") {
            QuadParams::crazyflie()
        } else {
            QuadParams::hummingbird()
        };
        let config = SimConfig {
            aero,
            ..SimConfig::default()
        };
        let mut quad = Quadrotor::new(params.clone(), config).unwrap();
        quad.reset(State::hover(&params, Vec3::new(0.0, 0.0, 100.0)))
            .unwrap();
        // A slightly asymmetric command so that every term of the model is exercised.
        let w = params.hover_rotor_speed();
        let cmd = [w * 1.001, w * 0.999, w * 1.0005, w * 0.9995];
        g.bench_function(name, |b| {
            b.iter(|| quad.substep(black_box(&cmd), black_box(0.002)))
        });
    }
    g.finish();
}

criterion_group!(benches, bench_substep);
criterion_main!(benches);
