//! The nearest other person in `StepInfo` and the oracle's clearance from people.

use proptest::prelude::*;
use tracking_env::{Oracle, Scenario, StepInfo, TrackingEnv};

fn shipped(name: &str) -> Scenario {
    Scenario::shipped(name).unwrap().unwrap()
}

#[test]
fn the_nearest_other_person_is_reported_only_where_there_are_others() {
    let mut alone = TrackingEnv::new(shipped("suite-single")).unwrap();
    let (_, info) = alone.reset(5).unwrap();
    assert_eq!(info.nearest_other, None);
    let sc = shipped("suite-distractors");
    let mut env = TrackingEnv::new(sc.clone()).unwrap();
    let mut oracle = Oracle::for_scenario(&sc);
    let (_, mut info) = env.reset(5).unwrap();
    for _ in 0..40 {
        let (d, bearing) = info.nearest_other.expect("the split has other people");
        assert!(d.is_finite() && bearing.abs() <= std::f64::consts::PI + 1e-12);
        // The nearest person of all is the target or this one.
        assert!(
            d >= info.nearest_person - 1e-9,
            "{d} < {}",
            info.nearest_person
        );
        assert!(
            (info.nearest_person - d.min(info.rho)).abs() < 1e-9,
            "nearest person {} is neither the target ({}) nor the other ({d})",
            info.nearest_person,
            info.rho
        );
        let step = env.step(&oracle.act(&info)).unwrap();
        info = step.info;
        if step.terminated || step.truncated {
            break;
        }
    }
}

#[test]
fn clearance_keys_are_checked() {
    let mut sc = shipped("suite-distractors");
    sc.oracle.k_clear = f64::NAN;
    assert!(sc.validate().is_err());
    sc.oracle.k_clear = 1.0;
    sc.oracle.clear_radius = -1.0;
    assert!(sc.validate().is_err());
}

proptest! {
    #[test]
    fn the_clearance_pushes_away_from_a_near_person_and_nothing_else(
        rho in 0.5f64..8.0,
        phi in -1.5f64..1.5,
        d in 0.0f64..4.0,
        bearing in -std::f64::consts::PI..std::f64::consts::PI,
        radius in 0.5f64..3.0,
        k in 0.1f64..3.0,
    ) {
        let sc = shipped("suite-distractors");
        let info = StepInfo { rho, phi, nearest_other: Some((d, bearing)), ..StepInfo::default() };
        let alone = StepInfo { nearest_other: None, ..info };
        // Off (every shipped scenario's gains): other people change nothing.
        let paper = Oracle::for_scenario(&sc).act(&info);
        prop_assert_eq!(paper, Oracle::for_scenario(&sc).act(&alone));
        let gains = sc.oracle.with_clearance(radius, k);
        let clear = Oracle::new(&sc, gains).act(&info);
        // The yaw command never changes; the forward one moves away from the person.
        prop_assert_eq!(clear[1], paper[1]);
        // Strictly away, unless a clamp at full speed holds both commands
        let push = bearing.cos();
        // (and a push of over 1 mm/s, which f32 rounding cannot hide).
        let unclamped = paper[0].abs() < 1.0 && k * (radius - d) * push.abs() > 1e-3;
        if d >= radius {
            prop_assert_eq!(clear[0], paper[0]);
        } else if push > 1e-3 {
            prop_assert!(clear[0] <= paper[0], "{clear:?} {paper:?}");
            prop_assert!(clear[0] < paper[0] || !unclamped || clear[0] == -1.0);
        } else if push < -1e-3 {
            prop_assert!(clear[0] >= paper[0], "{clear:?} {paper:?}");
            prop_assert!(clear[0] > paper[0] || !unclamped || clear[0] == 1.0);
        }
        prop_assert!(clear[0].abs() <= 1.0);
    }
}

#[test]
fn a_vec_envs_teachers_take_new_gains() {
    use ppo_aux::VecEnv;
    let sc = shipped("suite-distractors");
    let mut venv = tracking_env::TrackingVecEnv::new(&sc, 2, 1).unwrap();
    venv.reset(11).unwrap();
    let gains = sc.oracle.with_clearance(50.0, 2.0);
    for o in venv.oracles_mut() {
        o.gains = gains;
    }
    let mut got = [0.0f32; 4];
    venv.expert_actions(&mut got).unwrap();
    for (k, env) in venv.envs().enumerate() {
        let info = *env.info();
        assert!(info.nearest_other.is_some_and(|(d, _)| d < 50.0));
        assert_eq!(&got[2 * k..2 * k + 2], &Oracle::new(&sc, gains).act(&info));
        // and not what the scenario's own oracle would have said
        assert_ne!(
            &got[2 * k..2 * k + 2],
            &Oracle::for_scenario(&sc).act(&info)
        );
    }
}
