//! Closed-loop tests of the cascaded controller on `quad-dynamics`: every test is a real
//! simulation that asserts numbers.

mod common;

use common::{DT, Loop, Sample};
use proptest::prelude::*;
use quad_dynamics::prelude::*;
use quad_pid::{Controller, SensorEstimator, SensorEstimatorConfig, Setpoint, StepMetrics};

fn series(samples: &[Sample], t0: f64, f: impl Fn(&Sample) -> f64) -> Vec<(f64, f64)> {
    samples.iter().map(|s| (s.t - t0, f(s))).collect()
}

fn max_alt_err(samples: &[Sample]) -> f64 {
    samples
        .iter()
        .map(|s| (s.altitude - 2.0).abs())
        .fold(0.0, f64::max)
}

#[test]
fn hover_at_2m_holds_within_2cm_for_30s() {
    for params in [QuadParams::hummingbird(), QuadParams::crazyflie()] {
        let mut l = Loop::new(&params);
        let s = l.run(&Setpoint::default(), 30.0);
        let err = max_alt_err(&s);
        assert!(err < 0.02, "{}: altitude error {err} m", params.name);
        let p = l.quad.state().position;
        assert!(
            p.xy().norm() < 0.02,
            "{}: horizontal drift {}",
            params.name,
            p.xy().norm()
        );
    }
}

#[test]
fn forward_step_reaches_90_percent_within_1_5s() {
    let params = QuadParams::hummingbird();
    let mut l = Loop::new(&params);
    l.run(&Setpoint::default(), 1.0);
    let t0 = l.t;
    let s = l.run(&Setpoint::new(0.8, 0.0), 8.0);
    let m = StepMetrics::compute(&series(&s, t0, |s| s.forward_speed), 0.0, 0.8, 0.02);
    let t90 = m.time_to_90.expect("reaches 90%");
    assert!(t90 < 1.5, "t90 {t90} s");
    assert!(m.overshoot < 0.2, "overshoot {}", m.overshoot);
    assert!(
        (m.steady_state - 0.8).abs() < 0.01,
        "steady state {}",
        m.steady_state
    );
    let err = max_alt_err(&s);
    assert!(err < 0.05, "altitude error during the step {err} m");
}

#[test]
fn yaw_rate_step_is_tracked_within_5_percent() {
    for params in [QuadParams::hummingbird(), QuadParams::crazyflie()] {
        let mut l = Loop::new(&params);
        l.run(&Setpoint::default(), 0.5);
        let t0 = l.t;
        let s = l.run(&Setpoint::new(0.0, 0.1), 6.0);
        let m = StepMetrics::compute(&series(&s, t0, |s| s.yaw_rate), 0.0, 0.1, 0.05);
        assert!(
            (m.steady_state - 0.1).abs() < 0.005,
            "{}: steady yaw rate {}",
            params.name,
            m.steady_state
        );
        assert!(max_alt_err(&s) < 0.02);
    }
}

#[test]
fn mass_error_of_20_percent_still_holds_altitude() {
    let nominal = QuadParams::hummingbird();
    for k in [0.8, 1.2] {
        let mut truth = nominal.clone();
        truth.mass *= k;
        let mut l = Loop::with_true_params(&nominal, &truth);
        let s = l.run(&Setpoint::new(0.5, 0.05), 15.0);
        // Steady state: the last 5 s.
        let tail: Vec<Sample> = s.iter().copied().filter(|x| x.t > 10.0).collect();
        let err = max_alt_err(&tail);
        assert!(err < 0.05, "mass x{k}: steady altitude error {err} m");
        assert!(!s.iter().any(|x| x.crashed));
    }
}

#[test]
fn noisy_sensors_degrade_gracefully() {
    // IMU (MEMS noise), 1 cm range noise, 0.5 deg attitude and 2 cm/s velocity error: the
    // altitude RMS error stays under 5 mm and the peak under 1.5 cm while flying (measured:
    // 1.0 mm RMS, 2.5 mm peak).
    let params = QuadParams::hummingbird();
    let mut l = Loop::new(&params);
    let mut est = SensorEstimator::new(SensorEstimatorConfig::noisy(), 3).unwrap();
    let scene = RangeScene::default();
    let s = l.run_with(&Setpoint::new(0.8, 0.1), 20.0, |q| {
        est.update(q, &scene, DT)
    });
    let tail: Vec<&Sample> = s.iter().filter(|x| x.t > 2.0).collect();
    let rms =
        (tail.iter().map(|x| (x.altitude - 2.0).powi(2)).sum::<f64>() / tail.len() as f64).sqrt();
    let peak = tail
        .iter()
        .map(|x| (x.altitude - 2.0).abs())
        .fold(0.0, f64::max);
    let v = tail.iter().map(|x| x.forward_speed).sum::<f64>() / tail.len() as f64;
    println!(
        "noisy sensors: altitude rms {rms:.4} m, peak {peak:.4} m, mean forward speed {v:.3} m/s"
    );
    assert!(rms < 0.005, "rms {rms}");
    assert!(peak < 0.015, "peak {peak}");
    assert!((v - 0.8).abs() < 0.05, "mean forward speed {v}");
}

#[test]
fn nan_setpoints_are_typed_errors() {
    let params = QuadParams::hummingbird();
    let mut l = Loop::new(&params);
    let est = quad_pid::StateEstimate::from_state(l.quad.state());
    let err = l
        .ctrl
        .update(&est, &Setpoint::new(f64::NAN, 0.0), DT)
        .unwrap_err();
    assert!(
        matches!(
            err,
            quad_pid::Error::NonFiniteSetpoint {
                field: "forward_speed",
                ..
            }
        ),
        "{err}"
    );
    assert!(l.ctrl.update(&est, &Setpoint::new(0.0, 0.0), 0.0).is_err());
    let mut bad = est;
    bad.altitude = f64::INFINITY;
    assert!(l.ctrl.update(&bad, &Setpoint::default(), DT).is_err());
}

/// A piecewise-constant command sequence within the paper's limits (|V_fb| <= 0.8 m/s,
/// |V_yaw| <= 0.1 rad/s), each segment 0.2-2 s long.
fn command_sequence() -> impl Strategy<Value = Vec<(f64, f64, f64)>> {
    prop::collection::vec((-0.8..0.8f64, -0.1..0.1f64, 0.2..2.0f64), 1..8)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, ..ProptestConfig::default() })]

    #[test]
    fn random_command_sequences_never_crash_and_hold_altitude(seq in command_sequence()) {
        let params = QuadParams::hummingbird();
        let mut l = Loop::new(&params);
        for (v, r, d) in seq {
            let s = l.run(&Setpoint::new(v, r), d);
            prop_assert!(!s.iter().any(|x| x.crashed));
            let err = max_alt_err(&s);
            prop_assert!(err < 0.10, "altitude error {}", err);
        }
    }
}
