//! One 64x64 frame (RGB, mask, depth, target statistics) of the standard scene, in frames/s.
#![allow(missing_docs)] // criterion_group! generates undocumented items

use std::hint::black_box;

use cam_render::glam::{Quat, Vec3};
use cam_render::{Camera, CameraConfig, CpuRenderer, GroundTexture, Scene};
use criterion::{Criterion, Throughput, criterion_group, criterion_main};
#[path = "../tests/common/person.rs"]
mod person;
use person::person;
use target_walker::{TargetMotion, Walker, WalkerConfig};

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("render_64x64");
    g.throughput(Throughput::Elements(1));
    let mut walker = Walker::new(WalkerConfig::default()).unwrap();
    for _ in 0..20 {
        walker.step(0.05).unwrap();
    }
    let mut scene = Scene::default();
    scene.set_target(person(&walker.state().parts));
    let p = walker.state().position.as_vec3();
    let yaw = walker.state().heading as f32;
    let behind = p - Vec3::new(yaw.cos(), yaw.sin(), 0.0) * 3.0 + Vec3::Z * 2.0;
    for (name, ss) in [("standard", 1), ("supersample_2x2", 2)] {
        let cfg = CameraConfig {
            supersample: ss,
            ..CameraConfig::default()
        };
        let mut cam = CpuRenderer::new(cfg, GroundTexture::default()).unwrap();
        let pose = cam.model().pose(behind, Quat::from_rotation_z(yaw));
        let mut frame = cam.new_frame();
        g.bench_function(name, |b| {
            b.iter(|| {
                cam.render(black_box(&scene), black_box(&pose), &mut frame)
                    .unwrap()
            })
        });
    }
    let mut cam = CpuRenderer::new(CameraConfig::default(), GroundTexture::default()).unwrap();
    let pose = cam.model().pose(behind, Quat::from_rotation_z(yaw));
    let mut frame = cam.new_frame();
    let empty = Scene::default();
    g.bench_function("ground_and_sky_only", |b| {
        b.iter(|| {
            cam.render(black_box(&empty), black_box(&pose), &mut frame)
                .unwrap()
        })
    });
    let mut props = scene.clone();
    for k in 0..4 {
        props.add_tree(2.0 + 3.0 * k as f32, 3.0, 3.0);
        props.add_box(
            4.0 + 3.0 * k as f32,
            -2.5,
            Vec3::new(0.4, 0.4, 0.4),
            [150, 120, 90],
        );
    }
    let mut cam = CpuRenderer::new(CameraConfig::default(), GroundTexture::default()).unwrap();
    let pose = cam.model().pose(behind, Quat::from_rotation_z(yaw));
    let mut frame = cam.new_frame();
    g.bench_function("with_8_props", |b| {
        b.iter(|| {
            cam.render(black_box(&props), black_box(&pose), &mut frame)
                .unwrap()
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
