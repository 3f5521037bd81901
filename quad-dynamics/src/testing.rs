//! Proptest strategies for states and commands (feature `testing`).

use proptest::prelude::*;

use crate::math::{Quat, Real, UnitQuat, Vec3};
use crate::params::QuadParams;
use crate::state::{MotorCommand, State};

/// A random unit quaternion (uniform enough for testing: a normalised 4-vector).
pub fn attitude() -> impl Strategy<Value = UnitQuat> {
    prop::array::uniform4(-1.0..1.0f64)
        .prop_filter("non-degenerate", |q| {
            q.iter().map(|v| v * v).sum::<f64>() > 1e-3
        })
        .prop_map(|[w, x, y, z]| UnitQuat::new_normalize(Quat::new(w, x, y, z)))
}

/// A vector with components in `[-scale, scale]`.
pub fn vec3(scale: Real) -> impl Strategy<Value = Vec3> {
    prop::array::uniform3(-scale..scale).prop_map(Vec3::from)
}

/// A state in the air with moderate velocities and rates and rotor speeds within limits.
pub fn state(params: &QuadParams) -> impl Strategy<Value = State> {
    let (lo, hi) = (params.rotor_speed_min, params.rotor_speed_max);
    (
        vec3(5.0),
        vec3(3.0),
        attitude(),
        vec3(5.0),
        prop::array::uniform4(lo..hi),
    )
        .prop_map(|(p, v, q, w, r)| State {
            position: p + Vec3::new(0.0, 0.0, 50.0),
            velocity: v,
            attitude: q,
            body_rates: w,
            rotor_speeds: r,
        })
}

/// A motor command anywhere in (and beyond) the vehicle's speed range.
pub fn command(params: &QuadParams) -> impl Strategy<Value = MotorCommand> {
    let hi = params.rotor_speed_max;
    prop::array::uniform4(-0.2 * hi..1.2 * hi).prop_map(MotorCommand::new)
}
