//! The walking person of `target-walker` as render primitives, for the tests, benches and
//! examples of `cam-render` (the renderer itself knows no person model; `tracking-bench`
//! holds the same conversion for the environment).

use cam_render::glam::{DVec3, Mat3};
use cam_render::{Primitive, Shape};

/// The posed parts of a walker as primitives (marked as the target by `Scene::set_target`).
pub fn person(parts: &[target_walker::Primitive]) -> impl Iterator<Item = Primitive> + '_ {
    let v = |x: DVec3| x.as_vec3();
    parts.iter().map(move |p| Primitive {
        shape: match p.shape {
            target_walker::Shape::Sphere { center, radius } => Shape::Sphere {
                center: v(center),
                radius: radius as f32,
            },
            target_walker::Shape::Capsule { a, b, radius } => Shape::Capsule {
                a: v(a),
                b: v(b),
                radius: radius as f32,
            },
            target_walker::Shape::Cuboid {
                center,
                half_extents,
                rotation,
            } => Shape::Cuboid {
                center: v(center),
                half_extents: v(half_extents),
                rotation: Mat3::from_quat(rotation.as_quat()),
            },
        },
        color: p.color,
        target: true,
    })
}
