use super::*;
use proptest::prelude::*;

fn target() -> WalkerConfig {
    WalkerConfig {
        path: PathSpec::Random(RandomPathConfig {
            length: 30.0,
            ..RandomPathConfig::default()
        }),
        speed: SpeedProfile::Constant { speed: 1.2 },
        ..WalkerConfig::default()
    }
}

/// Runs a crowd next to a walker for `steps` steps of 0.05 s with a camera 3 m behind the
/// target; returns the people's positions per step.
fn run(cfg: &Distractors, seed: u64, steps: usize) -> Vec<Vec<DVec3>> {
    let tc = target();
    let mut t = Walker::new(tc.clone()).unwrap();
    t.reset(seed).unwrap();
    let mut c = Crowd::new(cfg.clone(), &tc).unwrap();
    c.reset(seed, &tc, t.state()).unwrap();
    let mut out = Vec::new();
    for _ in 0..steps {
        t.step(0.05).unwrap();
        let s = t.state();
        let cam = s.position.truncate() - DVec2::from_angle(s.heading) * 3.0;
        c.step(0.05, s, cam).unwrap();
        out.push(c.people().collect());
    }
    out
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, ..ProptestConfig::default() })]

    /// The same seed gives the same people; each is posed with the body's parts; none
    /// starts within 2.5 m of the target.
    #[test]
    fn crowds_are_deterministic_and_start_clear_of_the_target(
        count in 1usize..5,
        seed in any::<u64>(),
        same in any::<bool>(),
    ) {
        let cfg = Distractors {
            count,
            appearance: if same { Look::SameAsTarget } else { Look::Different },
            ..Distractors::default()
        };
        let a = run(&cfg, seed, 40);
        prop_assert_eq!(&a, &run(&cfg, seed, 40));
        prop_assert_eq!(a[0].len(), count);
        let tc = target();
        let mut t = Walker::new(tc.clone()).unwrap();
        t.reset(seed).unwrap();
        let mut c = Crowd::new(cfg, &tc).unwrap();
        c.reset(seed, &tc, t.state()).unwrap();
        for p in c.people() {
            prop_assert!((p.truncate() - t.state().position.truncate()).length() > 2.5);
        }
        for parts in c.parts() {
            prop_assert_eq!(parts.len(), target_walker::PRIMITIVES);
            if same {
                // Look-alikes wear the target's colours.
                let tc: Vec<_> = t.state().parts.iter().map(|p| p.color).collect();
                let dc: Vec<_> = parts.iter().map(|p| p.color).collect();
                prop_assert_eq!(tc, dc);
            }
        }
    }

    /// The crossing person passes between the target and a camera 3 m behind it: at some
    /// step it is within 0.6 m of the segment joining them, away from both ends.
    #[test]
    fn the_crossing_person_passes_between_target_and_camera(seed in any::<u64>()) {
        let cfg = Distractors {
            count: 1,
            crossing: true,
            crossing_time: [2.0, 6.0],
            ..Distractors::default()
        };
        let tc = target();
        let mut t = Walker::new(tc.clone()).unwrap();
        t.reset(seed).unwrap();
        let mut c = Crowd::new(cfg, &tc).unwrap();
        c.reset(seed, &tc, t.state()).unwrap();
        let mut passed = false;
        for _ in 0..300 {
            t.step(0.05).unwrap();
            let s = t.state();
            let tp = s.position.truncate();
            let cam = tp - DVec2::from_angle(s.heading) * 3.0;
            c.step(0.05, s, cam).unwrap();
            for p in c.people() {
                let p = p.truncate();
                let ab = tp - cam;
                let u = (p - cam).dot(ab) / ab.length_squared();
                let d = (cam + ab * u - p).length();
                passed |= (0.1..0.9).contains(&u) && d < 0.6;
            }
        }
        prop_assert!(passed);
    }
}

#[test]
fn impossible_crowds_are_errors_naming_the_key() {
    let d = Distractors::default();
    for (bad, key) in [
        (
            Distractors {
                count: 17,
                ..d.clone()
            },
            "count",
        ),
        (
            Distractors {
                spread: f64::NAN,
                ..d.clone()
            },
            "spread",
        ),
        (
            Distractors {
                path_length: -1.0,
                ..d.clone()
            },
            "path_length",
        ),
        (
            Distractors {
                crossing: true,
                count: 0,
                ..d.clone()
            },
            "crossing",
        ),
        (
            Distractors {
                crossing: true,
                crossing_time: [0.0, 1.0],
                ..d.clone()
            },
            "crossing_time",
        ),
        (
            Distractors {
                crossing: true,
                crossing_time: [200.0, 300.0],
                ..d.clone()
            },
            "crossing_time",
        ),
        (
            Distractors {
                crossing_speed: [1.5, 1.0],
                ..d.clone()
            },
            "crossing_speed",
        ),
        (
            Distractors {
                crossing_point: 1.0,
                ..d.clone()
            },
            "crossing_point",
        ),
        (
            Distractors {
                speed: SpeedProfile::Constant {
                    speed: f64::INFINITY,
                },
                ..d
            },
            "speed",
        ),
    ] {
        let e = bad.validate(100.0).unwrap_err().to_string();
        assert!(e.contains(&format!("distractors.{key}")), "{e}");
    }
    assert!(d.validate(100.0).is_ok());
}
