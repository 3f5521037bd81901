//! Invariants of GAE and the loss diagnostics over random rollouts.

use ppo_aux::gae::gae;
use ppo_aux::losses::{approx_kl, clip_fraction, explained_variance, normalise};
use proptest::prelude::*;

/// Rewards, values, next values, terminated, ended.
type Rollout = (Vec<f32>, Vec<f32>, Vec<f32>, Vec<bool>, Vec<bool>);

fn rollout() -> impl Strategy<Value = Rollout> {
    (1usize..40).prop_flat_map(|n| {
        (
            prop::collection::vec(-5.0f32..5.0, n),
            prop::collection::vec(-5.0f32..5.0, n),
            prop::collection::vec(-5.0f32..5.0, n),
            prop::collection::vec(any::<bool>(), n),
            prop::collection::vec(any::<bool>(), n),
        )
            .prop_map(|(r, v, nv, term, trunc)| {
                let ended: Vec<bool> = term.iter().zip(&trunc).map(|(a, b)| *a || *b).collect();
                (r, v, nv, term, ended)
            })
    })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 128, ..ProptestConfig::default() })]

    #[test]
    fn returns_are_advantages_plus_values((r, v, nv, term, ended) in rollout(), gamma in 0.0..1.0f64, lambda in 0.0..1.0f64) {
        let (adv, ret) = gae(&r, &v, &nv, &term, &ended, gamma, lambda);
        for i in 0..r.len() {
            prop_assert!((ret[i] - (adv[i] + v[i])).abs() < 1e-4);
        }
    }

    #[test]
    fn an_episode_end_isolates_what_comes_after((r, v, nv, term, ended) in rollout(), gamma in 0.0..1.0f64, lambda in 0.0..1.0f64) {
        let (adv, _) = gae(&r, &v, &nv, &term, &ended, gamma, lambda);
        // Changing every reward after the first episode end leaves the advantages up to
        // and including that end unchanged.
        if let Some(k) = ended.iter().position(|&e| e) {
            let mut r2 = r;
            for x in r2.iter_mut().skip(k + 1) { *x += 3.0; }
            let (adv2, _) = gae(&r2, &v, &nv, &term, &ended, gamma, lambda);
            for i in 0..=k { prop_assert!((adv[i] - adv2[i]).abs() < 1e-5); }
        }
    }

    #[test]
    fn lambda_zero_is_the_one_step_td_error((r, v, nv, term, ended) in rollout(), gamma in 0.0..1.0f64) {
        let (adv, _) = gae(&r, &v, &nv, &term, &ended, gamma, 0.0);
        for i in 0..r.len() {
            let boot = if term[i] { 0.0 } else { nv[i] as f64 };
            let delta = r[i] as f64 + gamma * boot - v[i] as f64;
            prop_assert!((adv[i] as f64 - delta).abs() < 1e-4);
        }
    }

    #[test]
    fn normalised_advantages_have_zero_mean_and_unit_spread(a in prop::collection::vec(-100.0f32..100.0, 2..200)) {
        let spread = a.iter().cloned().fold(f32::NEG_INFINITY, f32::max) - a.iter().cloned().fold(f32::INFINITY, f32::min);
        prop_assume!(spread > 1e-2);
        let n = normalise(&a);
        let m = n.iter().map(|&x| x as f64).sum::<f64>() / n.len() as f64;
        let var = n.iter().map(|&x| (x as f64 - m).powi(2)).sum::<f64>() / (n.len() as f64 - 1.0);
        prop_assert!(m.abs() < 1e-4);
        prop_assert!((var - 1.0).abs() < 1e-3);
    }

    #[test]
    fn kl_is_non_negative_and_clip_fraction_a_fraction(lr in prop::collection::vec(-2.0f32..2.0, 1..100), clip in 0.01..1.0f64) {
        let (kl, _) = approx_kl(&lr);
        prop_assert!(kl >= 0.0);
        let f = clip_fraction(&lr, clip);
        prop_assert!((0.0..=1.0).contains(&f));
    }

    #[test]
    fn explained_variance_is_at_most_one(v in prop::collection::vec(-10.0f32..10.0, 3..50), noise in -1.0f32..1.0) {
        let ret: Vec<f32> = v.iter().enumerate().map(|(i, x)| x + noise * (i as f32).sin()).collect();
        let ev = explained_variance(&v, &ret);
        prop_assert!(ev.is_nan() || ev <= 1.0 + 1e-9);
    }
}

#[test]
fn a_replay_longer_than_the_checkpoint_interval_is_refused() {
    let ok = ppo_aux::DistillConfig {
        replay_iterations: 4,
        checkpoint_every: 4,
        ..ppo_aux::DistillConfig::default()
    };
    assert!(ok.validate().is_ok());
    let dead = ppo_aux::DistillConfig {
        replay_iterations: 6,
        checkpoint_every: 2,
        ..ok
    };
    let e = dead.validate().expect_err("a replay it can never fill");
    assert!(e.to_string().contains("replay_iterations"), "{e}");
}
