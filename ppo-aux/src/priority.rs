//! Weighted draws for prioritised replay ([`DistillConfig::priority_alpha`]): running
//! sums of the weights, then a binary search per draw.
//!
//! [`DistillConfig::priority_alpha`]: crate::distill::DistillConfig::priority_alpha

use rand::Rng;

/// Running sums of `weights` (each finite and >= 0), for [`draw_weighted`].
pub(crate) fn cumulative_weights(weights: &[f64]) -> Vec<f64> {
    weights
        .iter()
        .scan(0.0, |acc, &w| {
            *acc += w;
            Some(*acc)
        })
        .collect()
}

/// An index drawn with probability `weight / total` from running sums `cum` (the first
/// index whose running sum exceeds a uniform draw on `[0, total)`).
pub(crate) fn draw_weighted(cum: &[f64], rng: &mut impl Rng) -> usize {
    let total = cum.last().copied().unwrap_or(0.0);
    let u = rng.random::<f64>() * total;
    cum.partition_point(|&c| c <= u)
        .min(cum.len().saturating_sub(1))
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    proptest! {
        /// A weighted draw is always a valid index and never one of weight zero.
        #[test]
        fn weighted_draws_skip_zero_weights(
            weights in proptest::collection::vec(prop_oneof![Just(0.0), 0.01f64..5.0], 1..20),
            seed in any::<u64>(),
        ) {
            prop_assume!(weights.iter().any(|&w| w > 0.0));
            let cum = cumulative_weights(&weights);
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            for _ in 0..200 {
                let k = draw_weighted(&cum, &mut rng);
                prop_assert!(k < weights.len());
                prop_assert!(weights[k] > 0.0, "drew {k} of weight 0 from {weights:?}");
            }
        }
    }

    /// Draws follow the weights: 1 : 0 : 3 gives about a quarter and three quarters.
    #[test]
    fn weighted_draws_follow_the_weights() {
        let cum = cumulative_weights(&[1.0, 0.0, 3.0]);
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let mut n = [0usize; 3];
        for _ in 0..20_000 {
            n[draw_weighted(&cum, &mut rng)] += 1;
        }
        assert_eq!(n[1], 0);
        let share = n[2] as f64 / 20_000.0;
        assert!((share - 0.75).abs() < 0.02, "{n:?}");
    }
}
