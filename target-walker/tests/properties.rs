//! Invariants of paths, speeds, colours and the body over random configurations.

use glam::DVec2;
use proptest::prelude::*;
use target_walker::*;

fn random_path_config() -> impl Strategy<Value = RandomPathConfig> {
    (
        prop::array::uniform2(-50.0..50.0f64),
        -3.2..3.2f64,
        2.0..30.0f64,
        0usize..12,
        0.0..3.0f64,
        0.0..1.0f64,
    )
        .prop_map(
            |(start, heading, length, n, spread, jitter)| RandomPathConfig {
                start,
                heading,
                length,
                control_points: n,
                lateral_spread: spread,
                along_jitter: jitter,
            },
        )
}

fn walker(path: RandomPathConfig, max_speed: f64) -> Walker {
    Walker::new(WalkerConfig {
        path: PathSpec::Random(path),
        speed: SpeedProfile::Random { max: max_speed },
        ..WalkerConfig::default()
    })
    .unwrap()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

    #[test]
    fn the_path_starts_and_ends_where_asked(cfg in random_path_config(), seed in any::<u64>()) {
        let mut w = walker(cfg, 0.5);
        w.reset(seed).unwrap();
        let start = DVec2::from(cfg.start);
        let end = start + DVec2::from_angle(cfg.heading) * cfg.length;
        prop_assert!((w.path().start() - start).length() < 1e-9);
        prop_assert!((w.path().end() - end).length() < 1e-9);
        prop_assert!(w.path().length() >= cfg.length - 1e-9);
        let p = w.state().position;
        prop_assert!((DVec2::new(p.x, p.y) - start).length() < 1e-9);
    }

    #[test]
    fn the_path_is_c2_continuous(cfg in random_path_config(), seed in any::<u64>()) {
        let mut w = walker(cfg, 0.5);
        w.reset(seed).unwrap();
        let s = w.path().spline();
        prop_assume!(s.degree() == 3);
        let eps = 1e-7;
        for &k in s.breakpoints().iter().filter(|&&k| k > 0.0 && k < 1.0) {
            let (a, b) = (k - eps, k + eps);
            let scale = 1.0 + s.second_derivative(k).length();
            prop_assert!((s.point(a) - s.point(b)).length() < 1e-5 * scale);
            prop_assert!((s.derivative(a) - s.derivative(b)).length() < 1e-4 * scale);
            // The second derivative is continuous: its jump shrinks with eps.
            prop_assert!((s.second_derivative(a) - s.second_derivative(b)).length() < 1e-3 * scale,
                "jump {} at knot {k}", (s.second_derivative(a) - s.second_derivative(b)).length());
        }
    }

    #[test]
    fn each_step_walks_exactly_speed_times_dt(
        cfg in random_path_config(), seed in any::<u64>(), v_max in 0.1..2.0f64, dt in 0.01..0.2f64,
    ) {
        let mut w = walker(cfg, v_max);
        w.reset(seed).unwrap();
        let mut prev = w.state().distance;
        let mut hint = 0;
        let mut u_prev = 0.0;
        for _ in 0..400 {
            w.step(dt).unwrap();
            let st = w.state();
            prop_assert!(st.speed >= 0.0 && st.speed <= v_max);
            prop_assert!(st.distance >= prev, "distance decreased");
            hint = w.path().locate(st.distance, hint);
            let u = w.path().param_at(st.distance, hint);
            if !st.finished {
                prop_assert!((st.distance - prev - st.speed * dt).abs() < 1e-12);
                // The arc length between consecutive positions, by independent quadrature.
                let walked = w.path().arc_length_between(u_prev, u);
                prop_assert!((walked - st.speed * dt).abs() < 1e-9, "walked {walked} expected {}", st.speed * dt);
                let p = st.position;
                let on_path = w.path().spline().point(u);
                prop_assert!((DVec2::new(p.x, p.y) - on_path).length() < 1e-12);
            }
            prev = st.distance;
            u_prev = u;
            if st.finished {
                break;
            }
        }
    }

    #[test]
    fn no_body_part_goes_below_the_ground(
        seed in any::<u64>(), height in 0.5..2.5f64, leg in 0.0..1.0f64, arm in 0.0..1.0f64,
    ) {
        let cfg = WalkerConfig {
            body: BodyConfig { height, leg_swing: leg, arm_swing: arm, ..BodyConfig::default() },
            ..WalkerConfig::default()
        };
        let mut w = Walker::new(cfg).unwrap();
        w.reset(seed).unwrap();
        for _ in 0..300 {
            w.step(0.05).unwrap();
            prop_assert!(w.state().min_z() >= -1e-12, "min z {}", w.state().min_z());
        }
    }

    #[test]
    fn the_same_seed_gives_the_same_walk_bit_for_bit(seed in any::<u64>()) {
        let run = || {
            let mut w = Walker::new(WalkerConfig::default()).unwrap();
            w.reset(seed).unwrap();
            let mut out = Vec::new();
            for _ in 0..200 {
                w.step(0.05).unwrap();
                let s = w.state();
                out.push((s.position.x.to_bits(), s.position.y.to_bits(), s.heading.to_bits(), s.speed.to_bits(), s.palette));
            }
            out
        };
        prop_assert_eq!(run(), run());
    }
}

#[test]
fn the_body_is_about_1_7_m_tall_and_stands_on_the_ground() {
    let w = Walker::new(WalkerConfig::default()).unwrap();
    let s = w.state();
    assert!(s.min_z().abs() < 1e-12, "{}", s.min_z());
    assert!((s.max_z() - 1.7).abs() < 0.05, "{}", s.max_z());
}

#[test]
fn colours_change_every_step_only_when_asked() {
    let mut w = Walker::new(WalkerConfig::default()).unwrap();
    let a = w.state().palette;
    w.step(0.05).unwrap();
    assert_ne!(a, w.state().palette);
    let fixed = WalkerConfig {
        appearance: Appearance::Fixed {
            palette: Palette::default(),
        },
        ..WalkerConfig::default()
    };
    let mut w = Walker::new(fixed).unwrap();
    w.step(0.05).unwrap();
    assert_eq!(w.state().palette, Palette::default());
    assert_eq!(w.state().parts[2].color, Palette::default().shirt);
}

#[test]
fn different_seeds_give_different_paths() {
    let mut w = Walker::new(WalkerConfig::default()).unwrap();
    w.reset(1).unwrap();
    let a = w.path().polyline(1.0);
    w.reset(2).unwrap();
    let b = w.path().polyline(1.0);
    assert_ne!(a, b);
}

#[test]
fn bad_input_is_a_typed_error() {
    let wp = |points: Vec<[f64; 2]>| WalkerConfig {
        path: PathSpec::Waypoints { points },
        ..WalkerConfig::default()
    };
    assert!(matches!(
        Walker::new(wp(vec![[0.0, 0.0]])),
        Err(Error::TooFewWaypoints(1))
    ));
    assert!(matches!(
        Walker::new(wp(vec![[0.0, 0.0], [1.0, 1.0], [1.0, 1.0]])),
        Err(Error::DuplicateWaypoint(1))
    ));
    assert!(matches!(
        Walker::new(wp(vec![[0.0, 0.0], [f64::NAN, 1.0]])),
        Err(Error::NonFinite(_))
    ));
    let neg = WalkerConfig {
        speed: SpeedProfile::Constant { speed: -1.0 },
        ..WalkerConfig::default()
    };
    assert!(matches!(Walker::new(neg), Err(Error::Invalid { .. })));
    let nan = WalkerConfig {
        speed: SpeedProfile::Random { max: f64::NAN },
        ..WalkerConfig::default()
    };
    assert!(matches!(Walker::new(nan), Err(Error::NonFinite(_))));
    let mut w = Walker::new(WalkerConfig::default()).unwrap();
    assert!(w.step(f64::NAN).is_err());
    assert!(w.step(-0.1).is_err());
    let err = WalkerConfig::from_toml_str("[path]\nkind = \"random\"\nlenght = 3.0\n").unwrap_err();
    assert!(matches!(err, Error::Parse { .. }), "{err}");
    assert!(matches!(
        WalkerConfig::from_path("/nonexistent.toml"),
        Err(Error::Io { .. })
    ));
}

#[test]
fn the_evaluation_path_loads_and_is_25_m_end_to_end() {
    let cfg = WalkerConfig::from_path(concat!(env!("CARGO_MANIFEST_DIR"), "/paths/eval-25m.toml"))
        .unwrap();
    let w = Walker::new(cfg).unwrap();
    let p = w.path();
    assert!((p.end() - p.start()).length() > 24.99);
    assert!(p.length() > 25.0 && p.length() < 28.0, "{}", p.length());
    // Gentle curvature everywhere (tracked at 0.1 rad/s of yaw rate).
    let max_k = (0..=1000)
        .map(|i| p.spline().curvature(i as f64 / 1000.0).abs())
        .fold(0.0, f64::max);
    assert!(max_k < 0.5, "max curvature {max_k}");
}

#[test]
fn toml_round_trip_and_schedule_speeds() {
    let cfg = WalkerConfig {
        speed: SpeedProfile::Schedule {
            durations: vec![1.0, 2.0],
            speeds: vec![0.2, 0.4],
        },
        ..WalkerConfig::default()
    };
    let text = toml::to_string(&cfg).unwrap();
    assert_eq!(WalkerConfig::from_toml_str(&text).unwrap(), cfg);
    let mut w = Walker::new(cfg).unwrap();
    // The speed of a step is the schedule's value at the step's start time.
    w.step(0.5).unwrap(); // t = 0
    assert_eq!(w.state().speed, 0.2);
    w.step(1.0).unwrap(); // t = 0.5
    assert_eq!(w.state().speed, 0.2);
    w.step(1.0).unwrap(); // t = 1.5
    assert_eq!(w.state().speed, 0.4);
    w.step(5.0).unwrap(); // t = 2.5: the last speed is held
    assert_eq!(w.state().speed, 0.4);
}

#[cfg(feature = "parry")]
#[test]
fn shapes_convert_to_parry() {
    let w = Walker::new(WalkerConfig::default()).unwrap();
    for p in &w.state().parts {
        let (pose, shape) = p.shape.to_parry();
        let centre = match p.shape {
            Shape::Sphere { center, .. } => center,
            Shape::Capsule { a, b, .. } => (a + b) * 0.5,
            Shape::Cuboid { center, .. } => center,
        };
        let q = parry3d_f64::math::Vector::new(centre.x, centre.y, centre.z);
        assert!(shape.contains_point(&pose, q));
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 32, ..ProptestConfig::default() })]

    /// Random segments: every speed in [0, max], constant within a segment, each segment's
    /// length within [min, max] duration (up to a step), and the same seed gives the same
    /// speeds.
    #[test]
    fn random_segments_hold_steady_speeds(
        min in 0.0f64..1.0,
        span in 0.1f64..1.0,
        min_d in 0.2f64..2.0,
        extra in 0.0f64..3.0,
        stop in 0.0f64..1.0,
        seed in any::<u64>(),
    ) {
        let cfg = WalkerConfig {
            path: PathSpec::Random(RandomPathConfig { length: 1000.0, ..RandomPathConfig::default() }),
            speed: SpeedProfile::RandomSegments {
                min,
                max: min + span,
                min_duration: min_d,
                max_duration: min_d + extra,
                stop_probability: stop,
            },
            ..WalkerConfig::default()
        };
        let dt = 0.05;
        let run = |seed: u64| {
            let mut w = Walker::new(cfg.clone()).unwrap();
            w.reset(seed).unwrap();
            (0..600).map(|_| { w.step(dt).unwrap(); w.state().speed }).collect::<Vec<f64>>()
        };
        let speeds = run(seed);
        prop_assert_eq!(&speeds, &run(seed));
        prop_assert!(speeds.iter().all(|&v| v == 0.0 || (min..=min + span).contains(&v)));
        // Lengths of the runs of equal speed (a run may merge two segments only if they
        // drew the same speed, which for nonzero speeds has probability zero).
        let mut runs = Vec::new();
        let mut len = 1;
        for w in speeds.windows(2) {
            if w[0] == w[1] { len += 1 } else { runs.push((w[0], len)); len = 1 }
        }
        let longest = ((min_d + extra) / dt).ceil() as usize + 1;
        let shortest = (min_d / dt).floor() as usize;
        for &(v, n) in runs.iter().skip(1) {
            if v > 0.0 {
                prop_assert!(n <= longest, "run of {} steps, longest allowed {}", n, longest);
                prop_assert!(n + 1 >= shortest, "run of {} steps, shortest allowed {}", n, shortest);
            }
        }
    }
}

#[test]
fn random_segments_stop_and_reject_bad_settings() {
    let seg = |min_duration, max_duration, stop_probability| WalkerConfig {
        speed: SpeedProfile::RandomSegments {
            min: 0.0,
            max: 0.5,
            min_duration,
            max_duration,
            stop_probability,
        },
        ..WalkerConfig::default()
    };
    // Always stopping: the walker stands still.
    let mut w = Walker::new(seg(0.5, 1.0, 1.0)).unwrap();
    for _ in 0..100 {
        w.step(0.05).unwrap();
        assert_eq!(w.state().speed, 0.0);
    }
    assert_eq!(w.state().distance, 0.0);
    assert!(Walker::new(seg(0.0, 1.0, 0.1)).is_err());
    assert!(Walker::new(seg(2.0, 1.0, 0.1)).is_err());
    assert!(Walker::new(seg(0.5, f64::NAN, 0.1)).is_err());
    assert!(Walker::new(seg(0.5, 1.0, 1.5)).is_err());
    let text = "[speed]\nkind = \"random_segments\"\nmax = 0.5\nmin_duration = 0.5\nmax_duration = 5.0\nstop_probability = 0.2\n";
    assert_eq!(
        WalkerConfig::from_toml_str(text).unwrap(),
        seg(0.5, 5.0, 0.2)
    );
    assert!(WalkerConfig::from_toml_str(&format!("{text}typo = 1\n")).is_err());
}

/// An unvalidated segment profile with no positive duration holds its speed instead of
/// looping for ever.
#[test]
fn an_unvalidated_zero_duration_segment_profile_does_not_hang() {
    use rand::SeedableRng;
    let p = SpeedProfile::RandomSegments {
        min: 0.0,
        max: 0.5,
        min_duration: 0.0,
        max_duration: 0.0,
        stop_probability: 0.0,
    };
    assert!(p.validate().is_err());
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
    let mut state = SpeedState::default();
    let first = p.speed(0.0, &mut state, &mut rng);
    assert_eq!(p.speed(1.0, &mut state, &mut rng), first);
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 32, ..ProptestConfig::default() })]

    /// Hairpin paths turn round: the walking direction reverses (the heading at some point is
    /// more than 150 degrees from the first leg's), the path stays within its reach of the
    /// start, and the same seed gives the same path.
    #[test]
    fn hairpin_paths_turn_round_within_their_reach(
        heading in -3.2f64..3.2,
        lo in 2.0f64..10.0,
        extra in 0.0f64..6.0,
        legs in 2usize..5,
        width in 0.5f64..3.0,
        seed in any::<u64>(),
    ) {
        let cfg = HairpinPathConfig {
            heading,
            leg_length: [lo, lo + extra],
            legs,
            turn_width: width,
            ..HairpinPathConfig::default()
        };
        let wc = WalkerConfig {
            path: PathSpec::Hairpin(cfg),
            speed: SpeedProfile::Constant { speed: 1.2 },
            ..WalkerConfig::default()
        };
        let run = |seed: u64| {
            let mut w = Walker::new(wc.clone()).unwrap();
            w.reset(seed).unwrap();
            let mut out = Vec::new();
            while !w.finished() && out.len() < 20_000 {
                w.step(0.05).unwrap();
                out.push((w.state().position.truncate(), w.state().heading));
            }
            out
        };
        let a = run(seed);
        prop_assert!(a == run(seed));
        let h0 = a[0].1;
        let reversed = a.iter().any(|&(_, h)| {
            let d = (h - h0 + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI;
            d.abs() > 150f64.to_radians()
        });
        prop_assert!(reversed);
        for &(p, _) in &a {
            prop_assert!(p.length() <= cfg.reach() + 1e-6, "{} from the start, reach {}", p.length(), cfg.reach());
        }
    }
}

#[test]
fn bad_hairpin_and_speed_settings_are_errors() {
    for bad in [
        HairpinPathConfig {
            legs: 1,
            ..HairpinPathConfig::default()
        },
        HairpinPathConfig {
            leg_length: [f64::NAN, 3.0],
            ..HairpinPathConfig::default()
        },
        HairpinPathConfig {
            leg_length: [5.0, 3.0],
            ..HairpinPathConfig::default()
        },
        HairpinPathConfig {
            turn_width: 0.0,
            ..HairpinPathConfig::default()
        },
        HairpinPathConfig {
            heading_spread: f64::INFINITY,
            ..HairpinPathConfig::default()
        },
    ] {
        let wc = WalkerConfig {
            path: PathSpec::Hairpin(bad),
            ..WalkerConfig::default()
        };
        assert!(wc.validate().is_err(), "{bad:?}");
    }
    let seg = |min: f64, max: f64| WalkerConfig {
        speed: SpeedProfile::RandomSegments {
            min,
            max,
            min_duration: 1.0,
            max_duration: 2.0,
            stop_probability: 0.1,
        },
        ..WalkerConfig::default()
    };
    assert!(seg(0.8, 1.6).validate().is_ok());
    assert!(seg(1.6, 0.8).validate().is_err());
    assert!(seg(f64::NAN, 1.0).validate().is_err());
    assert!(seg(-0.1, 1.0).validate().is_err());
}

/// The draw that once walked past the old reach (legs of unequal length: a long first and
/// third leg around a short second one end farther out than the longest leg).
#[test]
fn a_short_middle_leg_stays_within_the_reach() {
    let cfg = HairpinPathConfig {
        heading: 0.0,
        leg_length: [2.0, 2.0 + 4.580561765753064],
        legs: 3,
        turn_width: 0.5,
        ..HairpinPathConfig::default()
    };
    let wc = WalkerConfig {
        path: PathSpec::Hairpin(cfg),
        speed: SpeedProfile::Constant { speed: 1.2 },
        ..WalkerConfig::default()
    };
    let mut w = Walker::new(wc).unwrap();
    w.reset(12143505450893665899).unwrap();
    let mut farthest = 0.0f64;
    while !w.finished() {
        w.step(0.05).unwrap();
        farthest = farthest.max(w.state().position.truncate().length());
    }
    assert!(
        farthest > cfg.leg_length[1],
        "{farthest}: the draw no longer goes past its longest leg"
    );
    assert!(
        farthest <= cfg.reach(),
        "{farthest} from the start, reach {}",
        cfg.reach()
    );
}
