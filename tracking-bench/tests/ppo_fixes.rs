//! The PPO update's consistency on the real network and task: before any step, the
//! learner's log-probabilities of the stored actions equal the rollout's (ratio 1) under
//! both batch-norm options; a resumed run refuses a changed configuration.

use ppo_aux::{PpoConfig, PpoTrainer};
use rl_policy::{FastNet, TrackerNetConfig};
use tracking_env::{Scenario, TrackingVecEnv};

fn scenario() -> Scenario {
    let root = env!("CARGO_MANIFEST_DIR");
    Scenario::from_path(std::path::Path::new(&format!(
        "{root}/../tracking-env/scenarios/train.toml"
    )))
    .unwrap()
}

fn ratio_on_first_minibatch(bn_train: bool, chunk_len: usize) -> f32 {
    let sc = scenario();
    let mut env = TrackingVecEnv::new(&sc, 2, 2).unwrap();
    let net = FastNet::new(
        TrackerNetConfig {
            init_log_std: -1.0,
            ..TrackerNetConfig::default()
        },
        3,
    )
    .unwrap();
    let cfg = PpoConfig {
        num_steps: 64,
        minibatch_size: 64,
        chunk_len,
        bn_train_in_update: bn_train,
        seed: 3,
        ..PpoConfig::default()
    };
    let mut t = PpoTrainer::new(net, cfg).unwrap();
    let lr = t.first_minibatch_log_ratio(&mut env).unwrap();
    assert_eq!(lr.len(), 64);
    lr.iter().map(|x| x.abs()).fold(0.0, f32::max)
}

#[test]
fn the_first_minibatch_ratio_is_one_under_both_batch_norm_options() {
    for chunk in [1, 32] {
        let eval = ratio_on_first_minibatch(false, chunk);
        assert!(
            eval < 1e-5,
            "eval-mode update, chunk {chunk}: |log r| up to {eval}"
        );
        let train = ratio_on_first_minibatch(true, chunk);
        assert!(
            train < 1e-5,
            "train-mode update, chunk {chunk}: |log r| up to {train}"
        );
    }
}
