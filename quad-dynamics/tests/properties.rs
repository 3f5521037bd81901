//! Physical invariants of the model, checked over random states and commands.

use proptest::prelude::*;
use quad_dynamics::prelude::*;
use quad_dynamics::testing;
use quad_dynamics::{GroundContact, Integrator};

fn sim(params: &QuadParams, aero: bool, ground: bool) -> Quadrotor {
    let config = SimConfig {
        aero,
        ground: GroundContact {
            enabled: ground,
            ..GroundContact::default()
        },
        ..SimConfig::default()
    };
    Quadrotor::new(params.clone(), config).unwrap()
}

fn presets() -> impl Strategy<Value = QuadParams> {
    prop_oneof![
        Just(QuadParams::crazyflie()),
        Just(QuadParams::hummingbird())
    ]
}

fn bits(s: &State) -> Vec<u64> {
    let q = s.attitude.quaternion().coords;
    s.position
        .iter()
        .chain(s.velocity.iter())
        .chain(q.iter())
        .chain(s.body_rates.iter())
        .chain(s.rotor_speeds.iter())
        .map(|v| v.to_bits())
        .collect()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]

    #[test]
    fn hover_speed_holds_the_state_still(
        params in presets(), x in -10.0..10.0f64, y in -10.0..10.0f64, z in 0.5..20.0f64,
        yaw in -3.1..3.1f64, aero in any::<bool>(),
    ) {
        let mut quad = sim(&params, aero, true);
        let start = State::hover_with_yaw(&params, Vec3::new(x, y, z), yaw);
        quad.reset(start).unwrap();
        for _ in 0..100 {
            quad.step(&MotorCommand::hover(&params), 0.01).unwrap();
        }
        let s = quad.state();
        prop_assert!((s.position - start.position).norm() < 1e-9, "drift {}", (s.position - start.position).norm());
        prop_assert!(s.velocity.norm() < 1e-9);
        prop_assert!(s.body_rates.norm() < 1e-12);
        prop_assert!(s.attitude.angle_to(&start.attitude) < 1e-12);
    }

    #[test]
    fn quaternion_stays_normalised_and_nothing_is_nan(
        params in presets(),
        start in testing::state(&QuadParams::hummingbird()),
        cmds in prop::collection::vec(testing::command(&QuadParams::crazyflie()), 1..20),
        substep in 1e-4..0.01f64, dt in 1e-3..0.05f64, aero in any::<bool>(),
    ) {
        let config = SimConfig { substep, aero, ..SimConfig::default() };
        let mut quad = Quadrotor::new(params.clone(), config).unwrap();
        let mut s0 = start;
        s0.rotor_speeds = s0.rotor_speeds.map(|w| w.min(params.rotor_speed_max));
        quad.reset(s0).unwrap();
        for c in &cmds {
            // Commands are scaled to the vehicle's range; out-of-range values get clamped.
            let scaled = MotorCommand::new(c.rotor_speeds.map(|w| w / 2500.0 * params.rotor_speed_max));
            quad.step(&scaled, dt).unwrap();
            let s = quad.state();
            prop_assert!((s.attitude.quaternion().norm() - 1.0).abs() < 1e-12);
            prop_assert!(s.validate().is_ok());
            for w in s.rotor_speeds {
                prop_assert!(w >= params.rotor_speed_min && w <= params.rotor_speed_max);
            }
        }
    }

    #[test]
    fn symmetric_commands_give_no_rotation(
        params in presets(), w in 0.0..1.0f64, v in testing::vec3(3.0), yaw in -3.0..3.0f64,
    ) {
        // Aerodynamics off: with equal rotor speeds, thrust moments and reaction torques cancel.
        let mut quad = sim(&params, false, false);
        let mut s = State::hover_with_yaw(&params, Vec3::new(0.0, 0.0, 10.0), yaw);
        s.velocity = v;
        quad.reset(s).unwrap();
        let cmd = MotorCommand::uniform(w * params.rotor_speed_max);
        for _ in 0..50 {
            quad.step(&cmd, 0.01).unwrap();
        }
        prop_assert!(quad.state().body_rates.norm() < 1e-12);
        prop_assert!(quad.state().attitude.angle_to(&s.attitude) < 1e-12);
    }

    #[test]
    fn free_fall_matches_half_g_t_squared(params in presets(), t_end in 0.1..3.0f64, z0 in 0.0..100.0f64) {
        let mut quad = sim(&params, false, false);
        let mut s = State::hover(&params, Vec3::new(0.0, 0.0, z0));
        s.rotor_speeds = [params.rotor_speed_min; 4];
        quad.reset(s).unwrap();
        let n = 100;
        for _ in 0..n {
            quad.step(&MotorCommand::uniform(0.0), t_end / n as f64).unwrap();
        }
        let expected = z0 - 0.5 * params.gravity * t_end * t_end;
        prop_assert!((quad.state().position.z - expected).abs() < 1e-9);
        prop_assert!((quad.state().velocity.z + params.gravity * t_end).abs() < 1e-9);
    }

    #[test]
    fn angular_momentum_is_conserved_without_torque(
        w in testing::vec3(6.0), q in testing::attitude(), tilted_inertia in any::<bool>(),
    ) {
        // Rotors stopped, aerodynamics off: no torque acts. Use an asymmetric (and optionally
        // non-diagonal) inertia so that the gyroscopic term does real work.
        let mut params = QuadParams::hummingbird();
        params.ixx = 3.0e-3;
        params.iyy = 4.5e-3;
        params.izz = 7.0e-3;
        if tilted_inertia {
            params.ixy = 2.0e-4;
            params.ixz = -1.0e-4;
            params.iyz = 3.0e-4;
        }
        let mut quad = sim(&params, false, false);
        let s = State { attitude: q, body_rates: w, position: Vec3::new(0.0, 0.0, 100.0), ..State::default() };
        quad.reset(s).unwrap();
        let l0 = s.angular_momentum_world(&params);
        let e0 = s.kinetic_energy(&params);
        for _ in 0..100 {
            quad.step(&MotorCommand::uniform(0.0), 0.01).unwrap();
        }
        let s1 = *quad.state();
        let l1 = s1.angular_momentum_world(&params);
        let rot_e = |s: &State| 0.5 * s.body_rates.dot(&(params.inertia() * s.body_rates));
        prop_assert!((l1 - l0).norm() <= 1e-7 * l0.norm().max(1e-9), "L drift {}", (l1 - l0).norm());
        prop_assert!((rot_e(&s1) - rot_e(&s)).abs() <= 1e-7 * e0.max(1e-12));
    }

    #[test]
    fn yaw_torque_sign_matches_the_spin_directions(params in presets(), k in 0.01..0.1f64) {
        // Rotors with direction +1 (1 and 3) faster: positive (counter-clockwise) yaw torque.
        let mut quad = sim(&params, false, false);
        quad.reset(State::hover(&params, Vec3::new(0.0, 0.0, 10.0))).unwrap();
        let w = params.hover_rotor_speed();
        let faster_ccw = MotorCommand::new([w * (1.0 + k), w * (1.0 - k), w * (1.0 + k), w * (1.0 - k)]);
        quad.step(&faster_ccw, 0.1).unwrap();
        prop_assert!(quad.state().body_rates.z > 0.0);
        prop_assert!(quad.state().body_rates.xy().norm() < 1e-9 * quad.state().body_rates.z.abs().max(1.0));
        quad.reset(State::hover(&params, Vec3::new(0.0, 0.0, 10.0))).unwrap();
        let faster_cw = MotorCommand::new([w * (1.0 - k), w * (1.0 + k), w * (1.0 - k), w * (1.0 + k)]);
        quad.step(&faster_cw, 0.1).unwrap();
        prop_assert!(quad.state().body_rates.z < 0.0);
    }

    #[test]
    fn two_runs_from_one_state_are_identical(
        start in testing::state(&QuadParams::crazyflie()),
        cmds in prop::collection::vec(testing::command(&QuadParams::crazyflie()), 1..30),
        euler in any::<bool>(),
    ) {
        let params = QuadParams::crazyflie();
        let config = SimConfig {
            integrator: if euler { Integrator::SemiImplicitEuler } else { Integrator::Rk4 },
            ..SimConfig::default()
        };
        let run = || {
            let mut quad = Quadrotor::new(params.clone(), config).unwrap();
            quad.reset(start).unwrap();
            for c in &cmds {
                quad.step(c, 0.01).unwrap();
            }
            bits(quad.state())
        };
        prop_assert_eq!(run(), run());
    }
}

#[test]
fn a_hard_landing_is_a_crash_not_a_nan() {
    let params = QuadParams::hummingbird();
    let mut quad = sim(&params, true, true);
    quad.reset(State::hover(&params, Vec3::new(0.0, 0.0, 5.0)))
        .unwrap();
    let mut crashed = false;
    for _ in 0..300 {
        let r = quad.step(&MotorCommand::uniform(0.0), 0.01).unwrap();
        crashed |= r.crashed;
        assert!(quad.state().validate().is_ok());
        assert!(quad.state().position.z >= 0.0);
    }
    assert!(crashed && quad.crashed());
    assert!(quad.on_ground());
}

#[test]
fn a_gentle_touchdown_is_not_a_crash() {
    let params = QuadParams::hummingbird();
    let mut quad = sim(&params, true, true);
    let mut s = State::hover(&params, Vec3::new(0.0, 0.0, 0.05));
    s.velocity.z = -0.3;
    quad.reset(s).unwrap();
    for _ in 0..50 {
        quad.step(
            &MotorCommand::uniform(0.9 * params.hover_rotor_speed()),
            0.01,
        )
        .unwrap();
    }
    assert!(quad.on_ground());
    assert!(!quad.crashed());
}

#[test]
fn bad_commands_and_steps_are_typed_errors_and_leave_the_state() {
    let params = QuadParams::crazyflie();
    let mut quad = Quadrotor::hovering(params.clone(), Vec3::new(0.0, 0.0, 1.0)).unwrap();
    let before = *quad.state();
    let err = quad
        .step(&MotorCommand::new([1.0, f64::NAN, 1.0, 1.0]), 0.01)
        .unwrap_err();
    assert!(
        matches!(err, quad_dynamics::Error::NonFiniteCommand { index: 1, .. }),
        "{err}"
    );
    let err = quad
        .step(&MotorCommand::uniform(f64::INFINITY), 0.01)
        .unwrap_err();
    assert!(matches!(
        err,
        quad_dynamics::Error::NonFiniteCommand { index: 0, .. }
    ));
    for dt in [0.0, -0.01, f64::NAN, f64::INFINITY] {
        assert!(matches!(
            quad.step(&MotorCommand::hover(&params), dt),
            Err(quad_dynamics::Error::InvalidTimeStep(_))
        ));
    }
    assert_eq!(bits(quad.state()), bits(&before));
    // Out-of-range commands are clamped, not rejected.
    quad.step(&MotorCommand::uniform(1e9), 0.01).unwrap();
    assert!(
        quad.last_command()
            .iter()
            .all(|&w| w == params.rotor_speed_max)
    );
}

#[test]
fn invalid_settings_and_states_are_rejected() {
    let params = QuadParams::crazyflie();
    for substep in [0.0, -1.0, f64::NAN, 1.0] {
        let config = SimConfig {
            substep,
            ..SimConfig::default()
        };
        assert!(Quadrotor::new(params.clone(), config).is_err());
    }
    let mut quad = Quadrotor::new(params, SimConfig::default()).unwrap();
    let mut s = State::default();
    s.velocity.x = f64::NAN;
    assert!(matches!(
        quad.reset(s),
        Err(quad_dynamics::Error::InvalidState(_))
    ));
}

#[test]
fn imu_at_rest_reads_plus_g_and_range_reads_altitude() {
    use quad_dynamics::sensors::{Imu, RangeScene, RangeSensor, RangeSensorConfig};
    let params = QuadParams::hummingbird();
    let quad = Quadrotor::hovering(params.clone(), Vec3::new(1.0, 2.0, 2.0)).unwrap();
    let r = Imu::ideal().measure(&quad);
    assert!((r.specific_force - Vec3::new(0.0, 0.0, params.gravity)).norm() < 1e-9);
    assert!(r.angular_velocity.norm() < 1e-12);

    let scene = RangeScene::default();
    let mut range = RangeSensor::new(RangeSensorConfig::default(), 1).unwrap();
    let d = range.measure(quad.state(), &scene).unwrap();
    assert!((d - 2.0).abs() < 1e-12, "{d}");
    // Tilted by 0.3 rad: the beam is longer by 1/cos.
    let mut s = *quad.state();
    s.attitude = UnitQuat::from_axis_angle(&Vec3::x_axis(), 0.3);
    let d = range.measure(&s, &scene).unwrap();
    assert!((d - 2.0 / 0.3f64.cos()).abs() < 1e-12, "{d}");
    // A box under the vehicle is hit first.
    use quad_dynamics::parry3d::math::{Pose, Vector};
    use quad_dynamics::parry3d::shape::SharedShape;
    let scene = RangeScene {
        ground_height: 0.0,
        obstacles: vec![(
            Pose::from_translation(Vector::new(1.0, 2.0, 0.25)),
            SharedShape::cuboid(0.5, 0.5, 0.25),
        )],
    };
    let d = range.measure(quad.state(), &scene).unwrap();
    assert!((d - 1.5).abs() < 1e-9, "{d}");
    // Out of range reads nothing.
    let mut high = *quad.state();
    high.position.z = 100.0;
    assert!(range.measure(&high, &RangeScene::default()).is_none());
}

#[test]
fn noisy_imu_is_deterministic_per_seed() {
    use quad_dynamics::sensors::{Imu, ImuConfig};
    let params = QuadParams::hummingbird();
    let quad = Quadrotor::hovering(params, Vec3::new(0.0, 0.0, 2.0)).unwrap();
    let mut a = Imu::new(ImuConfig::mems(), 7).unwrap();
    let mut b = Imu::new(ImuConfig::mems(), 7).unwrap();
    let mut c = Imu::new(ImuConfig::mems(), 8).unwrap();
    let (ra, rb, rc) = (a.measure(&quad), b.measure(&quad), c.measure(&quad));
    assert_eq!(ra, rb);
    assert_ne!(ra, rc);
    assert!(
        Imu::new(
            ImuConfig {
                gyro_noise_std: -1.0,
                ..ImuConfig::default()
            },
            0
        )
        .is_err()
    );
}
