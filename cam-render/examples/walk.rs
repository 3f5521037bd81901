//! Renders the person walking as seen from a quadrotor that follows 3 m behind at 2 m.
//!
//! ```text
//! cargo run --release -p cam-render --example walk [-- OUT_DIR]
//! ```
//!
//! Writes `OUT_DIR/walk_NNN.png` contact sheets (RGB | mask | depth, upscaled 4x) for every
//! 10th of 100 steps of 50 ms, and `OUT_DIR/walk_strip.png`, default `out/`.

use cam_render::glam::{Quat, Vec3};
use cam_render::{Camera, CameraConfig, CpuRenderer, Frame, GroundTexture, Scene};
#[path = "../tests/common/person.rs"]
mod person;
use person::person;
use target_walker::{TargetMotion, Walker, WalkerConfig};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let out = std::path::PathBuf::from(std::env::args().nth(1).unwrap_or_else(|| "out".into()));
    std::fs::create_dir_all(&out)?;
    let mut cam = CpuRenderer::new(CameraConfig::default(), GroundTexture::default())?;
    let mut walker = Walker::new(WalkerConfig::default())?;
    walker.reset(7)?;
    let mut scene = Scene::default();
    scene.add_tree(4.0, 3.0, 3.0);
    scene.add_tree(7.0, -3.5, 2.5);
    scene.add_box(5.0, -1.8, Vec3::new(0.3, 0.3, 0.3), [160, 120, 80]);
    let mut frame = cam.new_frame();
    let mut strip = Vec::new();
    for step in 0..100 {
        walker.step(0.05)?;
        let s = walker.state();
        scene.set_target(person(&s.parts));
        // An ideal follower: 3 m behind along the walking direction, facing the person.
        let p = s.position.as_vec3();
        let h = s.heading as f32;
        let pose = cam.model().pose(
            p - Vec3::new(h.cos(), h.sin(), 0.0) * 3.0 + Vec3::Z * 2.0,
            Quat::from_rotation_z(h),
        );
        cam.render(&scene, &pose, &mut frame)?;
        if step % 10 == 0 {
            frame.save_contact_sheet(out.join(format!("walk_{step:03}.png")), 8.0, 4)?;
            strip.push(frame.clone());
            println!(
                "step {step:3}: target pixels {:4}, bbox {:?}, depth (mean, min) {:?}",
                frame.target_pixels,
                frame.bbox,
                frame.target_depth()
            );
        }
    }
    save_strip(&strip, &out.join("walk_strip.png"))?;
    println!("wrote {}", out.join("walk_strip.png").display());
    Ok(())
}

/// The RGB frames side by side, upscaled 3x.
fn save_strip(frames: &[Frame], path: &std::path::Path) -> Result<(), Box<dyn std::error::Error>> {
    let s = 3;
    let (w, h) = (frames[0].width, frames[0].height);
    let mut img = image::RgbImage::new(w * s * frames.len() as u32, h * s);
    for (n, f) in frames.iter().enumerate() {
        for y in 0..h * s {
            for x in 0..w * s {
                let k = 3 * ((y / s) * w + x / s) as usize;
                img.put_pixel(
                    n as u32 * w * s + x,
                    y,
                    image::Rgb([f.rgb[k], f.rgb[k + 1], f.rgb[k + 2]]),
                );
            }
        }
    }
    img.save(path)?;
    Ok(())
}
