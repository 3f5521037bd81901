//! The wgpu backend against the CPU backend on the same scenes (feature `wgpu`; needs a
//! Vulkan or GL adapter, which Mesa's software drivers provide on CPU-only machines).
#![cfg(feature = "wgpu")]

use cam_render::glam::{Quat, Vec3};
use cam_render::*;
mod common;
use common::person::person;
use target_walker::{TargetMotion, Walker, WalkerConfig};

fn views() -> Vec<(Scene, CameraPose)> {
    let model = CameraModel::new(CameraConfig::default()).unwrap();
    let mut out = Vec::new();
    for seed in 0..6u64 {
        let mut w = Walker::new(WalkerConfig::default()).unwrap();
        w.reset(seed).unwrap();
        for _ in 0..(10 * seed + 5) {
            w.step(0.05).unwrap();
        }
        let mut scene = Scene::default();
        scene.add_tree(3.0 + seed as f32, 2.5, 3.0);
        scene.add_box(
            2.0,
            -1.0 - 0.3 * seed as f32,
            Vec3::new(0.3, 0.3, 0.3),
            [150, 120, 90],
        );
        scene.add_post(1.5, 0.8, 1.5, [200, 200, 200]);
        scene.set_target(person(&w.state().parts));
        let p = w.state().position.as_vec3();
        let h = w.state().heading as f32 + 0.1 * (seed as f32 - 2.5);
        let dist = 2.0 + 0.4 * seed as f32;
        let att = Quat::from_rotation_z(h) * Quat::from_rotation_y(0.05 * seed as f32 - 0.1);
        let pose = model.pose(
            p - Vec3::new(h.cos(), h.sin(), 0.0) * dist + Vec3::Z * 2.0,
            att,
        );
        out.push((scene, pose));
    }
    out
}

#[test]
fn wgpu_matches_the_cpu_backend() {
    let mut gpu = match WgpuRenderer::new(CameraConfig::default(), GroundTexture::default()) {
        Ok(g) => g,
        Err(e) => panic!("no wgpu adapter: {e} (install mesa-vulkan-drivers)"),
    };
    println!("adapter: {}", gpu.adapter());
    let mut cpu = CpuRenderer::new(CameraConfig::default(), GroundTexture::default()).unwrap();
    for (k, (scene, pose)) in views().iter().enumerate() {
        let mut a = cpu.new_frame();
        let mut b = gpu.new_frame();
        cpu.render(scene, pose, &mut a).unwrap();
        gpu.render(scene, pose, &mut b).unwrap();
        let inter = a
            .mask
            .iter()
            .zip(&b.mask)
            .filter(|(x, y)| **x == 1 && **y == 1)
            .count() as f32;
        let union = a
            .mask
            .iter()
            .zip(&b.mask)
            .filter(|(x, y)| **x == 1 || **y == 1)
            .count() as f32;
        let iou = inter / union.max(1.0);
        let mut rel = 0.0f32;
        let mut shared = 0;
        for q in 0..a.depth.len() {
            if a.mask[q] == b.mask[q] && a.depth[q] < 100.0 && b.depth[q] < 100.0 {
                rel = rel.max((a.depth[q] - b.depth[q]).abs() / a.depth[q]);
                shared += 1;
            }
        }
        let rgb = a
            .rgb
            .iter()
            .zip(&b.rgb)
            .map(|(x, y)| (*x as f32 - *y as f32).abs())
            .sum::<f32>()
            / a.rgb.len() as f32;
        println!(
            "view {k}: mask IoU {iou:.4}, depth rel err {rel:.2e} over {shared} px, mean |dRGB| {rgb:.3}/255"
        );
        assert!(a.target_pixels > 30, "view {k}: target barely visible");
        assert!(iou >= 0.98, "view {k}: IoU {iou}");
        assert!(rel < 0.01, "view {k}: depth error {rel}");
        assert!(rgb < 4.0, "view {k}: RGB difference {rgb}");
    }
}

#[test]
fn a_batch_equals_single_renders() {
    let mut gpu = WgpuRenderer::new(CameraConfig::default(), GroundTexture::default()).unwrap();
    let views = views();
    let refs: Vec<(&Scene, CameraPose)> = views.iter().map(|(s, p)| (s, *p)).collect();
    let mut batch: Vec<Frame> = (0..views.len()).map(|_| gpu.new_frame()).collect();
    gpu.render_batch(&refs, &mut batch).unwrap();
    for (k, (scene, pose)) in views.iter().enumerate() {
        let mut single = gpu.new_frame();
        gpu.render(scene, pose, &mut single).unwrap();
        assert_eq!(single, batch[k], "view {k}");
    }
    // Mismatched inputs are typed errors.
    assert!(gpu.render_batch(&refs, &mut batch[..2]).is_err());
}
