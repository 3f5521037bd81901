//! One update of the cascaded controller (estimate + setpoint -> rotor speeds), in updates/s.
#![allow(missing_docs)] // criterion_group! generates undocumented items

use std::hint::black_box;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use quad_dynamics::prelude::*;
use quad_pid::{CascadedController, Controller, Pid, PidGains, Setpoint, StateEstimate};

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("controller");
    g.throughput(Throughput::Elements(1));
    let params = QuadParams::hummingbird();
    // Estimates recorded from a real closed-loop flight (forward speed and yaw-rate steps),
    // replayed in order so that integrators and the mixer see realistic signals; the
    // controller is reset at the start of each pass.
    let sp = Setpoint::new(0.8, 0.1);
    let mut quad = Quadrotor::hovering(params.clone(), Vec3::new(0.0, 0.0, 2.0)).unwrap();
    let mut ctrl = CascadedController::new(&params).unwrap();
    let mut estimates = Vec::with_capacity(2000);
    for i in 0..2000 {
        let est = StateEstimate::from_state(quad.state());
        estimates.push(est);
        let sp_i = if i < 500 { Setpoint::default() } else { sp };
        let cmd = ctrl.update(&est, &sp_i, 0.002).unwrap();
        quad.step(&cmd, 0.002).unwrap();
    }
    ctrl.reset();
    let mut k = 0;
    g.bench_function("cascaded_update", |b| {
        b.iter(|| {
            if k == estimates.len() {
                k = 0;
                ctrl.reset();
            }
            let cmd = ctrl
                .update(black_box(&estimates[k]), black_box(&sp), black_box(0.002))
                .unwrap();
            k += 1;
            cmd
        })
    });
    let mut pid = Pid::new(PidGains {
        kp: 1.0,
        ki: 0.5,
        kd: 0.1,
        derivative_tau: 0.01,
        ..PidGains::default()
    })
    .unwrap();
    let mut x = 0.0;
    g.bench_function("pid_update", |b| {
        b.iter(|| {
            x += 1e-3;
            pid.update(black_box(1.0), black_box(x), 0.002, 0.0)
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
