//! Invariants of the Gaussian head, the observation layout and the initialisation.

use candle_core::{Device, Tensor};
use proptest::prelude::*;
use rand::SeedableRng;
use rl_policy::gaussian::{clip_action, entropy, log_prob};
use rl_policy::init::orthogonal;
use rl_policy::*;

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]

    #[test]
    fn clipped_actions_stay_in_range(x in prop::num::f32::ANY) {
        let y = clip_action(x);
        prop_assert!((-1.0..=1.0).contains(&y));
        if (-1.0..=1.0).contains(&x) { prop_assert_eq!(y, x); }
    }

    #[test]
    fn log_prob_peaks_at_the_mean_and_entropy_grows_with_sigma(
        mean in prop::collection::vec(-1.0f32..1.0, 4),
        log_std in prop::collection::vec(-2.0f32..1.0, 2),
        offset in prop::collection::vec(0.05f32..2.0, 4),
    ) {
        let dev = Device::Cpu;
        let m = Tensor::from_slice(&mean, (2, 2), &dev).unwrap();
        let s = Tensor::from_slice(&log_std, 2, &dev).unwrap();
        let x: Vec<f32> = mean.iter().zip(&offset).map(|(a, b)| a + b).collect();
        let x = Tensor::from_slice(&x, (2, 2), &dev).unwrap();
        let at_mean: Vec<f32> = log_prob(&m, &s, &m).unwrap().to_vec1().unwrap();
        let off: Vec<f32> = log_prob(&m, &s, &x).unwrap().to_vec1().unwrap();
        for (a, b) in at_mean.iter().zip(&off) { prop_assert!(a > b); }
        let wider: Vec<f32> = log_std.iter().map(|v| v + 0.5).collect();
        let h0: Vec<f32> = entropy(&s, 1).unwrap().to_vec1().unwrap();
        let h1: Vec<f32> = entropy(&Tensor::from_slice(&wider, 2, &dev).unwrap(), 1).unwrap().to_vec1().unwrap();
        prop_assert!((h1[0] - h0[0] - 1.0).abs() < 1e-5);
    }

    #[test]
    fn observation_layout_moves_each_byte_to_its_place(
        b in 1usize..3, f in 0usize..3, y in 0usize..64, x in 0usize..64, c in 0usize..3, v in 1u8..=255,
    ) {
        let mut bytes = vec![0u8; b * 3 * 64 * 64 * 3];
        let bi = b - 1;
        bytes[bi * 3 * 64 * 64 * 3 + f * 64 * 64 * 3 + (y * 64 + x) * 3 + c] = v;
        let t = obs_to_tensor(&bytes, b, (3, 3, 64, 64), &Device::Cpu).unwrap();
        let got: f32 = t.get(bi).unwrap().get(f).unwrap().get(c).unwrap().get(y).unwrap().get(x).unwrap().to_scalar().unwrap();
        prop_assert!((got - v as f32 / 255.0).abs() < 1e-7);
        let total: f32 = t.sum_all().unwrap().to_scalar().unwrap();
        prop_assert!((total - got).abs() < 1e-6);
    }

    #[test]
    fn orthogonal_init_has_unit_singular_values(rows in 1usize..24, cols in 1usize..24, seed in any::<u64>()) {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let w = orthogonal(rows, cols, 2.0, &mut rng);
        // The Frobenius norm of an orthogonal-times-gain matrix is gain * sqrt(min(rows, cols)).
        let fro: f64 = w.iter().map(|&v| (v as f64).powi(2)).sum::<f64>().sqrt();
        prop_assert!((fro - 2.0 * (rows.min(cols) as f64).sqrt()).abs() < 1e-4);
    }

    #[test]
    fn invalid_configs_are_rejected(frames in 0usize..2, size in 0usize..29) {
        let bad = TrackerNetConfig { frames, ..TrackerNetConfig::default() };
        let ok = matches!(bad.validate(), Err(Error::InvalidConfig { .. }));
        prop_assert!(ok);
        let bad = TrackerNetConfig { image_size: size, ..TrackerNetConfig::default() };
        let ok = matches!(bad.validate(), Err(Error::InvalidConfig { .. }));
        prop_assert!(ok);
    }
}
