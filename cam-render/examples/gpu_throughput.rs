//! Frames/s of the CPU backend and of the wgpu backend, single and batched.
//!
//! ```text
//! cargo run --release -p cam-render --features wgpu --example gpu_throughput [-- SECONDS]
//! ```
//!
//! Renders the standard scene (the walking person, 3 m ahead, and eight props) at 64x64.
//! The last line is `cpu_fps=<a> wgpu_single_fps=<b> wgpu_batch64_fps=<c> wgpu_batch256_fps=<d>`.

use std::time::Instant;

use cam_render::glam::{Quat, Vec3};
use cam_render::{
    Camera, CameraConfig, CameraPose, CpuRenderer, Frame, GroundTexture, Scene, WgpuRenderer,
};
#[path = "../tests/common/person.rs"]
mod person;
use person::person;
use target_walker::{TargetMotion, Walker, WalkerConfig};

fn rate(seconds: f64, frames_per_call: usize, mut call: impl FnMut()) -> f64 {
    call(); // warm up
    let start = Instant::now();
    let mut n = 0;
    while start.elapsed().as_secs_f64() < seconds {
        call();
        n += frames_per_call;
    }
    n as f64 / start.elapsed().as_secs_f64()
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let seconds: f64 = std::env::args()
        .nth(1)
        .map(|s| s.parse())
        .transpose()?
        .unwrap_or(2.0);
    let mut walker = Walker::new(WalkerConfig::default())?;
    let mut scenes = Vec::new();
    let mut poses = Vec::new();
    let model = cam_render::CameraModel::new(CameraConfig::default())?;
    for k in 0..256u64 {
        walker.reset(k)?;
        for _ in 0..(k % 40) {
            walker.step(0.05)?;
        }
        let mut s = Scene::default();
        for t in 0..4 {
            s.add_tree(2.0 + 3.0 * t as f32, 3.0, 3.0);
            s.add_box(
                4.0 + 3.0 * t as f32,
                -2.5,
                Vec3::new(0.4, 0.4, 0.4),
                [150, 120, 90],
            );
        }
        s.set_target(person(&walker.state().parts));
        let p = walker.state().position.as_vec3();
        let h = walker.state().heading as f32;
        poses.push(model.pose(
            p - Vec3::new(h.cos(), h.sin(), 0.0) * 3.0 + Vec3::Z * 2.0,
            Quat::from_rotation_z(h),
        ));
        scenes.push(s);
    }
    let mut cpu = CpuRenderer::new(CameraConfig::default(), GroundTexture::default())?;
    let mut frame = cpu.new_frame();
    let mut k = 0;
    let cpu_fps = rate(seconds, 1, || {
        cpu.render(&scenes[k % 256], &poses[k % 256], &mut frame)
            .expect("render");
        k += 1;
    });
    println!("cpu (1 core): {cpu_fps:.0} frames/s");
    let mut gpu = WgpuRenderer::new(CameraConfig::default(), GroundTexture::default())?;
    println!("wgpu adapter: {}", gpu.adapter());
    let single = rate(seconds, 1, || {
        gpu.render(&scenes[k % 256], &poses[k % 256], &mut frame)
            .expect("render");
        k += 1;
    });
    println!("wgpu single frame: {single:.0} frames/s");
    let mut batch_fps = Vec::new();
    for n in [64usize, 256] {
        let views: Vec<(&Scene, CameraPose)> = scenes
            .iter()
            .zip(&poses)
            .take(n)
            .map(|(s, p)| (s, *p))
            .collect();
        let mut frames: Vec<Frame> = (0..n).map(|_| gpu.new_frame()).collect();
        let fps = rate(seconds, n, || {
            gpu.render_batch(&views, &mut frames).expect("render")
        });
        println!("wgpu batch of {n}: {fps:.0} frames/s");
        batch_fps.push(fps);
    }
    println!(
        "cpu_fps={cpu_fps:.0} wgpu_single_fps={single:.0} wgpu_batch64_fps={:.0} wgpu_batch256_fps={:.0}",
        batch_fps[0], batch_fps[1]
    );
    Ok(())
}
