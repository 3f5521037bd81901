use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};

use crate::dynamics::Dynamics;
use crate::error::{Error, Result};
use crate::math::{Real, Vec3};

/// Noise model of the IMU: white Gaussian noise plus a constant bias on each axis.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ImuConfig {
    /// Standard deviation of the accelerometer noise per sample, m/s^2.
    pub accel_noise_std: Real,
    /// Standard deviation of the gyroscope noise per sample, rad/s.
    pub gyro_noise_std: Real,
    /// Constant accelerometer bias, body frame, m/s^2.
    pub accel_bias: [Real; 3],
    /// Constant gyroscope bias, body frame, rad/s.
    pub gyro_bias: [Real; 3],
}

impl ImuConfig {
    /// A typical MEMS IMU sampled at 500 Hz (MPU-6050 class densities: 400 ug/sqrt(Hz) and
    /// 0.005 deg/s/sqrt(Hz)).
    pub fn mems() -> Self {
        let rate: Real = 500.0;
        Self {
            accel_noise_std: 400e-6 * 9.81 * (rate / 2.0).sqrt(),
            gyro_noise_std: 0.005_f64.to_radians() * (rate / 2.0).sqrt(),
            accel_bias: [0.0; 3],
            gyro_bias: [0.0; 3],
        }
    }

    fn validate(&self) -> Result<()> {
        let ok = self.accel_noise_std.is_finite()
            && self.accel_noise_std >= 0.0
            && self.gyro_noise_std.is_finite()
            && self.gyro_noise_std >= 0.0
            && self
                .accel_bias
                .iter()
                .chain(&self.gyro_bias)
                .all(|v| v.is_finite());
        if ok {
            Ok(())
        } else {
            Err(Error::InvalidConfig {
                name: "imu",
                reason: "noise must be finite and non-negative, biases finite".into(),
            })
        }
    }
}

/// One IMU sample, body frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImuReading {
    /// Specific force (acceleration minus gravity, what an accelerometer measures), m/s^2.
    /// A vehicle at rest reads `(0, 0, +g)`.
    pub specific_force: Vec3,
    /// Angular velocity, rad/s.
    pub angular_velocity: Vec3,
}

/// An inertial measurement unit at the centre of mass.
#[derive(Debug, Clone)]
pub struct Imu {
    /// The noise model.
    pub config: ImuConfig,
    rng: ChaCha8Rng,
}

impl Imu {
    /// An IMU with the given noise model and seed.
    pub fn new(config: ImuConfig, seed: u64) -> Result<Self> {
        config.validate()?;
        Ok(Self {
            config,
            rng: ChaCha8Rng::seed_from_u64(seed),
        })
    }

    /// A noise-free IMU.
    pub fn ideal() -> Self {
        Self {
            config: ImuConfig::default(),
            rng: ChaCha8Rng::seed_from_u64(0),
        }
    }

    /// Samples the IMU at the vehicle's current state (acceleration under its last command).
    pub fn measure<D: Dynamics + ?Sized>(&mut self, quad: &D) -> ImuReading {
        let s = quad.state();
        let g = Vec3::new(0.0, 0.0, -quad.params().gravity);
        let f_world = quad.acceleration() - g;
        let c = self.config;
        let f = s.attitude.inverse() * f_world
            + Vec3::from(c.accel_bias)
            + self.noise(c.accel_noise_std);
        let w = s.body_rates + Vec3::from(c.gyro_bias) + self.noise(c.gyro_noise_std);
        ImuReading {
            specific_force: f,
            angular_velocity: w,
        }
    }

    fn noise(&mut self, std: Real) -> Vec3 {
        if std == 0.0 {
            return Vec3::zeros();
        }
        let mut n = || -> Real { StandardNormal.sample(&mut self.rng) };
        Vec3::new(n(), n(), n()) * std
    }
}
