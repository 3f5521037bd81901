//! Invariants of boxes and trackers.

use proptest::prelude::*;
use tracking_baselines::sequence::{SyntheticConfig, synthetic};
use tracking_baselines::*;

fn rect() -> impl Strategy<Value = Rect> {
    (0.0..50.0f64, 0.0..50.0f64, 1.0..30.0f64, 1.0..30.0f64)
        .prop_map(|(x, y, w, h)| Rect::new(x, y, w, h))
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]

    #[test]
    fn iou_is_symmetric_bounded_and_one_with_itself(a in rect(), b in rect()) {
        let (ab, ba) = (a.iou(&b), b.iou(&a));
        prop_assert!((ab - ba).abs() < 1e-12);
        prop_assert!((0.0..=1.0 + 1e-12).contains(&ab));
        prop_assert!((a.iou(&a) - 1.0).abs() < 1e-12);
    }

    #[test]
    fn trackers_reject_bad_initial_boxes(x in -100.0..-40.0f64, w in -5.0..0.0f64) {
        let img = vec![100u8; 64 * 64 * 3];
        let v = ImageView::new(64, 64, &img).unwrap();
        prop_assert!(Kcf::default().init(v, Rect::new(x, 10.0, 10.0, 10.0)).is_err());
        prop_assert!(Kcf::default().init(v, Rect::new(10.0, 10.0, w, 10.0)).is_err());
        prop_assert!(Mil::default().init(v, Rect::new(10.0, 10.0, f64::NAN, 10.0)).is_err());
    }

    #[test]
    fn kcf_stays_on_a_still_image(seed in 0u64..1000) {
        let seq = synthetic(&SyntheticConfig { frames: 1, ..SyntheticConfig::default() }, seed);
        let v = ImageView::new(seq.width, seq.height, &seq.frames[0]).unwrap();
        let mut k = Kcf::default();
        k.init(v, seq.truth[0]).unwrap();
        for _ in 0..5 {
            let (r, conf) = k.update(v).expect("not lost on the same frame");
            prop_assert!(r.center_error(&seq.truth[0]) <= 1.0);
            prop_assert!(conf > 0.5);
        }
    }
}
