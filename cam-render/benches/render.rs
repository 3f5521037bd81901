//! One 64x64 frame (RGB, mask, depth, target statistics) of the standard scene, in frames/s.
#![allow(missing_docs)] // criterion_group! generates undocumented items

use std::hint::black_box;

use cam_render::glam::{Quat, Vec3};
use cam_render::{Camera, CameraConfig, CpuRenderer, GroundTexture, Scene};
use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use rand::SeedableRng;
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
    // The realistic suite's scene: four more people (not the target) around the person, a
    // random sun and ambient level, and a random ground.
    let mut crowd = scene.clone();
    let fwd = Vec3::new(yaw.cos(), yaw.sin(), 0.0);
    let left = Vec3::new(-yaw.sin(), yaw.cos(), 0.0);
    for (k, (a, l)) in [(-1.0f32, 1.2f32), (1.5, -1.0), (3.0, 1.5), (0.5, -2.0)]
        .into_iter()
        .enumerate()
    {
        let mut other = Walker::new(WalkerConfig::default()).unwrap();
        other.reset(k as u64 + 7).unwrap();
        other.step(0.05).unwrap();
        let shift = (p + fwd * a + left * l - other.state().position.as_vec3()).with_z(0.0);
        crowd
            .primitives
            .extend(person(&other.state().parts).map(|mut q| {
                q.target = false;
                q.shape = match q.shape {
                    cam_render::Shape::Sphere { center, radius } => cam_render::Shape::Sphere {
                        center: center + shift,
                        radius,
                    },
                    cam_render::Shape::Capsule { a, b, radius } => cam_render::Shape::Capsule {
                        a: a + shift,
                        b: b + shift,
                        radius,
                    },
                    cam_render::Shape::Cuboid {
                        center,
                        half_extents,
                        rotation,
                    } => cam_render::Shape::Cuboid {
                        center: center + shift,
                        half_extents,
                        rotation,
                    },
                };
                q
            }));
    }
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
    crowd.light = cam_render::Light::random(&mut rng);
    let mut cam =
        CpuRenderer::new(CameraConfig::default(), GroundTexture::random(&mut rng)).unwrap();
    let pose = cam.model().pose(behind, Quat::from_rotation_z(yaw));
    let mut frame = cam.new_frame();
    g.bench_function("with_4_people_random_light", |b| {
        b.iter(|| {
            cam.render(black_box(&crowd), black_box(&pose), &mut frame)
                .unwrap()
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
