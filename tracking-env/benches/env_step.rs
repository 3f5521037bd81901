//! One full environment step (25 physics and control substeps, the target, a rendered frame,
//! reward and labels), in steps/s.
#![allow(missing_docs)] // criterion_group! generates undocumented items

use std::hint::black_box;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use ppo_aux::VecEnv;
use tracking_env::vec_env::oracle_actions;
use tracking_env::{Oracle, Parts, Scenario, TrackingEnv, TrackingVecEnv};

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("env");
    g.throughput(Throughput::Elements(1));
    let sc = Scenario::default();
    // `new` and `with_parts` build the same boxed parts; the realistic suite's look-alike
    // split with four people, per-episode light and the camera effects beside the paper's
    // scene (the renderer's cost of the realistic world).
    let mut suite = Scenario::shipped("suite-lookalike").unwrap().unwrap();
    if let Some(d) = &mut suite.distractors {
        d.count = 4;
    }
    suite.lighting = Some(tracking_env::Lighting::default());
    suite.effects = cam_render::Effects {
        exposure: [0.6, 1.5],
        noise_std: 4.0,
        shutter: 0.01,
    };
    let envs = [
        ("step_with_labels", TrackingEnv::new(sc.clone()).unwrap()),
        (
            "step_with_labels_boxed_parts",
            TrackingEnv::with_parts(sc.clone(), Parts::paper(&sc).unwrap()).unwrap(),
        ),
        (
            "step_with_labels_4_people_light_effects",
            TrackingEnv::new(suite).unwrap(),
        ),
    ];
    for (name, mut env) in envs {
        let mut oracle = Oracle::for_scenario(env.scenario());
        let mut seed = 0;
        env.reset(seed).unwrap();
        let mut labels = vec![0.0f32; 144];
        g.bench_function(name, |b| {
            b.iter(|| {
                if env.done() {
                    seed += 1;
                    env.reset(seed).unwrap();
                    oracle.reset();
                }
                let a = oracle.act(env.info());
                let s = env.step(black_box(&a)).unwrap();
                s.obs.write_log_motion_in_depth(&mut labels);
                black_box(s.reward)
            })
        });
    }
    g.finish();
    let mut g = c.benchmark_group("vec_env_2");
    g.throughput(Throughput::Elements(2));
    for threads in [1, 2] {
        let mut venv = TrackingVecEnv::new(&sc, 2, threads).unwrap();
        venv.reset(0).unwrap();
        let mut oracles = [Oracle::for_scenario(&sc), Oracle::for_scenario(&sc)];
        let mut actions = [0.0f32; 4];
        g.bench_function(format!("{threads}_threads"), |b| {
            b.iter(|| {
                // Oracle actions keep episodes at their real length (resets included).
                oracle_actions(&venv, &mut oracles, &mut actions);
                black_box(venv.step(black_box(&actions)).unwrap().rewards[0])
            })
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
