//! The state estimate the controller consumes, and how sensors fill it.

use quad_dynamics::State;
use quad_dynamics::math::{Real, UnitQuat, Vec3, tilt_of};
use quad_dynamics::prelude::Dynamics;
use quad_dynamics::sensors::{Imu, ImuConfig, RangeScene, RangeSensor, RangeSensorConfig};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

/// What the low-level controller needs to know about the vehicle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StateEstimate {
    /// Body-to-world attitude.
    pub attitude: UnitQuat,
    /// Body rates, body frame, rad/s.
    pub body_rates: Vec3,
    /// Velocity, world frame ENU, m/s.
    pub velocity: Vec3,
    /// Height above the ground, m.
    pub altitude: Real,
}

impl StateEstimate {
    /// The exact estimate from the true state (altitude = z above a ground at z = 0).
    pub fn from_state(s: &State) -> Self {
        Self {
            attitude: s.attitude,
            body_rates: s.body_rates,
            velocity: s.velocity,
            altitude: s.position.z,
        }
    }

    /// Checks that every field is finite.
    pub fn validate(&self) -> Result<()> {
        let finite = |v: &Vec3| v.iter().all(|x| x.is_finite());
        if !self
            .attitude
            .quaternion()
            .coords
            .iter()
            .all(|x| x.is_finite())
        {
            return Err(Error::NonFiniteEstimate { field: "attitude" });
        }
        if !finite(&self.body_rates) {
            return Err(Error::NonFiniteEstimate {
                field: "body_rates",
            });
        }
        if !finite(&self.velocity) {
            return Err(Error::NonFiniteEstimate { field: "velocity" });
        }
        if !self.altitude.is_finite() {
            return Err(Error::NonFiniteEstimate { field: "altitude" });
        }
        Ok(())
    }
}

/// Noise and filter settings of [`SensorEstimator`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SensorEstimatorConfig {
    /// The IMU's noise model (its gyro gives the body rates, its accelerometer the vertical
    /// acceleration).
    pub imu: ImuConfig,
    /// The downward range sensor (altitude).
    pub range: RangeSensorConfig,
    /// Standard deviation of the attitude error of the attitude filter (AHRS), rad per axis.
    pub attitude_noise_std: Real,
    /// Standard deviation of the horizontal-velocity error (an optical-flow or VIO stand-in:
    /// the paper does not say how the velocity is obtained), m/s.
    pub velocity_noise_std: Real,
    /// Crossover frequency of the complementary filter that fuses range (low frequencies)
    /// and accelerometer (high frequencies) into altitude and vertical speed, rad/s.
    pub altitude_filter_bandwidth: Real,
}

impl Default for SensorEstimatorConfig {
    fn default() -> Self {
        Self {
            imu: ImuConfig::default(),
            range: RangeSensorConfig::default(),
            attitude_noise_std: 0.0,
            velocity_noise_std: 0.0,
            altitude_filter_bandwidth: 4.0,
        }
    }
}

impl SensorEstimatorConfig {
    /// A realistic noisy set: MEMS IMU, 1 cm range noise, 0.5 degree attitude error,
    /// 2 cm/s velocity error.
    pub fn noisy() -> Self {
        Self {
            imu: ImuConfig::mems(),
            range: RangeSensorConfig {
                noise_std: 0.01,
                ..RangeSensorConfig::default()
            },
            attitude_noise_std: 0.5_f64.to_radians(),
            velocity_noise_std: 0.02,
            altitude_filter_bandwidth: 4.0,
        }
    }
}

/// Fills a [`StateEstimate`] from the simulated IMU and range sensor.
///
/// Body rates come from the gyro; altitude and vertical speed from a second-order
/// complementary filter of the tilt-corrected range and the accelerometer's vertical
/// specific force; attitude and horizontal velocity are the truth plus Gaussian noise (an
/// AHRS and an optical-flow stand-in). With all noise at zero the estimate converges to the
/// truth.
#[derive(Debug, Clone)]
pub struct SensorEstimator {
    /// Settings.
    pub config: SensorEstimatorConfig,
    imu: Imu,
    range: RangeSensor,
    rng: ChaCha8Rng,
    z: Option<(Real, Real)>,
}

impl SensorEstimator {
    /// A new estimator; `seed` drives every noise source.
    pub fn new(config: SensorEstimatorConfig, seed: u64) -> Result<Self> {
        let ok = config.altitude_filter_bandwidth.is_finite()
            && config.altitude_filter_bandwidth > 0.0
            && config.attitude_noise_std.is_finite()
            && config.attitude_noise_std >= 0.0
            && config.velocity_noise_std.is_finite()
            && config.velocity_noise_std >= 0.0;
        if !ok {
            return Err(Error::InvalidGain {
                name: "sensor_estimator".into(),
                reason: "bandwidth must be positive, noise finite and non-negative".into(),
            });
        }
        Ok(Self {
            imu: Imu::new(config.imu, seed)?,
            range: RangeSensor::new(config.range, seed.wrapping_add(1))?,
            rng: ChaCha8Rng::seed_from_u64(seed.wrapping_add(2)),
            z: None,
            config,
        })
    }

    /// Forgets the filter state (call at episode start).
    pub fn reset(&mut self) {
        self.z = None;
    }

    fn gauss(&mut self, std: Real) -> Vec3 {
        if std == 0.0 {
            return Vec3::zeros();
        }
        let mut n = || -> Real { StandardNormal.sample(&mut self.rng) };
        Vec3::new(n(), n(), n()) * std
    }

    /// Samples the sensors and updates the estimate; `dt` is the time since the last call.
    pub fn update<D: Dynamics + ?Sized>(
        &mut self,
        quad: &D,
        scene: &RangeScene,
        dt: Real,
    ) -> StateEstimate {
        let s = *quad.state();
        let imu = self.imu.measure(quad);
        let att_err = self.gauss(self.config.attitude_noise_std);
        let attitude = UnitQuat::from_scaled_axis(att_err) * s.attitude;
        let mut velocity = s.velocity + self.gauss(self.config.velocity_noise_std);
        // Vertical acceleration from the accelerometer, rotated with the estimated attitude.
        let az = (attitude * imu.specific_force).z - quad.params().gravity;
        let tilt = tilt_of(&attitude);
        let measured_z = self.range.measure(&s, scene).map(|r| r * tilt.cos());
        let (z, vz) = match (self.z, measured_z) {
            (None, Some(m)) => (m, s.velocity.z),
            (None, None) => (s.position.z, s.velocity.z),
            (Some((z, vz)), m) => {
                // Complementary filter with critical damping at the crossover frequency.
                let w = self.config.altitude_filter_bandwidth;
                let (zp, vzp) = (z + vz * dt, vz + az * dt);
                match m {
                    Some(m) => {
                        let e = m - zp;
                        (zp + 2.0 * w * dt * e, vzp + w * w * dt * e)
                    }
                    None => (zp, vzp),
                }
            }
        };
        self.z = Some((z, vz));
        velocity.z = vz;
        StateEstimate {
            attitude,
            body_rates: imu.angular_velocity,
            velocity,
            altitude: z,
        }
    }
}
