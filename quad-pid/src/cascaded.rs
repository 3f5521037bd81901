//! [`CascadedController`]: altitude and horizontal velocity -> tilt and thrust -> attitude ->
//! body rates -> torques -> mixer.

use quad_dynamics::math::{Real, Vec3};
use quad_dynamics::nalgebra::Matrix3;
use quad_dynamics::{MotorCommand, QuadParams};
use serde::{Deserialize, Serialize};

use crate::controller::{Controller, Setpoint};
use crate::error::{Error, Result};
use crate::estimate::StateEstimate;
use crate::mixer::{Mixer, Wrench};
use crate::pid::{Pid, PidGains};

/// Gains and limits of the cascade, loop by loop (outer to inner).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CascadedGains {
    /// Altitude error (m) -> vertical-speed setpoint (m/s); its output limits bound the
    /// climb and descent rate.
    pub altitude: PidGains,
    /// Vertical-speed error (m/s) -> vertical acceleration (m/s^2).
    pub vertical_speed: PidGains,
    /// Horizontal-speed error in the yaw-aligned frame (m/s) -> horizontal acceleration
    /// (m/s^2); the same gains serve the forward and the lateral axis.
    pub velocity: PidGains,
    /// Attitude error (rad) -> body-rate setpoint (rad/s), the proportional gain.
    pub attitude_kp: Real,
    /// Largest roll/pitch rate setpoint, rad/s.
    pub max_rate: Real,
    /// Roll and pitch rate error (rad/s) -> angular acceleration (rad/s^2).
    pub rate_roll_pitch: PidGains,
    /// Yaw rate error (rad/s) -> angular acceleration (rad/s^2).
    pub rate_yaw: PidGains,
    /// Largest tilt of the thrust axis from vertical, rad.
    pub max_tilt: Real,
}

impl CascadedGains {
    /// Gains derived from the vehicle, not tuned per vehicle: torques are computed as
    /// `I alpha`, thrust as `m a`, so every loop is a unit-gain integrator whose gain is a
    /// bandwidth (1/s). The rate loop's bandwidth is `min(40, 0.7 / tau_m)` rad/s (crossover
    /// below the motor's pole, about 55 degrees of phase margin); each outer loop is a factor
    /// 3-4 slower than the loop it drives: attitude 1/4, vertical speed 1/3, horizontal
    /// speed 1/12 and altitude 1/9 of the rate bandwidth.
    pub fn for_vehicle(params: &QuadParams) -> Self {
        let w_rate = (0.7 / params.tau_m).min(40.0);
        let w_att = w_rate / 4.0;
        let w_vel = w_att / 3.0;
        let w_vz = w_rate / 3.0;
        let w_alt = w_vz / 3.0;
        let max_tilt: Real = 0.35;
        let a_max = params.gravity * max_tilt.tan();
        Self {
            altitude: PidGains {
                kp: w_alt,
                output_min: -1.0,
                output_max: 1.0,
                ..PidGains::default()
            },
            vertical_speed: PidGains::pi(w_vz, 0.25 * w_vz * w_vz, 0.5 * params.gravity),
            velocity: PidGains::pi(w_vel, 0.25 * w_vel * w_vel, a_max),
            attitude_kp: w_att,
            max_rate: 3.0,
            rate_roll_pitch: PidGains::pi(w_rate, 0.1 * w_rate * w_rate, 200.0),
            rate_yaw: PidGains::pi(w_rate / 2.0, 0.05 * w_rate * w_rate, 50.0),
            max_tilt,
        }
    }

    /// Checks every gain and limit.
    pub fn validate(&self) -> Result<()> {
        self.altitude.validate("altitude")?;
        self.vertical_speed.validate("vertical_speed")?;
        self.velocity.validate("velocity")?;
        self.rate_roll_pitch.validate("rate_roll_pitch")?;
        self.rate_yaw.validate("rate_yaw")?;
        for (name, v, hi) in [
            ("attitude_kp", self.attitude_kp, Real::INFINITY),
            ("max_rate", self.max_rate, Real::INFINITY),
            ("max_tilt", self.max_tilt, 1.2),
        ] {
            if !(v.is_finite() && v > 0.0 && v <= hi) {
                return Err(Error::InvalidGain {
                    name: name.into(),
                    reason: format!("must be in (0, {hi}], got {v}"),
                });
            }
        }
        Ok(())
    }

    /// Parses gains from TOML (unknown keys rejected) and validates them.
    pub fn from_toml_str(text: &str) -> Result<Self> {
        let g: Self = toml::from_str(text).map_err(|e| Error::Parse(e.to_string()))?;
        g.validate()?;
        Ok(g)
    }
}

/// Intermediate signals of the last update, for plots and tests.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct CascadeTrace {
    /// Vertical-speed setpoint, m/s.
    pub vz_setpoint: Real,
    /// Commanded acceleration, world frame, m/s^2 (gravity not included).
    pub accel_command: Vec3,
    /// Body-rate setpoint, rad/s.
    pub rate_setpoint: Vec3,
    /// Collective thrust, N.
    pub thrust: Real,
    /// Body torques, N m.
    pub torque: Vec3,
}

/// The paper's low-level controller: holds the altitude and tracks forward speed, lateral
/// speed and yaw rate, outputting four rotor-speed commands.
#[derive(Debug, Clone)]
pub struct CascadedController {
    gains: CascadedGains,
    mixer: Mixer,
    mass: Real,
    gravity: Real,
    inertia: Matrix3<Real>,
    altitude: Pid,
    vertical_speed: Pid,
    forward: Pid,
    lateral: Pid,
    rates: [Pid; 3],
    trace: CascadeTrace,
    tan_max_tilt: Real,
}

impl CascadedController {
    /// A controller for `params` with the derived gains of [`CascadedGains::for_vehicle`].
    pub fn new(params: &QuadParams) -> Result<Self> {
        Self::with_gains(params, CascadedGains::for_vehicle(params))
    }

    /// A controller for `params` with explicit gains.
    pub fn with_gains(params: &QuadParams, gains: CascadedGains) -> Result<Self> {
        params.validate()?;
        gains.validate()?;
        let rp = Pid::new_unchecked(gains.rate_roll_pitch);
        Ok(Self {
            mixer: Mixer::new(params)?,
            mass: params.mass,
            gravity: params.gravity,
            inertia: params.inertia(),
            altitude: Pid::new_unchecked(gains.altitude),
            vertical_speed: Pid::new_unchecked(gains.vertical_speed),
            forward: Pid::new_unchecked(gains.velocity),
            lateral: Pid::new_unchecked(gains.velocity),
            rates: [rp.clone(), rp, Pid::new_unchecked(gains.rate_yaw)],
            trace: CascadeTrace::default(),
            tan_max_tilt: gains.max_tilt.tan(),
            gains,
        })
    }

    /// The gains in use.
    pub fn gains(&self) -> &CascadedGains {
        &self.gains
    }

    /// Intermediate signals of the last update.
    pub fn trace(&self) -> &CascadeTrace {
        &self.trace
    }

    /// The wrench of one update (the step before the mixer).
    fn wrench(&mut self, est: &StateEstimate, sp: &Setpoint, dt: Real) -> Wrench {
        let g = self.gravity;
        let r_now = est.attitude.to_rotation_matrix().into_inner();
        // Heading: the body x axis projected on the ground plane (no trigonometry).
        let (mut cy, mut sy) = (r_now[(0, 0)], r_now[(1, 0)]);
        let h = (cy * cy + sy * sy).sqrt();
        if h > 1e-9 {
            let inv = 1.0 / h;
            cy *= inv;
            sy *= inv;
        } else {
            (cy, sy) = (1.0, 0.0);
        }
        // Altitude -> vertical speed -> vertical acceleration.
        let vz_sp = self.altitude.update(sp.altitude, est.altitude, dt, 0.0);
        let az = self.vertical_speed.update(vz_sp, est.velocity.z, dt, 0.0);
        // Horizontal velocity in the yaw-aligned frame -> acceleration.
        let v = est.velocity;
        let v_fwd = cy * v.x + sy * v.y;
        let v_lat = -sy * v.x + cy * v.y;
        let a_fwd = self.forward.update(sp.forward_speed, v_fwd, dt, 0.0);
        let a_lat = self.lateral.update(sp.lateral_speed, v_lat, dt, 0.0);
        let mut a_h = Vec3::new(cy * a_fwd - sy * a_lat, sy * a_fwd + cy * a_lat, 0.0);
        // Tilt limit: |a_h| <= (g + az) tan(max_tilt).
        let lift = (g + az).max(0.1 * g);
        let a_h_max = lift * self.tan_max_tilt;
        let n2 = a_h.norm_squared();
        if n2 > a_h_max * a_h_max {
            a_h *= a_h_max / n2.sqrt();
        }
        let a_des = Vec3::new(a_h.x, a_h.y, lift);
        // Desired attitude: thrust axis along a_des, heading kept.
        // (normalised with one division each: nalgebra's `normalize` divides per component)
        let z_b = a_des * (1.0 / a_des.norm());
        let x_c = Vec3::new(cy, sy, 0.0);
        let y_c = z_b.cross(&x_c);
        let y_b = y_c * (1.0 / y_c.norm());
        let x_b = y_b.cross(&z_b);
        let r_des = Matrix3::from_columns(&[x_b, y_b, z_b]);

        // Collective thrust: the desired force projected on the current thrust axis.
        let z_now = r_now.column(2).into_owned();
        let thrust = self.mass * a_des.dot(&z_now).max(0.0);
        // Attitude error on SO(3), e_R = vee(R_d^T R - R^T R_d) / 2 (the sine of the error
        // angle about its axis), -> rate setpoint, plus the commanded world yaw rate in body
        // axes (R^T e_z V_yaw).
        let m = r_des.transpose() * r_now;
        let e_r = Vec3::new(
            m[(2, 1)] - m[(1, 2)],
            m[(0, 2)] - m[(2, 0)],
            m[(1, 0)] - m[(0, 1)],
        ) * 0.5;
        let mut rate_sp = -e_r * self.gains.attitude_kp;
        let lim = self.gains.max_rate;
        rate_sp.x = rate_sp.x.clamp(-lim, lim);
        rate_sp.y = rate_sp.y.clamp(-lim, lim);
        rate_sp += r_now.row(2).transpose() * sp.yaw_rate;
        // Rates -> angular acceleration -> torque with the gyroscopic term.
        let w = est.body_rates;
        let mut alpha = Vec3::zeros();
        for i in 0..3 {
            alpha[i] = self.rates[i].update(rate_sp[i], w[i], dt, 0.0);
        }
        let torque = self.inertia * alpha + w.cross(&(self.inertia * w));
        self.trace = CascadeTrace {
            vz_setpoint: vz_sp,
            accel_command: Vec3::new(a_h.x, a_h.y, az),
            rate_setpoint: rate_sp,
            thrust,
            torque,
        };
        Wrench { thrust, torque }
    }
}

impl Controller for CascadedController {
    fn update(
        &mut self,
        estimate: &StateEstimate,
        setpoint: &Setpoint,
        dt: Real,
    ) -> Result<MotorCommand> {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(Error::InvalidTimeStep(dt));
        }
        setpoint.validate()?;
        estimate.validate()?;
        let w = self.wrench(estimate, setpoint, dt);
        Ok(self.mixer.mix(&w))
    }

    fn reset(&mut self) {
        self.altitude.reset();
        self.vertical_speed.reset();
        self.forward.reset();
        self.lateral.reset();
        for r in &mut self.rates {
            r.reset();
        }
        self.trace = CascadeTrace::default();
    }
}
