//! A network's frame stack travels with its checkpoint: a four-frame network flies on the
//! episode's first frame and the last three; a stack that does not fit the network, or a
//! malformed record, is an error.

use rl_policy::{FastNet, TrackerNetConfig};
use tracking_baselines::LearnedController;
use tracking_baselines::learned::{FRAME_STACK_KEY, frame_stack_of};
use tracking_env::{FrameStack, Scenario};

mod common;
use common::sidecar;

#[test]
fn sidecars_record_a_stack_or_the_papers_and_bad_records_are_errors() {
    assert_eq!(
        frame_stack_of(&sidecar(serde_json::json!({}))).unwrap(),
        FrameStack::PAPER
    );
    assert_eq!(
        frame_stack_of(&sidecar(
            serde_json::json!({ FRAME_STACK_KEY: { "template": true } })
        ))
        .unwrap(),
        FrameStack::TEMPLATE
    );
    let filled = frame_stack_of(&sidecar(
        serde_json::json!({ FRAME_STACK_KEY: { "ground": { "min_height": 0.4 } } }),
    ))
    .unwrap();
    assert_eq!(
        filled.ground.map(|g| g.min_height),
        Some(0.4),
        "a ground fill is read back"
    );
    for bad in [
        serde_json::json!({ FRAME_STACK_KEY: { "template": 1 } }),
        serde_json::json!({ FRAME_STACK_KEY: { "frames": 5 } }),
        serde_json::json!({ FRAME_STACK_KEY: "template" }),
        serde_json::json!({ FRAME_STACK_KEY: { "ground": { "min_height": -1.0 } } }),
        serde_json::json!({ FRAME_STACK_KEY: { "ground": { "colour": [1, 2] } } }),
    ] {
        let e = frame_stack_of(&sidecar(bad.clone())).expect_err(&format!("{bad}"));
        assert!(e.to_string().contains(FRAME_STACK_KEY), "{e}");
    }
}

#[test]
fn a_four_frame_network_flies_with_the_template_and_only_with_it() {
    let cfg = TrackerNetConfig {
        frames: 4,
        ..TrackerNetConfig::default()
    };
    let sc = Scenario {
        step_limit: 30,
        ..Scenario::default()
    };
    let e = LearnedController::new(FastNet::new(cfg, 1).unwrap())
        .with_frame_stack(FrameStack::PAPER)
        .expect_err("three frames into a four-frame network");
    assert!(e.to_string().contains("4 frames"), "{e}");
    // Without a stack the controller feeds three frames: a typed error, not a panic.
    assert!(
        LearnedController::new(FastNet::new(cfg, 1).unwrap())
            .evaluate(&sc, &[1])
            .is_err()
    );
    let ctrl = LearnedController::new(FastNet::new(cfg, 1).unwrap())
        .with_frame_stack(FrameStack::TEMPLATE)
        .unwrap();
    assert_eq!(ctrl.frame_stack(), FrameStack::TEMPLATE);
    let eps = ctrl.evaluate(&sc, &[1, 2]).unwrap();
    assert_eq!(eps.len(), 2);
    assert!(eps.iter().all(|m| m.steps > 0));
}

#[test]
fn a_ground_filled_network_sees_other_frames_than_a_plain_one() {
    // The same weights fed the plain and the filled frames fly different episodes: the
    // stack reaches the network on the batched path the suite uses.
    let sc = Scenario {
        step_limit: 40,
        ..Scenario::default()
    };
    let net = || FastNet::new(TrackerNetConfig::default(), 3).unwrap();
    let plain = LearnedController::new(net()).evaluate(&sc, &[4]).unwrap();
    let filled = LearnedController::new(net())
        .with_frame_stack(FrameStack {
            ground: Some(tracking_env::GroundFill::default()),
            ..FrameStack::PAPER
        })
        .unwrap()
        .evaluate(&sc, &[4])
        .unwrap();
    assert_ne!(
        (plain[0].steps, plain[0].episode_return.to_bits()),
        (filled[0].steps, filled[0].episode_return.to_bits())
    );
}
