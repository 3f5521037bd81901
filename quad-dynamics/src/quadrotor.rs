//! [`Quadrotor`]: the rigid-body model of RotorPy's `Multirotor` with RK4 integration and
//! ground contact.

use serde::{Deserialize, Serialize};

use crate::dynamics::{Dynamics, StepReport};
use crate::error::{Error, Result};
use crate::math::{Mat3, Quat, Real, UnitQuat, Vec3, tilt_of, yaw_of};
use crate::params::QuadParams;
use crate::state::{MotorCommand, State};

/// How the state is advanced over one substep.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Integrator {
    /// Classic fourth-order Runge-Kutta (four derivative evaluations per substep).
    #[default]
    Rk4,
    /// Semi-implicit (symplectic) Euler: one evaluation per substep, first order.
    SemiImplicitEuler,
}

/// Ground contact with the plane `z = height`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GroundContact {
    /// Whether the ground exists. Without it the vehicle falls forever.
    pub enabled: bool,
    /// Height of the ground plane, m.
    pub height: Real,
    /// Touching down faster than this vertical speed is a crash, m/s.
    pub crash_speed: Real,
    /// Touching down with a tilt above this angle is a crash, rad.
    pub crash_tilt: Real,
    /// Fraction of the horizontal velocity removed per substep in contact (0..1).
    pub friction: Real,
}

impl Default for GroundContact {
    fn default() -> Self {
        Self {
            enabled: true,
            height: 0.0,
            crash_speed: 1.5,
            crash_tilt: 1.0,
            friction: 0.3,
        }
    }
}

/// Simulator settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SimConfig {
    /// Largest integration substep, s. A step of `dt` is split into `ceil(dt / substep)`
    /// equal substeps.
    pub substep: Real,
    /// The integration scheme.
    pub integrator: Integrator,
    /// Aerodynamic forces (parasitic drag, rotor drag, translational lift) on or off.
    pub aero: bool,
    /// Ground contact.
    pub ground: GroundContact,
}

impl Default for SimConfig {
    fn default() -> Self {
        Self {
            substep: 0.002,
            integrator: Integrator::Rk4,
            aero: true,
            ground: GroundContact::default(),
        }
    }
}

impl SimConfig {
    /// Checks the settings.
    pub fn validate(&self) -> Result<()> {
        if !(self.substep.is_finite() && self.substep > 0.0 && self.substep <= 0.1) {
            return Err(Error::InvalidConfig {
                name: "substep",
                reason: format!("must be in (0, 0.1] s, got {}", self.substep),
            });
        }
        let g = &self.ground;
        if !g.height.is_finite() {
            return Err(Error::InvalidConfig {
                name: "ground.height",
                reason: "must be finite".into(),
            });
        }
        if !(g.crash_speed.is_finite() && g.crash_speed > 0.0) {
            return Err(Error::InvalidConfig {
                name: "ground.crash_speed",
                reason: "must be finite and positive".into(),
            });
        }
        if !(g.crash_tilt.is_finite() && g.crash_tilt > 0.0) {
            return Err(Error::InvalidConfig {
                name: "ground.crash_tilt",
                reason: "must be finite and positive".into(),
            });
        }
        if !(0.0..=1.0).contains(&g.friction) {
            return Err(Error::InvalidConfig {
                name: "ground.friction",
                reason: "must be in [0, 1]".into(),
            });
        }
        Ok(())
    }
}

/// The integrated state with a free (not yet renormalised) quaternion.
#[derive(Clone, Copy)]
struct Flat {
    p: Vec3,
    v: Vec3,
    q: Quat,
    w: Vec3,
    r: [Real; 4],
}

/// Time derivative of the state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StateDerivative {
    /// Velocity, world frame, m/s.
    pub position: Vec3,
    /// Linear acceleration, world frame, m/s^2.
    pub velocity: Vec3,
    /// Quaternion derivative `q_dot = q * (0, w) / 2`.
    pub attitude: Quat,
    /// Angular acceleration, body frame, rad/s^2.
    pub body_rates: Vec3,
    /// Rotor accelerations, rad/s^2.
    pub rotor_speeds: [Real; 4],
}

impl Flat {
    fn from_state(s: &State) -> Self {
        Self {
            p: s.position,
            v: s.velocity,
            q: *s.attitude.quaternion(),
            w: s.body_rates,
            r: s.rotor_speeds,
        }
    }

    #[inline(always)]
    fn add(&self, d: &StateDerivative, h: Real) -> Self {
        let mut r = self.r;
        for (ri, di) in r.iter_mut().zip(d.rotor_speeds) {
            *ri += h * di;
        }
        Self {
            p: self.p + d.position * h,
            v: self.v + d.velocity * h,
            q: self.q + d.attitude * h,
            w: self.w + d.body_rates * h,
            r,
        }
    }
}

/// The rotation matrix of `q / |q|`.
#[inline(always)]
#[rustfmt::skip]
fn rotation_of(q: &Quat) -> Mat3 {
    let (w, x, y, z) = (q.w, q.i, q.j, q.k);
    let s = 2.0 / (w * w + x * x + y * y + z * z);
    let (xx, yy, zz) = (s * x * x, s * y * y, s * z * z);
    let (xy, xz, yz) = (s * x * y, s * x * z, s * y * z);
    let (wx, wy, wz) = (s * w * x, s * w * y, s * w * z);
    Mat3::new(
        1.0 - yy - zz, xy - wz, xz + wy,
        xy + wz, 1.0 - xx - zz, yz - wx,
        xz - wy, yz + wx, 1.0 - xx - yy,
    )
}

/// A quadrotor: parameters, settings and the current state.
///
/// The model is RotorPy's `Multirotor` with `cmd_motor_speeds` (Eq. numbers refer to no
/// equation of the tracking paper; this is its Fig. 1 plant): per-rotor thrust
/// `k_eta w_i^2` along body z, reaction torque `dir_i k_m w_i^2` about body z, first-order
/// motor lag, gravity, Newton-Euler rigid-body dynamics with the full inertia tensor and,
/// optionally, RotorPy's aerodynamics.
#[derive(Debug, Clone)]
pub struct Quadrotor {
    params: QuadParams,
    config: SimConfig,
    state: State,
    time: Real,
    crashed: bool,
    on_ground: bool,
    last_cmd: [Real; 4],
    // Cached derived quantities.
    inertia: Mat3,
    inv_inertia: Mat3,
    rotor_pos: [Vec3; 4],
    rotor_dir: [Real; 4],
    inv_tau: Real,
}

impl Quadrotor {
    /// Builds a simulator; parameters and settings are validated. The vehicle starts at rest
    /// at the origin with its rotors stopped.
    pub fn new(params: QuadParams, config: SimConfig) -> Result<Self> {
        params.validate()?;
        config.validate()?;
        let inertia = params.inertia();
        let inv_inertia = inertia
            .try_inverse()
            .ok_or_else(|| Error::InvalidParameter {
                name: "inertia".into(),
                reason: "tensor is singular".into(),
            })?;
        Ok(Self {
            rotor_pos: params.rotor_positions(),
            rotor_dir: params.rotors.map(|r| Real::from(r.direction)),
            inv_tau: 1.0 / params.tau_m,
            inertia,
            inv_inertia,
            config,
            state: State::default(),
            time: 0.0,
            crashed: false,
            on_ground: false,
            last_cmd: [0.0; 4],
            params,
        })
    }

    /// A simulator with default settings, hovering at `position`.
    pub fn hovering(params: QuadParams, position: Vec3) -> Result<Self> {
        let mut q = Self::new(params, SimConfig::default())?;
        let s = State::hover(&q.params, position);
        q.reset(s)?;
        Ok(q)
    }

    /// The vehicle's parameters.
    pub fn params(&self) -> &QuadParams {
        &self.params
    }

    /// The simulator settings.
    pub fn config(&self) -> &SimConfig {
        &self.config
    }

    /// Simulated time since the last reset, s.
    pub fn time(&self) -> Real {
        self.time
    }

    /// Whether the vehicle has crashed since the last reset.
    pub fn crashed(&self) -> bool {
        self.crashed
    }

    /// Whether the vehicle touched the ground in the last substep.
    pub fn on_ground(&self) -> bool {
        self.on_ground
    }

    /// The last (clamped) rotor-speed command, rad/s.
    pub fn last_command(&self) -> [Real; 4] {
        self.last_cmd
    }

    /// Replaces the state (validated), resets time, crash flag and last command (to the
    /// state's rotor speeds).
    pub fn reset(&mut self, state: State) -> Result<()> {
        state.validate()?;
        self.state = state;
        self.time = 0.0;
        self.crashed = false;
        self.on_ground = false;
        self.last_cmd = state.rotor_speeds;
        Ok(())
    }

    /// Linear acceleration of the centre of mass at the current state under the last
    /// command, world frame, m/s^2 (the ground's normal force included while in contact).
    pub fn acceleration(&self) -> Vec3 {
        let d = self.derivative(&self.state, &self.last_cmd);
        if self.on_ground {
            Vec3::zeros()
        } else {
            d.velocity
        }
    }

    /// Time derivative of `state` under the rotor-speed command `cmd` (rad/s, used as
    /// given: clamp it first with [`MotorCommand::clamped`]).
    pub fn derivative(&self, state: &State, cmd: &[Real; 4]) -> StateDerivative {
        self.flat_derivative(&Flat::from_state(state), cmd)
    }

    #[inline(always)]
    fn flat_derivative(&self, x: &Flat, cmd: &[Real; 4]) -> StateDerivative {
        let p = &self.params;
        // Rotation matrix of the (possibly not yet normalised) stage quaternion, without a
        // square root: R = I + s [2 terms] with s = 2 / |q|^2.
        let rot = rotation_of(&x.q);
        let mut force = Vec3::zeros();
        let mut moment = Vec3::zeros();
        let mut yaw = 0.0;
        if self.config.aero {
            let a = &p.aero;
            let vb = rot.transpose() * x.v;
            let speed = vb.norm();
            // Parasitic drag at the centre of mass: D = -|v_b| diag(c_D) v_b.
            force += -speed * Vec3::new(a.c_dx * vb.x, a.c_dy * vb.y, a.c_dz * vb.z);
            for i in 0..4 {
                let w = x.r[i];
                let ri = &self.rotor_pos[i];
                let vl = vb + x.w.cross(ri);
                // Rotor drag (H force) at the hub, and translational lift.
                let thrust = p.k_eta * w * w + a.k_h * (vl.x * vl.x + vl.y * vl.y);
                let f = Vec3::new(
                    -w * a.k_d * vl.x,
                    -w * a.k_d * vl.y,
                    thrust - w * a.k_z * vl.z,
                );
                force += f;
                moment += ri.cross(&f);
                yaw += self.rotor_dir[i] * p.k_m * w * w;
            }
        } else {
            let mut fz = 0.0;
            for i in 0..4 {
                let w2 = x.r[i] * x.r[i];
                let t = p.k_eta * w2;
                let ri = &self.rotor_pos[i];
                fz += t;
                // r x (0, 0, t) = (r_y t, -r_x t, 0)
                moment.x += ri.y * t;
                moment.y -= ri.x * t;
                yaw += self.rotor_dir[i] * p.k_m * w2;
            }
            force.z = fz;
        }
        moment.z += yaw;
        let mut acc = if self.config.aero {
            rot * force
        } else {
            rot.column(2) * force.z
        } / p.mass;
        acc.z -= p.gravity;
        // Euler's equations: I w_dot = M - w x (I w).
        let w_dot = self.inv_inertia * (moment - x.w.cross(&(self.inertia * x.w)));
        // q_dot = q * (0, w) / 2 (body rates in the body frame).
        let q_dot = x.q * Quat::from_imag(x.w) * 0.5;
        let mut r_dot = [0.0; 4];
        for i in 0..4 {
            r_dot[i] = (cmd[i] - x.r[i]) * self.inv_tau;
        }
        StateDerivative {
            position: x.v,
            velocity: acc,
            attitude: q_dot,
            body_rates: w_dot,
            rotor_speeds: r_dot,
        }
    }

    /// Advances the state by one substep `h` under an already clamped, finite command.
    ///
    /// This is the hot path [`Dynamics::step`] calls; it is public for benchmarks and for
    /// callers that run their own substep loop. It performs no validation.
    #[inline]
    pub fn substep(&mut self, cmd: &[Real; 4], h: Real) {
        let x = Flat::from_state(&self.state);
        let next = match self.config.integrator {
            Integrator::Rk4 => {
                let k1 = self.flat_derivative(&x, cmd);
                let k2 = self.flat_derivative(&x.add(&k1, 0.5 * h), cmd);
                let k3 = self.flat_derivative(&x.add(&k2, 0.5 * h), cmd);
                let k4 = self.flat_derivative(&x.add(&k3, h), cmd);
                let mut n = x;
                let c = h / 6.0;
                n.p += (k1.position + (k2.position + k3.position) * 2.0 + k4.position) * c;
                n.v += (k1.velocity + (k2.velocity + k3.velocity) * 2.0 + k4.velocity) * c;
                n.q += (k1.attitude + (k2.attitude + k3.attitude) * 2.0 + k4.attitude) * c;
                n.w += (k1.body_rates + (k2.body_rates + k3.body_rates) * 2.0 + k4.body_rates) * c;
                for i in 0..4 {
                    n.r[i] += (k1.rotor_speeds[i]
                        + 2.0 * (k2.rotor_speeds[i] + k3.rotor_speeds[i])
                        + k4.rotor_speeds[i])
                        * c;
                }
                n
            }
            Integrator::SemiImplicitEuler => {
                let k = self.flat_derivative(&x, cmd);
                let mut n = x;
                n.v += k.velocity * h;
                n.p += n.v * h;
                n.w += k.body_rates * h;
                n.q += x.q * Quat::from_imag(n.w) * (0.5 * h);
                for i in 0..4 {
                    n.r[i] += k.rotor_speeds[i] * h;
                }
                n
            }
        };
        let (lo, hi) = (self.params.rotor_speed_min, self.params.rotor_speed_max);
        self.state = State {
            position: next.p,
            velocity: next.v,
            attitude: UnitQuat::new_normalize(next.q),
            body_rates: next.w,
            rotor_speeds: next.r.map(|w| w.clamp(lo, hi)),
        };
        self.time += h;
        self.resolve_ground();
    }

    fn resolve_ground(&mut self) {
        let g = self.config.ground;
        self.on_ground = false;
        if !g.enabled || self.state.position.z >= g.height {
            return;
        }
        let s = &mut self.state;
        let impact = -s.velocity.z;
        if impact > g.crash_speed || tilt_of(&s.attitude) > g.crash_tilt {
            self.crashed = true;
        }
        s.position.z = g.height;
        s.velocity.z = s.velocity.z.max(0.0);
        s.velocity.x *= 1.0 - g.friction;
        s.velocity.y *= 1.0 - g.friction;
        // The landing gear levels the body and stops its rotation.
        s.attitude = UnitQuat::from_axis_angle(&Vec3::z_axis(), yaw_of(&s.attitude));
        s.body_rates = Vec3::zeros();
        self.on_ground = true;
    }
}

impl Dynamics for Quadrotor {
    fn state(&self) -> &State {
        &self.state
    }

    fn reset(&mut self, state: State) -> Result<()> {
        Quadrotor::reset(self, state)
    }

    fn params(&self) -> &QuadParams {
        Quadrotor::params(self)
    }

    fn acceleration(&self) -> Vec3 {
        Quadrotor::acceleration(self)
    }

    fn crashed(&self) -> bool {
        Quadrotor::crashed(self)
    }

    fn step(&mut self, cmd: &MotorCommand, dt: Real) -> Result<StepReport> {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(Error::InvalidTimeStep(dt));
        }
        let cmd = cmd.clamped(&self.params)?;
        let n = (dt / self.config.substep - 1e-9).ceil().max(1.0) as usize;
        let h = dt / n as Real;
        let before = (
            self.state,
            self.time,
            self.crashed,
            self.on_ground,
            self.last_cmd,
        );
        self.last_cmd = cmd;
        let mut touched = false;
        for _ in 0..n {
            self.substep(&cmd, h);
            touched |= self.on_ground;
        }
        if self.state.validate().is_err() {
            // Cannot happen for finite commands and valid parameters; keep the last good state.
            (
                self.state,
                self.time,
                self.crashed,
                self.on_ground,
                self.last_cmd,
            ) = before;
            return Err(Error::InvalidState(
                "integration produced a non-finite state".into(),
            ));
        }
        Ok(StepReport {
            on_ground: touched,
            crashed: self.crashed,
        })
    }
}
