//! A network's command scales travel with its checkpoint: the same physical command on
//! another scenario, clipped to its limits; a malformed record is an error.

use proptest::prelude::*;
use tracking_baselines::learned::{COMMAND_SCALES_KEY, CommandScales};

mod common;
use common::sidecar;

proptest! {
    #[test]
    fn conversion_keeps_the_physical_command_or_clips_it(
        a in prop::collection::vec(-1.0f32..=1.0, 2..20),
        from in (0.1f64..5.0, 0.05f64..2.0),
        to in (0.1f64..5.0, 0.05f64..2.0),
    ) {
        let mut a = a;
        if a.len() % 2 == 1 { a.pop(); }
        let from = CommandScales { c_fb: from.0, c_yaw: from.1 };
        let to = CommandScales { c_fb: to.0, c_yaw: to.1 };
        let mut b = a.clone();
        from.convert(&to, &mut b);
        for (k, (&x, &y)) in a.iter().zip(&b).enumerate() {
            let (cf, ct) = if k % 2 == 0 { (from.c_fb, to.c_fb) } else { (from.c_yaw, to.c_yaw) };
            prop_assert!((-1.0..=1.0).contains(&y));
            let want = x as f64 * cf;
            if want.abs() <= ct {
                prop_assert!((y as f64 * ct - want).abs() < 1e-5 * (1.0 + want.abs()));
            } else {
                prop_assert_eq!(y, want.signum() as f32);
            }
        }
        let mut same = a.clone();
        from.convert(&from, &mut same);
        for (x, y) in a.iter().zip(&same) {
            prop_assert!((x - y).abs() < 1e-6);
        }
    }
}

#[test]
fn sidecars_record_scales_or_none_and_bad_records_are_errors() {
    assert_eq!(
        CommandScales::from_sidecar(&sidecar(serde_json::json!({}))).unwrap(),
        None
    );
    let good = serde_json::json!({ COMMAND_SCALES_KEY: { "c_fb": 2.5, "c_yaw": 1.0 } });
    assert_eq!(
        CommandScales::from_sidecar(&sidecar(good)).unwrap(),
        Some(CommandScales {
            c_fb: 2.5,
            c_yaw: 1.0
        })
    );
    for bad in [
        serde_json::json!({ COMMAND_SCALES_KEY: { "c_fb": 2.5 } }),
        serde_json::json!({ COMMAND_SCALES_KEY: { "c_fb": -2.5, "c_yaw": 1.0 } }),
        serde_json::json!({ COMMAND_SCALES_KEY: { "c_fb": 0.0, "c_yaw": 1.0 } }),
        serde_json::json!({ COMMAND_SCALES_KEY: "fast" }),
        serde_json::json!({ COMMAND_SCALES_KEY: { "c_fb": 2.5, "c_yaw": 1.0, "c_z": 1.0 } }),
    ] {
        let e = CommandScales::from_sidecar(&sidecar(bad.clone()))
            .expect_err(&format!("{bad} must be refused"));
        assert!(e.to_string().contains(COMMAND_SCALES_KEY), "{e}");
    }
}
