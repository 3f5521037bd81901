//! Correctness of the CPU renderer: geometry, masks, depth, determinism, robustness.

use cam_render::glam::{Quat, Vec3};
use cam_render::*;
use proptest::prelude::*;
mod common;
use common::person::person;
use target_walker::{TargetMotion, Walker, WalkerConfig};

fn renderer() -> CpuRenderer {
    CpuRenderer::new(CameraConfig::default(), GroundTexture::default()).unwrap()
}

/// A scene with the walker's person and a few props, and a pose 3 m behind it.
fn standard_scene(seed: u64) -> (Scene, CameraPose, CpuRenderer) {
    let mut w = Walker::new(WalkerConfig::default()).unwrap();
    w.reset(seed).unwrap();
    for _ in 0..10 {
        w.step(0.05).unwrap();
    }
    let mut scene = Scene::default();
    scene.add_tree(3.0, 2.5, 3.0);
    scene.add_box(2.0, -1.0, Vec3::new(0.3, 0.3, 0.3), [150, 120, 90]);
    scene.add_post(1.5, 0.8, 1.5, [200, 200, 200]);
    scene.set_target(person(&w.state().parts));
    let p = w.state().position.as_vec3();
    let h = w.state().heading as f32;
    let cam = renderer();
    let pose = cam.model().pose(
        p - Vec3::new(h.cos(), h.sin(), 0.0) * 3.0 + Vec3::Z * 2.0,
        Quat::from_rotation_z(h),
    );
    (scene, pose, cam)
}

#[test]
fn a_projected_point_lands_on_the_pixel_the_renderer_marks() {
    let mut cam = renderer();
    let pose = cam
        .model()
        .pose(Vec3::new(0.0, 0.0, 2.0), Quat::from_rotation_z(0.3));
    let mut frame = cam.new_frame();
    for (k, world) in [
        Vec3::new(3.0, 1.0, 1.0),
        Vec3::new(2.5, 0.2, 0.3),
        Vec3::new(4.0, 2.3, 1.5),
    ]
    .into_iter()
    .enumerate()
    {
        let mut scene = Scene::default();
        scene.primitives.push(Primitive {
            shape: Shape::Sphere {
                center: world,
                radius: 0.08,
            },
            color: [255, 0, 0],
            target: true,
        });
        cam.render(&scene, &pose, &mut frame).unwrap();
        let (u, v, depth) = cam.model().project(&pose, world).unwrap();
        assert!(
            u > 0.0 && u < 64.0 && v > 0.0 && v < 64.0,
            "point {k} off screen: {u} {v}"
        );
        let i = (v as usize) * 64 + u as usize;
        assert_eq!(frame.mask[i], 1, "point {k} at ({u}, {v})");
        // The sphere's front is nearer than its centre by at most its radius.
        assert!(
            frame.depth[i] < depth && frame.depth[i] > depth - 0.09,
            "{} vs {depth}",
            frame.depth[i]
        );
        let (cx, cy) = frame.bbox.unwrap().center();
        assert!((cx - u).abs() < 1.5 && (cy - v).abs() < 1.5);
    }
}

#[test]
fn the_mask_is_exactly_where_the_targets_depth_wins() {
    for seed in 0..5 {
        let (scene, pose, mut cam) = standard_scene(seed);
        let mut all = cam.new_frame();
        cam.render(&scene, &pose, &mut all).unwrap();
        let mut background = scene.clone();
        background.primitives.retain(|p| !p.target);
        let mut bg = cam.new_frame();
        cam.render(&background, &pose, &mut bg).unwrap();
        let mut only = scene.clone();
        only.primitives.retain(|p| p.target);
        let mut tg = cam.new_frame();
        cam.render(&only, &pose, &mut tg).unwrap();
        assert!(
            all.target_pixels > 50,
            "seed {seed}: {} target pixels",
            all.target_pixels
        );
        for k in 0..all.mask.len() {
            let wins = tg.mask[k] == 1 && tg.depth[k] < bg.depth[k];
            assert_eq!(all.mask[k] == 1, wins, "seed {seed}, pixel {k}");
            if wins {
                assert_eq!(all.depth[k], tg.depth[k]);
            } else {
                assert_eq!(all.depth[k], bg.depth[k]);
            }
        }
    }
}

#[test]
fn the_unoccluded_count_is_the_target_alone_and_an_occluder_hides_part_of_it() {
    for seed in 0..5 {
        let (mut scene, pose, mut cam) = standard_scene(seed);
        // A post between the camera and the person.
        let mid = pose.position
            + (scene.primitives.last().unwrap().shape.bounding_sphere().0 - pose.position) * 0.5;
        scene.add_box(mid.x, mid.y, Vec3::new(0.08, 0.08, 1.0), [90, 90, 90]);
        let mut all = cam.new_frame();
        cam.render(&scene, &pose, &mut all).unwrap();
        let mut only = scene.clone();
        only.primitives.retain(|p| p.target);
        let mut tg = cam.new_frame();
        cam.render(&only, &pose, &mut tg).unwrap();
        assert_eq!(all.unoccluded_pixels, tg.target_pixels, "seed {seed}");
        assert_eq!(tg.unoccluded_pixels, tg.target_pixels, "seed {seed}");
        assert!(
            all.target_pixels < all.unoccluded_pixels,
            "seed {seed}: {} of {}",
            all.target_pixels,
            all.unoccluded_pixels
        );
    }
}

#[test]
fn ground_depth_equals_the_analytic_distance() {
    let mut cam = renderer();
    let mut frame = cam.new_frame();
    for (z, yaw, tilt) in [
        (2.0f32, 0.0f32, 0.0f32),
        (1.3, 1.0, 0.2),
        (3.5, -2.0, -0.15),
    ] {
        let att = Quat::from_rotation_z(yaw) * Quat::from_rotation_y(tilt);
        let pose = cam.model().pose(Vec3::new(5.0, -3.0, z), att);
        cam.render(&Scene::default(), &pose, &mut frame).unwrap();
        let mut ground = 0;
        for j in 0..64 {
            for i in 0..64 {
                let (o, d) = cam.model().pixel_ray(&pose, i as f32 + 0.5, j as f32 + 0.5);
                let k = j * 64 + i;
                if d.z < 0.0 && -o.z / d.z < 100.0 {
                    let t = -o.z / d.z;
                    assert!(
                        (frame.depth[k] - t).abs() <= 1e-5 * t,
                        "pixel ({i}, {j}): {} vs {t}",
                        frame.depth[k]
                    );
                    // The hit point lies on the ground plane.
                    let p = cam.model().unproject(
                        &pose,
                        i as f32 + 0.5,
                        j as f32 + 0.5,
                        frame.depth[k],
                    );
                    assert!(p.z.abs() < 1e-4);
                    ground += 1;
                } else {
                    assert_eq!(frame.depth[k], 100.0);
                }
            }
        }
        assert!(ground > 1000);
    }
}

#[test]
fn a_target_out_of_view_gives_an_empty_mask() {
    let (scene, pose, mut cam) = standard_scene(1);
    let mut frame = cam.new_frame();
    // Turn the camera around.
    let back = CameraPose {
        rotation: glam::Mat3::from_rotation_z(std::f32::consts::PI) * pose.rotation,
        ..pose
    };
    cam.render(&scene, &back, &mut frame).unwrap();
    assert_eq!(frame.target_pixels, 0);
    assert!(frame.bbox.is_none());
    assert!(frame.mask.iter().all(|&m| m == 0));
    assert!(frame.target_depth().is_none());
}

#[test]
fn the_same_scene_renders_identically() {
    let (scene, pose, mut cam) = standard_scene(3);
    let mut a = cam.new_frame();
    let mut b = cam.new_frame();
    cam.render(&scene, &pose, &mut a).unwrap();
    // A different frame in between must not leak into the next one.
    let mut other = cam.new_frame();
    cam.render(&Scene::default(), &pose, &mut other).unwrap();
    cam.render(&scene, &pose, &mut b).unwrap();
    assert_eq!(a.rgb, b.rgb);
    assert_eq!(a.mask, b.mask);
    let bits = |f: &Frame| f.depth.iter().map(|d| d.to_bits()).collect::<Vec<_>>();
    assert_eq!(bits(&a), bits(&b));
    // A fresh renderer gives the same frame too.
    let mut fresh = renderer();
    let mut c = fresh.new_frame();
    fresh.render(&scene, &pose, &mut c).unwrap();
    assert_eq!(a, c);
}

#[test]
fn supersampling_keeps_the_targets_size() {
    let (scene, pose, mut cam) = standard_scene(2);
    let mut f1 = cam.new_frame();
    cam.render(&scene, &pose, &mut f1).unwrap();
    let mut ss = CpuRenderer::new(
        CameraConfig {
            supersample: 2,
            ..CameraConfig::default()
        },
        GroundTexture::default(),
    )
    .unwrap();
    let mut f2 = ss.new_frame();
    ss.render(&scene, &pose, &mut f2).unwrap();
    let (a, b) = (f1.target_pixels as f32, f2.target_pixels as f32);
    assert!((a - b).abs() < 0.2 * a, "{a} vs {b}");
    assert!(f1.bbox.unwrap().iou(&f2.bbox.unwrap()) > 0.7);
}

#[test]
fn bad_input_is_a_typed_error() {
    let (scene, pose, mut cam) = standard_scene(0);
    let mut wrong = Frame::new(32, 32);
    assert!(matches!(
        cam.render(&scene, &pose, &mut wrong),
        Err(Error::FrameSize { .. })
    ));
    let mut frame = cam.new_frame();
    let bad = CameraPose {
        position: Vec3::new(f32::NAN, 0.0, 2.0),
        ..pose
    };
    assert!(matches!(
        cam.render(&scene, &bad, &mut frame),
        Err(Error::NonFinite(_))
    ));
    let mut s = scene.clone();
    s.primitives.push(Primitive {
        shape: Shape::Sphere {
            center: Vec3::ZERO,
            radius: f32::NAN,
        },
        color: [0; 3],
        target: false,
    });
    assert!(cam.render(&s, &pose, &mut frame).is_err());
}

#[test]
fn contact_sheets_are_written() {
    let (scene, pose, mut cam) = standard_scene(0);
    let mut frame = cam.new_frame();
    cam.render(&scene, &pose, &mut frame).unwrap();
    let dir = std::env::temp_dir().join(format!("cam-render-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("sheet.png");
    frame.save_contact_sheet(&path, 8.0, 2).unwrap();
    let img = image::open(&path).unwrap();
    assert_eq!((img.width(), img.height()), (3 * 64 * 2, 64 * 2));
    assert!(frame.save_rgb_png("/nonexistent-dir/x.png").is_err());
    std::fs::remove_dir_all(dir).ok();
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]

    #[test]
    fn random_poses_give_no_nan_and_no_out_of_range_values(
        x in -20.0..20.0f32, y in -20.0..20.0f32, z in 0.2..10.0f32,
        roll in -0.6..0.6f32, pitch in -0.6..0.6f32, yaw in -3.2..3.2f32, seed in 0u64..50,
    ) {
        let (scene, _, mut cam) = standard_scene(seed);
        let att = Quat::from_rotation_z(yaw) * Quat::from_rotation_y(pitch) * Quat::from_rotation_x(roll);
        let pose = cam.model().pose(Vec3::new(x, y, z), att);
        let mut frame = cam.new_frame();
        cam.render(&scene, &pose, &mut frame).unwrap();
        prop_assert!(frame.depth.iter().all(|d| d.is_finite() && *d >= 0.05 && *d <= 100.0));
        prop_assert!(frame.mask.iter().all(|&m| m <= 1));
        let count = frame.mask.iter().filter(|&&m| m == 1).count() as u32;
        prop_assert_eq!(count, frame.target_pixels);
        if let Some(b) = frame.bbox {
            prop_assert!(b.x + b.w <= 64 && b.y + b.h <= 64 && b.w > 0 && b.h > 0);
        }
    }
}

#[cfg(not(feature = "wgpu"))]
#[test]
fn the_gpu_backend_is_a_typed_error_without_its_feature() {
    let err = WgpuRenderer::new(CameraConfig::default(), GroundTexture::default()).unwrap_err();
    assert!(matches!(err, Error::BackendUnavailable(_)), "{err}");
}

#[test]
fn randomised_lighting_and_ground_change_the_image_but_not_the_mask() {
    use rand::SeedableRng;
    let (scene, pose, mut cam) = standard_scene(4);
    let mut base = cam.new_frame();
    cam.render(&scene, &pose, &mut base).unwrap();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
    let mut lit = scene.clone();
    lit.light = Light::random(&mut rng);
    let ground = GroundTexture::random(&mut rng);
    cam.set_ground(ground);
    let mut f = cam.new_frame();
    cam.render(&lit, &pose, &mut f).unwrap();
    assert_ne!(base.rgb, f.rgb);
    assert_eq!(base.mask, f.mask);
    assert_eq!(base.depth, f.depth);
}
