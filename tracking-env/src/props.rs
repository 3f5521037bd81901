//! The static props of a scene: [`Prop`] (a tree, a box, a post) and [`RandomProps`],
//! props drawn at random beside the target's path at every reset (a deviation for
//! training and probing variety; the paper's scenes hold only the person).

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use target_walker::glam::DVec2;
use target_walker::{PathSpec, WalkerConfig};

use crate::error::{Error, Result};

/// A static distractor.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "kind", deny_unknown_fields)]
pub enum Prop {
    /// A tree of `height` metres at `(x, y)`.
    Tree {
        /// Position, m.
        at: [f32; 2],
        /// Height, m.
        height: f32,
    },
    /// A box standing on the ground.
    Box {
        /// Position, m.
        at: [f32; 2],
        /// Half extents, m.
        half_extents: [f32; 3],
        /// sRGB colour.
        color: [u8; 3],
    },
    /// A vertical post.
    Post {
        /// Position, m.
        at: [f32; 2],
        /// Height, m.
        height: f32,
    },
}

/// How many props, and how far from the path, an episode's scene draws
/// (`[random_props]` in a scenario file).
///
/// The reference line is the start-end line of a random path (the offsets then start at
/// its `lateral_spread`, so no prop stands on any path it can draw) or the control
/// polygon of a waypoint path. Kinds are equally likely: trees 2-4.5 m, posts 1.5-3 m,
/// and person-sized boxes in random colours like the person's clothing.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RandomProps {
    /// Each episode draws a count uniform in `0..=max_count`.
    pub max_count: usize,
    /// Closest distance from the reference line, m.
    pub min_offset: f64,
    /// Farthest distance from the reference line, m.
    pub max_offset: f64,
}

impl Prop {
    /// Checks the prop: a finite position, finite positive sizes.
    pub fn validate(&self) -> Result<()> {
        let (at, sizes): (&[f32; 2], Vec<f32>) = match self {
            Prop::Tree { at, height } | Prop::Post { at, height } => (at, vec![*height]),
            Prop::Box {
                at, half_extents, ..
            } => (at, half_extents.to_vec()),
        };
        if !at.iter().all(|v| v.is_finite()) {
            return Err(Error::Config(format!("`at` must be finite, got {at:?}")));
        }
        if !sizes
            .iter()
            .all(|v| v.is_finite() && *v > 0.0 && *v <= 100.0)
        {
            return Err(Error::Config(format!(
                "sizes must be finite and in (0, 100] m, got {sizes:?}"
            )));
        }
        Ok(())
    }

    /// Whether a point at horizontal position `p` and height `z` is inside the prop's
    /// footprint (grown by `margin`, m) below its top.
    pub fn contains(&self, p: DVec2, z: f64, margin: f64) -> bool {
        match *self {
            Prop::Tree { at, height } => {
                // The crown: a sphere of radius 0.3 h at 0.75 h (Scene::add_tree).
                let h = height as f64;
                let c = DVec2::new(at[0] as f64, at[1] as f64);
                let d = (p - c).length().hypot(z - 0.75 * h);
                d < 0.3 * h + margin || ((p - c).length() < 0.06 * h + margin && z < 0.6 * h)
            }
            Prop::Post { at, height } => {
                let c = DVec2::new(at[0] as f64, at[1] as f64);
                (p - c).length() < 0.05 + margin && z < height as f64 + margin
            }
            Prop::Box {
                at, half_extents, ..
            } => {
                let [hx, hy, hz] = half_extents.map(|v| v as f64);
                (p.x - at[0] as f64).abs() < hx + margin
                    && (p.y - at[1] as f64).abs() < hy + margin
                    && z < 2.0 * hz + margin
            }
        }
    }
}

impl Default for RandomProps {
    fn default() -> Self {
        Self {
            max_count: 6,
            min_offset: 1.0,
            max_offset: 4.0,
        }
    }
}

impl RandomProps {
    /// Checks the settings.
    pub fn validate(&self) -> Result<()> {
        if !(self.min_offset.is_finite()
            && self.max_offset.is_finite()
            && 0.0 < self.min_offset
            && self.min_offset <= self.max_offset)
        {
            return Err(Error::Config(format!(
                "`random_props`: need 0 < min_offset <= max_offset, got {} and {}",
                self.min_offset, self.max_offset
            )));
        }
        if self.max_count > 64 {
            return Err(Error::Config("`random_props.max_count`: at most 64".into()));
        }
        Ok(())
    }

    /// The props of the episode with `seed` beside `walker`'s path (deterministic in the
    /// seed, and independent of the walker's own random draws).
    pub fn sample(&self, walker: &WalkerConfig, seed: u64) -> Result<Vec<Prop>> {
        self.validate()?;
        let (line, clearance) = reference_line(&walker.path);
        let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x00d1_57ac_7095);
        let n = rng.random_range(0..=self.max_count);
        let lens: Vec<f64> = line.windows(2).map(|w| (w[1] - w[0]).length()).collect();
        let total: f64 = lens.iter().sum();
        let mut props = Vec::with_capacity(n);
        for _ in 0..n {
            // A point along the line (past its end too: props behind the person), then a
            // perpendicular offset to one side.
            let (on, dir) = along(
                &line,
                &lens,
                rng.random::<f64>() * (total + self.max_offset),
            );
            let side = if rng.random::<bool>() { 1.0 } else { -1.0 };
            let off = clearance
                + self.min_offset
                + (self.max_offset - self.min_offset) * rng.random::<f64>();
            let p = on + dir.perp() * (side * off);
            let at = [p.x as f32, p.y as f32];
            let u = rng.random::<f32>();
            props.push(match rng.random_range(0..3) {
                0 => Prop::Tree {
                    at,
                    height: 2.0 + 2.5 * u,
                },
                1 => Prop::Post {
                    at,
                    height: 1.5 + 1.5 * u,
                },
                _ => Prop::Box {
                    at,
                    half_extents: [
                        0.15 + 0.25 * u,
                        0.15 + 0.25 * rng.random::<f32>(),
                        0.5 + 0.4 * rng.random::<f32>(),
                    ],
                    color: rng.random(),
                },
            });
        }
        Ok(props)
    }
}

/// The point at arc length `s` along the polyline `line` (segment lengths `lens`; past its
/// end, along the last segment) and the unit direction of its segment.
pub(crate) fn along(line: &[DVec2], lens: &[f64], mut s: f64) -> (DVec2, DVec2) {
    let mut k = 0;
    while k + 1 < lens.len() && s > lens[k] {
        s -= lens[k];
        k += 1;
    }
    let (a, b) = (line[k], line[k + 1]);
    let dir = if lens[k] > 0.0 {
        (b - a) / lens[k]
    } else {
        DVec2::X
    };
    (a + dir * s, dir)
}

/// The polyline props keep their distance from, and the extra clearance on top.
pub(crate) fn reference_line(path: &PathSpec) -> (Vec<DVec2>, f64) {
    match path {
        PathSpec::Hairpin(h) => {
            // Every leg lies along the first one's direction (within its spread), so the
            // line as far as the legs reach along it, widened by the turns and the spread's
            // sweep.
            let a = DVec2::from(h.start);
            let len = h.reach_along();
            (
                vec![a, a + DVec2::from_angle(h.heading) * len],
                h.reach() - len + len * h.heading_spread.abs().min(1.5).sin(),
            )
        }
        PathSpec::Random(r) => {
            let a = DVec2::from(r.start);
            (
                vec![a, a + DVec2::from_angle(r.heading) * r.length],
                r.lateral_spread,
            )
        }
        PathSpec::Waypoints { points } => {
            let mut pts: Vec<DVec2> = points.iter().map(|p| DVec2::from(*p)).collect();
            if pts.len() == 1 {
                pts.push(pts[0]);
            }
            (pts, 0.0)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;
    use target_walker::RandomPathConfig;

    fn distance_to_segment(p: DVec2, a: DVec2, b: DVec2) -> f64 {
        let ab = b - a;
        let t = if ab.length_squared() > 0.0 {
            ((p - a).dot(ab) / ab.length_squared()).clamp(0.0, 1.0)
        } else {
            0.0
        };
        (a + ab * t - p).length()
    }

    proptest! {
        #[test]
        fn props_keep_clear_of_every_random_path(
            seed in any::<u64>(),
            spread in 0.0f64..3.0,
            heading in -3.2f64..3.2,
            min_offset in 0.2f64..2.0,
            extra in 0.0f64..3.0,
        ) {
            let walker = WalkerConfig {
                path: PathSpec::Random(RandomPathConfig {
                    heading,
                    lateral_spread: spread,
                    ..RandomPathConfig::default()
                }),
                ..WalkerConfig::default()
            };
            let cfg = RandomProps { max_count: 8, min_offset, max_offset: min_offset + extra };
            let props = cfg.sample(&walker, seed).unwrap();
            prop_assert!(props.len() <= 8);
            prop_assert_eq!(&props, &cfg.sample(&walker, seed).unwrap());
            let a = DVec2::ZERO;
            let b = DVec2::from_angle(heading) * 10.0;
            for p in &props {
                let at = match *p {
                    Prop::Tree { at, .. } | Prop::Post { at, .. } | Prop::Box { at, .. } => at,
                };
                let at = DVec2::new(at[0] as f64, at[1] as f64);
                // Every control point, hence every path point, is within `spread` of the
                // line; the prop is at least `spread + min_offset` from it, up to the end
                // cap past the line's end.
                let d = distance_to_segment(at, a, b + DVec2::from_angle(heading) * (min_offset + extra));
                prop_assert!(d >= spread + min_offset - 1e-4, "distance {d}");
                prop_assert!(d <= spread + min_offset + extra + 1e-4, "distance {d}");
            }
        }
    }

    #[test]
    fn bad_offsets_are_errors() {
        let bad = RandomProps {
            min_offset: 2.0,
            max_offset: 1.0,
            ..RandomProps::default()
        };
        assert!(bad.validate().is_err());
        let nan = RandomProps {
            min_offset: f64::NAN,
            ..RandomProps::default()
        };
        assert!(nan.sample(&WalkerConfig::default(), 0).is_err());
    }
}
