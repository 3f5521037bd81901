use parry3d_f64::math::{Pose, Vector};
use parry3d_f64::query::{Ray, RayCast};
use parry3d_f64::shape::{HalfSpace, SharedShape};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::math::{Real, Vec3};
use crate::state::State;

/// What the range sensor can hit: the ground plane and any static obstacles.
#[derive(Clone)]
pub struct RangeScene {
    /// Height of the ground plane, m.
    pub ground_height: Real,
    /// Static obstacles (parry3d shapes with their world poses).
    pub obstacles: Vec<(Pose, SharedShape)>,
}

impl std::fmt::Debug for RangeScene {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RangeScene")
            .field("ground_height", &self.ground_height)
            .field("obstacles", &self.obstacles.len())
            .finish()
    }
}

impl Default for RangeScene {
    fn default() -> Self {
        Self {
            ground_height: 0.0,
            obstacles: Vec::new(),
        }
    }
}

impl RangeScene {
    /// The distance along a ray to the first hit within `max_range`, m.
    pub fn cast(&self, origin: Vec3, dir: Vec3, max_range: Real) -> Option<Real> {
        let ray = Ray::new(
            Vector::new(origin.x, origin.y, origin.z),
            Vector::new(dir.x, dir.y, dir.z),
        );
        let ground = HalfSpace::new(Vector::Z);
        let ground_pose = Pose::from_translation(Vector::new(0.0, 0.0, self.ground_height));
        let mut best = ground.cast_ray(&ground_pose, &ray, max_range, true);
        for (pose, shape) in &self.obstacles {
            let limit = best.unwrap_or(max_range);
            if let Some(t) = shape.cast_ray(pose, &ray, limit, true) {
                best = Some(best.map_or(t, |b: Real| b.min(t)));
            }
        }
        best
    }
}

/// Settings of the downward range sensor.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RangeSensorConfig {
    /// Shortest measurable distance, m; closer hits read as this value.
    pub min_range: Real,
    /// Longest measurable distance, m; beyond it the sensor reads nothing.
    pub max_range: Real,
    /// Standard deviation of the Gaussian noise, m.
    pub noise_std: Real,
    /// Mounting position on the body (FLU), m.
    pub offset: [Real; 3],
}

impl Default for RangeSensorConfig {
    /// 2 cm to 8 m, noise-free (set `noise_std` for a noisy sensor; a time-of-flight sensor
    /// of the VL53L1X class has about 0.01 m).
    fn default() -> Self {
        Self {
            min_range: 0.02,
            max_range: 8.0,
            noise_std: 0.0,
            offset: [0.0; 3],
        }
    }
}

/// A range finder looking along the body's -z axis.
#[derive(Debug, Clone)]
pub struct RangeSensor {
    /// The sensor's settings.
    pub config: RangeSensorConfig,
    rng: ChaCha8Rng,
}

impl RangeSensor {
    /// A sensor with the given settings and noise seed.
    pub fn new(config: RangeSensorConfig, seed: u64) -> Result<Self> {
        let c = &config;
        let ok = c.min_range.is_finite()
            && c.min_range >= 0.0
            && c.max_range.is_finite()
            && c.max_range > c.min_range
            && c.noise_std.is_finite()
            && c.noise_std >= 0.0
            && c.offset.iter().all(|v| v.is_finite());
        if !ok {
            return Err(Error::InvalidConfig {
                name: "range_sensor",
                reason: "need 0 <= min_range < max_range, finite non-negative noise, finite offset"
                    .into(),
            });
        }
        Ok(Self {
            config,
            rng: ChaCha8Rng::seed_from_u64(seed),
        })
    }

    /// The distance to the first surface along body -z, m, or `None` beyond `max_range`.
    pub fn measure(&mut self, state: &State, scene: &RangeScene) -> Option<Real> {
        let origin = state.position + state.attitude * Vec3::from(self.config.offset);
        let dir = state.attitude * -Vec3::z();
        let d = scene.cast(origin, dir, self.config.max_range)?;
        let noise: Real = if self.config.noise_std > 0.0 {
            let n: Real = StandardNormal.sample(&mut self.rng);
            n * self.config.noise_std
        } else {
            0.0
        };
        Some((d + noise).clamp(self.config.min_range, self.config.max_range))
    }
}
