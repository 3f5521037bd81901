//! [`Lighting`]: per-episode sun, ambient light, sky and ground (the `[lighting]` section of a
//! scenario; the paper's scenes keep one fixed light).

use cam_render::{GroundTexture, Light, Sky};
use rand::Rng;
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

/// Ranges each episode draws its light from, uniformly (deterministic in the episode seed).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Lighting {
    /// The sun's elevation above the horizon, degrees.
    pub sun_elevation_deg: [f32; 2],
    /// The sun's azimuth, degrees counter-clockwise from world x.
    pub sun_azimuth_deg: [f32; 2],
    /// Diffuse (sun) intensity.
    pub intensity: [f32; 2],
    /// Ambient intensity (low light: small values of both).
    pub ambient: [f32; 2],
    /// The sky's colours are the default sky's scaled by this factor.
    pub sky_brightness: [f32; 2],
    /// A new ground texture every episode (grass of a random seed, or random tiles).
    pub random_ground: bool,
    /// With `random_ground`, the share of episodes whose ground is tiles of random size
    /// and colours rather than grass.
    pub tiles_share: f32,
}

impl Default for Lighting {
    fn default() -> Self {
        Self {
            sun_elevation_deg: [15.0, 90.0],
            sun_azimuth_deg: [0.0, 360.0],
            intensity: [0.2, 0.9],
            ambient: [0.1, 0.6],
            sky_brightness: [0.4, 1.1],
            random_ground: true,
            tiles_share: 0.25,
        }
    }
}

/// One episode's light, sky and ground.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EpisodeLight {
    /// The sun and the ambient term.
    pub light: Light,
    /// The sky.
    pub sky: Sky,
    /// The ground, when it changes.
    pub ground: Option<GroundTexture>,
}

impl Lighting {
    /// Checks the ranges; errors name the key.
    pub fn validate(&self) -> Result<()> {
        for (k, [lo, hi], min, max) in [
            ("sun_elevation_deg", self.sun_elevation_deg, 1.0, 90.0),
            ("sun_azimuth_deg", self.sun_azimuth_deg, -360.0, 720.0),
            ("intensity", self.intensity, 0.0, 4.0),
            ("ambient", self.ambient, 0.0, 4.0),
            ("sky_brightness", self.sky_brightness, 0.0, 4.0),
        ] {
            if !(lo.is_finite() && hi.is_finite() && min <= lo && lo <= hi && hi <= max) {
                return Err(Error::Config(format!(
                    "`lighting.{k}`: need {min} <= low <= high <= {max}, got [{lo}, {hi}]"
                )));
            }
        }
        if !(self.tiles_share.is_finite() && (0.0..=1.0).contains(&self.tiles_share)) {
            return Err(Error::Config(format!(
                "`lighting.tiles_share`: need 0 <= share <= 1, got {}",
                self.tiles_share
            )));
        }
        Ok(())
    }

    /// Draws one episode's light.
    pub fn sample(&self, rng: &mut impl Rng) -> EpisodeLight {
        let mut u = |[lo, hi]: [f32; 2]| lo + (hi - lo) * rng.random::<f32>();
        let elevation = u(self.sun_elevation_deg).to_radians();
        let azimuth = u(self.sun_azimuth_deg).to_radians();
        let intensity = u(self.intensity);
        let ambient = u(self.ambient);
        let b = u(self.sky_brightness);
        let (se, ce) = elevation.sin_cos();
        let sky = Sky::default();
        let scale = |c: [u8; 3]| c.map(|v| (v as f32 * b).round().clamp(0.0, 255.0) as u8);
        EpisodeLight {
            light: Light {
                direction: [ce * azimuth.cos(), ce * azimuth.sin(), se],
                intensity,
                ambient,
            },
            sky: Sky {
                horizon: scale(sky.horizon),
                zenith: scale(sky.zenith),
            },
            ground: self
                .random_ground
                .then(|| GroundTexture::random_with_tiles(rng, self.tiles_share)),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    proptest! {
        #[test]
        fn drawn_lights_lie_in_their_ranges_and_repeat_per_seed(
            seed in any::<u64>(),
            e0 in 1.0f32..60.0,
            de in 0.0f32..30.0,
            a0 in 0.0f32..0.5,
            da in 0.0f32..0.5,
        ) {
            let cfg = Lighting {
                sun_elevation_deg: [e0, e0 + de],
                ambient: [a0, a0 + da],
                ..Lighting::default()
            };
            prop_assert!(cfg.validate().is_ok());
            let a = cfg.sample(&mut ChaCha8Rng::seed_from_u64(seed));
            let b = cfg.sample(&mut ChaCha8Rng::seed_from_u64(seed));
            prop_assert_eq!(a, b);
            let d = a.light.direction;
            let elev = d[2].atan2(d[0].hypot(d[1])).to_degrees();
            prop_assert!(elev >= e0 - 1e-3 && elev <= e0 + de + 1e-3, "{elev}");
            prop_assert!(a.light.ambient >= a0 && a.light.ambient <= a0 + da);
            prop_assert!(a.ground.is_some());
        }
    }

    proptest! {
        #[test]
        fn the_tiles_share_sets_the_ground_and_a_quarter_is_the_old_draw(seed in any::<u64>()) {
            let tiles = |share: f32| {
                let cfg = Lighting { tiles_share: share, ..Lighting::default() };
                cfg.sample(&mut ChaCha8Rng::seed_from_u64(seed)).ground
            };
            let all_tiles = matches!(tiles(1.0), Some(GroundTexture::Tiles { .. }));
            let all_grass = matches!(tiles(0.0), Some(GroundTexture::Grass { .. }));
            prop_assert!(all_tiles && all_grass);
            // The default share draws exactly what `GroundTexture::random` draws.
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            // The five ranges' draws come first.
            for _ in 0..5 {
                let _: f32 = rng.random();
            }
            prop_assert_eq!(tiles(0.25), Some(GroundTexture::random(&mut rng)));
        }
    }

    #[test]
    fn bad_ranges_name_their_key() {
        for (bad, key) in [
            (
                Lighting {
                    ambient: [0.5, 0.1],
                    ..Lighting::default()
                },
                "ambient",
            ),
            (
                Lighting {
                    intensity: [f32::NAN, 1.0],
                    ..Lighting::default()
                },
                "intensity",
            ),
            (
                Lighting {
                    sun_elevation_deg: [-5.0, 10.0],
                    ..Lighting::default()
                },
                "sun_elevation",
            ),
            (
                Lighting {
                    sky_brightness: [0.5, f32::INFINITY],
                    ..Lighting::default()
                },
                "sky",
            ),
            (
                Lighting {
                    tiles_share: 1.5,
                    ..Lighting::default()
                },
                "tiles_share",
            ),
        ] {
            let e = bad.validate().unwrap_err().to_string();
            assert!(e.contains(key), "{e}");
        }
    }
}
