//! The walking body: an articulated person of posed primitives.

use glam::{DQuat, DVec2, DVec3};
use serde::{Deserialize, Serialize};

use crate::appearance::{BodyPart, Palette};
use crate::error::{Result, invalid};

/// The shape of one body part, in world coordinates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Shape {
    /// A sphere.
    Sphere {
        /// Centre, m.
        center: DVec3,
        /// Radius, m.
        radius: f64,
    },
    /// A capsule: the points within `radius` of the segment `a`-`b`.
    Capsule {
        /// One end of the axis, m.
        a: DVec3,
        /// The other end, m.
        b: DVec3,
        /// Radius, m.
        radius: f64,
    },
    /// An oriented box.
    Cuboid {
        /// Centre, m.
        center: DVec3,
        /// Half extents along the box's local x, y, z axes, m.
        half_extents: DVec3,
        /// Orientation (local to world).
        rotation: DQuat,
    },
}

impl Shape {
    /// The lowest world z of the shape, m.
    pub fn min_z(&self) -> f64 {
        match *self {
            Shape::Sphere { center, radius } => center.z - radius,
            Shape::Capsule { a, b, radius } => a.z.min(b.z) - radius,
            Shape::Cuboid {
                center,
                half_extents,
                rotation,
            } => {
                // Support in -z: sum of |axis_z| * half extent.
                let ax = rotation * DVec3::X;
                let ay = rotation * DVec3::Y;
                let az = rotation * DVec3::Z;
                center.z
                    - (ax.z.abs() * half_extents.x
                        + ay.z.abs() * half_extents.y
                        + az.z.abs() * half_extents.z)
            }
        }
    }

    /// The shape as a parry3d shape with its pose, for collision and visibility queries
    /// (the `parry` feature).
    #[cfg(feature = "parry")]
    pub fn to_parry(&self) -> (parry3d_f64::math::Pose, parry3d_f64::shape::SharedShape) {
        use parry3d_f64::math::{Pose, Rot3, Vector};
        use parry3d_f64::shape::SharedShape;
        let v = |p: DVec3| Vector::new(p.x, p.y, p.z);
        match *self {
            Shape::Sphere { center, radius } => {
                (Pose::from_translation(v(center)), SharedShape::ball(radius))
            }
            Shape::Capsule { a, b, radius } => {
                (Pose::identity(), SharedShape::capsule(v(a), v(b), radius))
            }
            Shape::Cuboid {
                center,
                half_extents,
                rotation,
            } => {
                let r = Rot3::from_xyzw(rotation.x, rotation.y, rotation.z, rotation.w);
                (
                    Pose::from_parts(v(center), r),
                    SharedShape::cuboid(half_extents.x, half_extents.y, half_extents.z),
                )
            }
        }
    }
}

/// One posed body part.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Primitive {
    /// Which colour class it belongs to.
    pub part: BodyPart,
    /// Its sRGB colour.
    pub color: [u8; 3],
    /// Its shape in world coordinates.
    pub shape: Shape,
}

/// Number of primitives of the body: head, hair, torso, two arms, two legs, two shoes.
pub const PRIMITIVES: usize = 9;

/// Proportions and gait of the body. Lengths scale with `height`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BodyConfig {
    /// Standing height, m.
    pub height: f64,
    /// Distance walked per full gait cycle (two steps), m, at `height` = 1.7 m.
    pub stride_length: f64,
    /// Amplitude of the leg swing about the hip, rad.
    pub leg_swing: f64,
    /// Amplitude of the arm swing about the shoulder, rad.
    pub arm_swing: f64,
}

impl Default for BodyConfig {
    fn default() -> Self {
        Self {
            height: 1.7,
            stride_length: 1.3,
            leg_swing: 0.35,
            arm_swing: 0.3,
        }
    }
}

impl BodyConfig {
    /// Checks the settings.
    pub fn validate(&self) -> Result<()> {
        if !(self.height.is_finite() && (0.5..=2.5).contains(&self.height)) {
            return Err(invalid(
                "body.height",
                format!("must be in [0.5, 2.5] m, got {}", self.height),
            ));
        }
        if !(self.stride_length.is_finite() && self.stride_length > 0.0) {
            return Err(invalid("body.stride_length", "must be finite and positive"));
        }
        for (name, v) in [
            ("body.leg_swing", self.leg_swing),
            ("body.arm_swing", self.arm_swing),
        ] {
            if !(v.is_finite() && (0.0..=1.0).contains(&v)) {
                return Err(invalid(name, format!("must be in [0, 1] rad, got {v}")));
            }
        }
        Ok(())
    }

    /// Gait phase (rad, wrapped to [0, 2 pi)) after walking `distance` metres.
    pub fn gait_phase(&self, distance: f64) -> f64 {
        let stride = self.stride_length * self.height / 1.7;
        (std::f64::consts::TAU * distance / stride).rem_euclid(std::f64::consts::TAU)
    }

    /// The posed body standing at `position` (feet on the ground) facing `heading`, with
    /// limbs swung for gait phase `phase`, written into `out` (cleared first: its
    /// [`PRIMITIVES`] parts).
    pub fn pose(
        &self,
        position: DVec3,
        heading: f64,
        phase: f64,
        palette: &Palette,
        out: &mut Vec<Primitive>,
    ) {
        let (s, c) = heading.sin_cos();
        self.pose_facing(position, DVec2::new(c, s), phase, palette, out);
    }

    /// [`BodyConfig::pose`] with the heading given as a unit direction `(cos, sin)` (saves
    /// the trigonometry when the caller has the path tangent).
    pub fn pose_facing(
        &self,
        position: DVec3,
        facing: DVec2,
        phase: f64,
        palette: &Palette,
        out: &mut Vec<Primitive>,
    ) {
        let k = self.height / 1.7;
        let (c, s) = (facing.x, facing.y);
        let fwd = DVec3::new(c, s, 0.0);
        let left = DVec3::new(-s, c, 0.0);
        let up = DVec3::Z;
        let base = position;
        // Rotation about z by the heading, from its cosine and sine by the half-angle formulas.
        let half_c = (0.5 * (1.0 + c)).max(0.0).sqrt();
        let half_s = (0.5 * (1.0 - c)).max(0.0).sqrt().copysign(s);
        let yaw = DQuat::from_xyzw(0.0, 0.0, half_s, half_c);
        let shoe_h = 0.08 * k;
        let leg_len = 0.80 * k;
        let hip_z = leg_len + shoe_h;
        let swing = phase.sin();
        // Limbs hang from their joints swung forward by +-angle: two sin/cos pairs serve all four.
        let (leg_s, leg_c) = (self.leg_swing * swing).sin_cos();
        let (arm_s, arm_c) = (self.arm_swing * swing).sin_cos();
        let limb = |side: f64, sin: f64, cos: f64| fwd * (side * sin) - up * cos;
        out.clear();
        let mut put = |part: BodyPart, shape: Shape| {
            out.push(Primitive {
                part,
                color: palette.color(part),
                shape,
            });
        };
        // Head and hair (the hair sphere sits slightly behind and above the face).
        let head = base + up * (1.58 * k);
        put(
            BodyPart::Skin,
            Shape::Sphere {
                center: head + fwd * (0.01 * k),
                radius: 0.105 * k,
            },
        );
        put(
            BodyPart::Hair,
            Shape::Sphere {
                center: head - fwd * (0.025 * k) + up * (0.02 * k),
                radius: 0.105 * k,
            },
        );
        // Torso.
        put(
            BodyPart::Shirt,
            Shape::Cuboid {
                center: base + up * (1.15 * k),
                half_extents: DVec3::new(0.11 * k, 0.18 * k, 0.27 * k),
                rotation: yaw,
            },
        );
        // Arms swing opposite to the legs on the same side.
        for side in [1.0, -1.0] {
            let shoulder = base + up * (1.38 * k) + left * (side * 0.23 * k);
            let hand = shoulder + limb(-side, arm_s, arm_c) * (0.62 * k);
            put(
                BodyPart::Shirt,
                Shape::Capsule {
                    a: shoulder,
                    b: hand,
                    radius: 0.045 * k,
                },
            );
        }
        for side in [1.0, -1.0] {
            let hip = base + up * hip_z + left * (side * 0.1 * k);
            let ankle = hip + limb(side, leg_s, leg_c) * leg_len;
            put(
                BodyPart::Trousers,
                Shape::Capsule {
                    a: hip,
                    b: ankle,
                    radius: 0.07 * k,
                },
            );
            // The shoe stays flat: its top at the ankle, its toe forward.
            put(
                BodyPart::Shoes,
                Shape::Cuboid {
                    center: ankle + fwd * (0.04 * k) - up * (0.04 * k),
                    half_extents: DVec3::new(0.13 * k, 0.05 * k, 0.04 * k),
                    rotation: yaw,
                },
            );
        }
    }
}
