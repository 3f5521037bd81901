//! What the camera sees: ground, sky, light, static props and the target person.

use glam::{Mat3, Vec3};
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

/// A renderable shape, world frame, f32.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Shape {
    /// A sphere.
    Sphere {
        /// Centre, m.
        center: Vec3,
        /// Radius, m.
        radius: f32,
    },
    /// The points within `radius` of the segment `a`-`b`.
    Capsule {
        /// One end of the axis, m.
        a: Vec3,
        /// The other end, m.
        b: Vec3,
        /// Radius, m.
        radius: f32,
    },
    /// An oriented box.
    Cuboid {
        /// Centre, m.
        center: Vec3,
        /// Half extents along the box's axes, m.
        half_extents: Vec3,
        /// Box-to-world rotation.
        rotation: Mat3,
    },
}

impl Shape {
    /// A bounding sphere (centre, radius).
    pub fn bounding_sphere(&self) -> (Vec3, f32) {
        match *self {
            Shape::Sphere { center, radius } => (center, radius),
            Shape::Capsule { a, b, radius } => ((a + b) * 0.5, 0.5 * a.distance(b) + radius),
            Shape::Cuboid {
                center,
                half_extents,
                ..
            } => (center, half_extents.length()),
        }
    }

    /// The world-aligned bounding box (min, max corners).
    pub fn aabb(&self) -> (Vec3, Vec3) {
        match *self {
            Shape::Sphere { center, radius } => {
                (center - Vec3::splat(radius), center + Vec3::splat(radius))
            }
            Shape::Capsule { a, b, radius } => (
                a.min(b) - Vec3::splat(radius),
                a.max(b) + Vec3::splat(radius),
            ),
            Shape::Cuboid {
                center,
                half_extents,
                rotation,
            } => {
                // Extent along each world axis: sum over box axes of |R_ij| h_j.
                let e = Vec3::new(
                    rotation.row(0).abs().dot(half_extents),
                    rotation.row(1).abs().dot(half_extents),
                    rotation.row(2).abs().dot(half_extents),
                );
                (center - e, center + e)
            }
        }
    }

    fn is_finite(&self) -> bool {
        match *self {
            Shape::Sphere { center, radius } => {
                center.is_finite() && radius.is_finite() && radius > 0.0
            }
            Shape::Capsule { a, b, radius } => {
                a.is_finite() && b.is_finite() && radius.is_finite() && radius > 0.0
            }
            Shape::Cuboid {
                center,
                half_extents,
                rotation,
            } => {
                center.is_finite()
                    && half_extents.is_finite()
                    && rotation.is_finite()
                    && half_extents.min_element() > 0.0
            }
        }
    }

    /// The nearest intersection of the ray `o + t d` with `t` in `(t_min, t_max)`:
    /// `(t, outward normal)`. `d` need not be normalised; `t` is in units of `d`. For many
    /// rays from one origin, [`Shape::prepare`] once and intersect the [`Prepared`] shape.
    #[inline]
    pub fn intersect(&self, o: Vec3, d: Vec3, t_min: f32, t_max: f32) -> Option<(f32, Vec3)> {
        self.prepare(o).intersect(d, t_min, t_max)
    }
}

/// A shape with the terms that depend only on the ray origin precomputed, for casting many
/// rays from one camera centre.
#[derive(Debug, Clone, Copy)]
pub enum Prepared {
    /// A sphere: `oc = o - c`, `cc = |oc|^2 - r^2`.
    Sphere {
        /// Origin minus centre.
        oc: Vec3,
        /// `|oc|^2 - r^2`.
        cc: f32,
        /// Radius.
        radius: f32,
    },
    /// A capsule.
    Capsule {
        /// Origin.
        o: Vec3,
        /// First end.
        a: Vec3,
        /// Second end.
        b: Vec3,
        /// Axis `b - a`.
        ba: Vec3,
        /// `o - a`.
        oa: Vec3,
        /// `|ba|^2`.
        baba: f32,
        /// `ba . oa`.
        baoa: f32,
        /// `|ba|^2 |oa|^2 - (ba . oa)^2 - r^2 |ba|^2`.
        qc: f32,
        /// Radius.
        radius: f32,
    },
    /// A box, in its own frame.
    Cuboid {
        /// Origin in box coordinates.
        lo: Vec3,
        /// World-to-box rotation.
        rt: Mat3,
        /// Box-to-world rotation.
        rotation: Mat3,
        /// Half extents.
        half_extents: Vec3,
    },
}

impl Shape {
    /// Precomputes the origin-dependent terms for rays from `o`.
    #[inline]
    pub fn prepare(&self, o: Vec3) -> Prepared {
        match *self {
            Shape::Sphere { center, radius } => {
                let oc = o - center;
                Prepared::Sphere {
                    oc,
                    cc: oc.dot(oc) - radius * radius,
                    radius,
                }
            }
            Shape::Capsule { a, b, radius } => {
                let ba = b - a;
                let oa = o - a;
                let baba = ba.dot(ba);
                let baoa = ba.dot(oa);
                let qc = baba * oa.dot(oa) - baoa * baoa - radius * radius * baba;
                Prepared::Capsule {
                    o,
                    a,
                    b,
                    ba,
                    oa,
                    baba,
                    baoa,
                    qc,
                    radius,
                }
            }
            Shape::Cuboid {
                center,
                half_extents,
                rotation,
            } => {
                let rt = rotation.transpose();
                Prepared::Cuboid {
                    lo: rt * (o - center),
                    rt,
                    rotation,
                    half_extents,
                }
            }
        }
    }
}

impl Prepared {
    /// As [`Shape::intersect`] for a ray from the prepared origin.
    #[inline]
    pub fn intersect(&self, d: Vec3, t_min: f32, t_max: f32) -> Option<(f32, Vec3)> {
        match *self {
            Prepared::Sphere { oc, cc, radius } => {
                let a = d.dot(d);
                let b = oc.dot(d);
                let disc = b * b - a * cc;
                if disc < 0.0 {
                    return None;
                }
                let t = (-b - disc.sqrt()) / a;
                if t <= t_min || t >= t_max {
                    return None;
                }
                Some((t, (oc + d * t) / radius))
            }
            Prepared::Capsule {
                o,
                a,
                b,
                ba,
                oa,
                baba,
                baoa,
                qc,
                radius,
            } => {
                let bard = ba.dot(d);
                let rdoa = d.dot(oa);
                let dd = d.dot(d);
                let qa = baba * dd - bard * bard;
                let qb = baba * rdoa - baoa * bard;
                capsule_tail(
                    o,
                    d,
                    a,
                    b,
                    radius,
                    t_min,
                    t_max,
                    [ba, oa],
                    [baba, baoa, bard, dd, qa, qb, qc],
                )
            }
            Prepared::Cuboid {
                lo,
                rt,
                rotation,
                half_extents,
            } => {
                let ld = rt * d;
                cuboid_tail(lo, ld, half_extents, rotation, t_min, t_max)
            }
        }
    }
}

/// The part of the capsule test after the dot products.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn capsule_tail(
    o: Vec3,
    d: Vec3,
    a: Vec3,
    b: Vec3,
    r: f32,
    t_min: f32,
    t_max: f32,
    [ba, oa]: [Vec3; 2],
    [baba, baoa, bard, dd, qa, qb, qc]: [f32; 7],
) -> Option<(f32, Vec3)> {
    let h = qb * qb - qa * qc;
    if h < 0.0 {
        return None;
    }
    // The side of the infinite cylinder; `y` is the hit's coordinate along the axis (times
    // |ba|). Outside [0, baba] the ray can only hit the end cap on that side.
    let y = if qa > 1e-12 * baba * dd {
        let t = (-qb - h.sqrt()) / qa;
        let y = baoa + t * bard;
        if y > 0.0 && y < baba {
            if t <= t_min || t >= t_max {
                return None;
            }
            let p = oa + d * t;
            return Some((t, (p - ba * (y / baba)) / r));
        }
        y
    } else {
        // Parallel to the axis: the first cap along the ray.
        if bard > 0.0 { -1.0 } else { baba + 1.0 }
    };
    // An end cap: the sphere at a or at b.
    let c = if y <= 0.0 { a } else { b };
    let oc = o - c;
    let bb = oc.dot(d);
    let cc = oc.dot(oc) - r * r;
    let disc = bb * bb - dd * cc;
    if disc < 0.0 {
        return None;
    }
    let t = (-bb - disc.sqrt()) / dd;
    if t <= t_min || t >= t_max {
        return None;
    }
    Some((t, (oc + d * t) / r))
}

/// The slab test of a box in its own frame.
#[inline(always)]
fn cuboid_tail(
    lo: Vec3,
    ld: Vec3,
    half_extents: Vec3,
    rotation: Mat3,
    t_min: f32,
    t_max: f32,
) -> Option<(f32, Vec3)> {
    let inv = ld.recip();
    let t1 = (-half_extents - lo) * inv;
    let t2 = (half_extents - lo) * inv;
    let tn = t1.min(t2);
    let tf = t1.max(t2);
    let t_near = tn.max_element();
    let t_far = tf.min_element();
    if t_near > t_far || t_near <= t_min || t_near >= t_max {
        return None;
    }
    // The face of the largest entry time is the one hit.
    let n_local = if tn.x >= tn.y && tn.x >= tn.z {
        Vec3::new(-ld.x.signum(), 0.0, 0.0)
    } else if tn.y >= tn.z {
        Vec3::new(0.0, -ld.y.signum(), 0.0)
    } else {
        Vec3::new(0.0, 0.0, -ld.z.signum())
    };
    Some((t_near, rotation * n_local))
}

/// A shape with a colour; `target` marks the tracked person's parts (the mask).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Primitive {
    /// Its shape.
    pub shape: Shape,
    /// sRGB colour.
    pub color: [u8; 3],
    /// Whether it belongs to the target (drawn into the mask).
    pub target: bool,
}

/// The ground's procedural texture.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "kind", deny_unknown_fields)]
pub enum GroundTexture {
    /// Grass-like multi-octave value noise (two greens with brown patches), `seed` selects it.
    Grass {
        /// Noise seed.
        seed: u64,
    },
    /// A checkerboard of two colours.
    Tiles {
        /// Tile edge, m.
        size: f32,
        /// First colour.
        a: [u8; 3],
        /// Second colour.
        b: [u8; 3],
    },
}

impl GroundTexture {
    /// A random ground for augmentation: grass with a random seed (three in four) or tiles
    /// of random size and colours.
    pub fn random(rng: &mut impl rand::Rng) -> Self {
        Self::random_with_tiles(rng, 0.25)
    }

    /// [`GroundTexture::random`] with tiles drawn with probability `tiles_share` (clamped to
    /// [0, 1]) and grass otherwise; the same draws as `random` at 0.25.
    pub fn random_with_tiles(rng: &mut impl rand::Rng, tiles_share: f32) -> Self {
        if rng.random::<f32>() < 1.0 - tiles_share.clamp(0.0, 1.0) {
            GroundTexture::Grass { seed: rng.random() }
        } else {
            let mut c = || [rng.random::<u8>(), rng.random::<u8>(), rng.random::<u8>()];
            let (a, b) = (c(), c());
            GroundTexture::Tiles {
                size: 0.25 + 1.75 * rng.random::<f32>(),
                a,
                b,
            }
        }
    }
}

impl Default for GroundTexture {
    fn default() -> Self {
        GroundTexture::Grass { seed: 0 }
    }
}

/// A directional light with an ambient term.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Light {
    /// Direction towards the light (world, need not be normalised).
    pub direction: [f32; 3],
    /// Diffuse intensity.
    pub intensity: f32,
    /// Ambient intensity.
    pub ambient: f32,
}

impl Light {
    /// A random light for augmentation: the sun anywhere 15 to 90 degrees above the horizon,
    /// diffuse intensity in [0.3, 0.9], ambient in [0.2, 0.6].
    pub fn random(rng: &mut impl rand::Rng) -> Self {
        let azimuth = std::f32::consts::TAU * rng.random::<f32>();
        let elevation = (15.0 + 75.0 * rng.random::<f32>()).to_radians();
        let (se, ce) = elevation.sin_cos();
        Self {
            direction: [ce * azimuth.cos(), ce * azimuth.sin(), se],
            intensity: 0.3 + 0.6 * rng.random::<f32>(),
            ambient: 0.2 + 0.4 * rng.random::<f32>(),
        }
    }
}

impl Default for Light {
    /// A high sun from the south-west.
    fn default() -> Self {
        Self {
            direction: [-0.4, -0.3, 1.0],
            intensity: 0.7,
            ambient: 0.45,
        }
    }
}

/// Sky colours, sRGB.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Sky {
    /// At the horizon.
    pub horizon: [u8; 3],
    /// Straight up.
    pub zenith: [u8; 3],
}

impl Default for Sky {
    fn default() -> Self {
        Self {
            horizon: [200, 220, 240],
            zenith: [90, 140, 220],
        }
    }
}

/// Everything a frame shows. Ground texture changes take effect when the renderer is
/// (re)built or [`crate::CpuRenderer::set_ground`] is called; the rest is read every frame.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Scene {
    /// The ground (plane z = 0) texture.
    pub ground: GroundTexture,
    /// The sky.
    pub sky: Sky,
    /// The light.
    pub light: Light,
    /// Static distractors and the target's parts.
    pub primitives: Vec<Primitive>,
}

impl Scene {
    /// Replaces the target's primitives with `parts` (each marked `target`; the other
    /// primitives are kept). Allocates nothing once the vector has grown.
    pub fn set_target(&mut self, parts: impl IntoIterator<Item = Primitive>) {
        self.primitives.retain(|p| !p.target);
        self.primitives
            .extend(parts.into_iter().map(|p| Primitive { target: true, ..p }));
    }

    /// Adds a tree: a brown trunk and a green crown, standing at `(x, y)`.
    pub fn add_tree(&mut self, x: f32, y: f32, height: f32) {
        let base = Vec3::new(x, y, 0.0);
        let trunk_top = base + Vec3::Z * (0.6 * height);
        self.primitives.push(Primitive {
            shape: Shape::Capsule {
                a: base + Vec3::Z * 0.05,
                b: trunk_top,
                radius: 0.06 * height.max(0.5),
            },
            color: [110, 80, 50],
            target: false,
        });
        self.primitives.push(Primitive {
            shape: Shape::Sphere {
                center: trunk_top + Vec3::Z * (0.15 * height),
                radius: 0.3 * height,
            },
            color: [40, 110, 45],
            target: false,
        });
    }

    /// Adds an axis-aligned box standing on the ground.
    pub fn add_box(&mut self, x: f32, y: f32, half_extents: Vec3, color: [u8; 3]) {
        self.primitives.push(Primitive {
            shape: Shape::Cuboid {
                center: Vec3::new(x, y, half_extents.z),
                half_extents,
                rotation: Mat3::IDENTITY,
            },
            color,
            target: false,
        });
    }

    /// Adds a vertical post.
    pub fn add_post(&mut self, x: f32, y: f32, height: f32, color: [u8; 3]) {
        self.primitives.push(Primitive {
            shape: Shape::Capsule {
                a: Vec3::new(x, y, 0.05),
                b: Vec3::new(x, y, height),
                radius: 0.05,
            },
            color,
            target: false,
        });
    }

    /// Checks every primitive (finite, positive sizes) and the light.
    pub fn validate(&self) -> Result<()> {
        if !self.primitives.iter().all(|p| p.shape.is_finite()) {
            return Err(Error::NonFinite("scene primitive"));
        }
        let l = &self.light;
        if !(l.direction.iter().all(|v| v.is_finite())
            && l.intensity.is_finite()
            && l.ambient.is_finite())
        {
            return Err(Error::NonFinite("light"));
        }
        Ok(())
    }
}
