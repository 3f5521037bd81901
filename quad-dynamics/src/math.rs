//! Scalar and linear-algebra aliases used throughout the crate.
//!
//! Dynamics run in `f64`. The aliases re-export nalgebra types so that users of this crate
//! never fight a version skew: use `quad_dynamics::nalgebra` for anything else.

/// The scalar type of the simulator.
pub type Real = f64;
/// A 3-vector (metres, metres per second, radians per second... as documented per field).
pub type Vec3 = nalgebra::Vector3<Real>;
/// A 3x3 matrix.
pub type Mat3 = nalgebra::Matrix3<Real>;
/// A unit quaternion: the body-to-world rotation.
pub type UnitQuat = nalgebra::UnitQuaternion<Real>;
/// A (not necessarily unit) quaternion, used for derivatives.
pub type Quat = nalgebra::Quaternion<Real>;

/// Standard gravity, m/s^2 (the value RotorPy uses).
pub const STANDARD_GRAVITY: Real = 9.81;

/// The skew-symmetric matrix `[v]x` such that `[v]x w = v x w`.
#[inline]
pub fn hat(v: &Vec3) -> Mat3 {
    Mat3::new(0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0)
}

/// Yaw (heading about world z, radians, counter-clockwise positive) of a body-to-world rotation.
#[inline]
pub fn yaw_of(q: &UnitQuat) -> Real {
    // Heading of the body x axis projected on the ground plane.
    let x = q * Vec3::x();
    x.y.atan2(x.x)
}

/// Tilt angle (radians) between the body z axis and the world z axis.
#[inline]
pub fn tilt_of(q: &UnitQuat) -> Real {
    let z = q * Vec3::z();
    z.z.clamp(-1.0, 1.0).acos()
}
