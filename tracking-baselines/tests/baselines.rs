//! KCF and MIL on sequences with ground truth (synthetic, and rendered person sequences),
//! and the three-stage controller in the closed loop.

use tracking_baselines::sequence::{self, SyntheticConfig, person, run_tracker, score, synthetic};
use tracking_baselines::*;
use tracking_env::Scenario;

/// The training scenario with one palette per episode: a passive tracker cannot follow
/// clothes that change colour at every step (the paper's visual randomisation).
fn person_scenario() -> Scenario {
    let mut sc = Scenario::shipped("train")
        .expect("shipped")
        .expect("scenario");
    sc.walker.appearance = tracking_env::target_walker::Appearance::RandomPerEpisode;
    sc
}

#[test]
fn kcf_follows_the_synthetic_patch() {
    let mut ious = Vec::new();
    for seed in 0..4 {
        let seq = synthetic(&SyntheticConfig::default(), seed);
        let mut kcf = Kcf::default();
        let (boxes, secs) =
            run_tracker(&mut kcf, seq.width, seq.height, &seq.frames, seq.truth[0]).unwrap();
        let s = score(&boxes, &seq.truth, secs);
        println!("kcf synthetic seed {seed}: {}", s.line());
        ious.push(s.mean_iou);
    }
    let mean = ious.iter().sum::<f64>() / ious.len() as f64;
    assert!(mean >= 0.6, "mean IoU {mean}");
}

#[test]
fn kcf_follows_the_walking_person() {
    let sc = person_scenario();
    for seed in [1u64, 2, 3] {
        let seq = person(&sc, seed, 200).unwrap();
        // The oracle keeps the person's motion well under a third of its width per frame.
        let max_shift = seq
            .truth
            .windows(2)
            .map(|w| w[0].center_error(&w[1]) / w[0].w)
            .fold(0.0, f64::max);
        let mut kcf = Kcf::default();
        let (boxes, secs) =
            run_tracker(&mut kcf, seq.width, seq.height, &seq.frames, seq.truth[0]).unwrap();
        let s = score(&boxes, &seq.truth, secs);
        println!(
            "kcf person seed {seed}: {} lost={} max_shift={max_shift:.2}",
            s.line(),
            s.lost_frames
        );
        assert!(max_shift < 1.0 / 3.0);
        assert!(s.mean_iou >= 0.6, "seed {seed}: {}", s.line());
    }
}

/// MIL holds the person (IoU 0.57 measured) but drifts off the small synthetic patch
/// within a few frames (printed, not asserted; see the crate docs).
#[test]
fn mil_follows_the_person() {
    let seq = synthetic(&SyntheticConfig::default(), 0);
    let mut mil = Mil::default();
    let (boxes, secs) =
        run_tracker(&mut mil, seq.width, seq.height, &seq.frames, seq.truth[0]).unwrap();
    let s = score(&boxes, &seq.truth, secs);
    println!("mil synthetic: {}", s.line());
    let seq = person(&person_scenario(), 1, 200).unwrap();
    let mut mil = Mil::default();
    let (boxes, secs) =
        run_tracker(&mut mil, seq.width, seq.height, &seq.frames, seq.truth[0]).unwrap();
    let p = score(&boxes, &seq.truth, secs);
    println!("mil person: {}", p.line());
    assert!(s.frames == 120);
    assert!(p.mean_iou >= 0.5, "{}", p.line());
}

use tracking_env::Hover;

#[test]
fn kcf_with_the_high_level_pid_follows_longer_than_hovering() {
    use tracking_env::episode::run_episode;
    let sc = person_scenario();
    let mut env = tracking_env::TrackingEnv::new(sc.clone()).unwrap();
    let (mut kcf_steps, mut hover_steps) = (0u32, 0u32);
    for seed in 0..3u64 {
        let mut ctrl = ThreeStageController::new(Kcf::default(), &sc, ThreeStageGains::default());
        kcf_steps += run_episode(&mut env, &mut ctrl, 0, 100 + seed, None)
            .unwrap()
            .steps;
        assert!(!ctrl.boxes.is_empty());
        hover_steps += run_episode(&mut env, &mut Hover, 0, 100 + seed, None)
            .unwrap()
            .steps;
    }
    println!("steps tracked over 3 episodes: kcf+pid {kcf_steps}, hover {hover_steps}");
    assert!(
        kcf_steps > 2 * hover_steps,
        "kcf {kcf_steps} vs hover {hover_steps}"
    );
}

/// The trackers' inner loops are compiled for AVX-512, AVX2 and the baseline target and
/// chosen at run time; all three must give the same bits (nothing asks for fused
/// multiply-adds and every reduction has a fixed order).
#[test]
fn trackers_give_the_same_boxes_on_every_instruction_set() {
    let person_seq = person(&person_scenario(), 2, 60).unwrap();
    let synthetic_seq = synthetic(&SyntheticConfig::default(), 1);
    let run = |make: &dyn Fn() -> Box<dyn Tracker>, seq: &sequence::Sequence, base: bool| {
        simd::set_portable_kernels(base);
        let mut t = make();
        let (boxes, _) =
            run_tracker(t.as_mut(), seq.width, seq.height, &seq.frames, seq.truth[0]).unwrap();
        simd::set_portable_kernels(false);
        boxes
    };
    let kcf = || Box::new(Kcf::default()) as Box<dyn Tracker>;
    let mil = || Box::new(Mil::default()) as Box<dyn Tracker>;
    for (name, make, seq) in [
        (
            "kcf person",
            &kcf as &dyn Fn() -> Box<dyn Tracker>,
            &person_seq,
        ),
        ("kcf synthetic", &kcf, &synthetic_seq),
        ("mil person", &mil, &person_seq),
    ] {
        let (auto, base) = (run(make, seq, false), run(make, seq, true));
        assert_eq!(auto, base, "{name}");
        assert!(auto.iter().filter(|b| b.is_some()).count() > 10, "{name}");
    }
}

/// KCF that sees a blank grey image instead of the camera frame on calls `hide` (the
/// target hidden for a few frames), the real frames otherwise.
struct Hidden {
    inner: Kcf,
    calls: usize,
    hide: std::ops::Range<usize>,
    grey: Vec<u8>,
}

impl Tracker for Hidden {
    fn init(&mut self, frame: ImageView<'_>, bbox: Rect) -> Result<(), TrackerError> {
        self.grey = vec![128; frame.rgb.len()];
        self.inner.init(frame, bbox)
    }
    fn update(&mut self, frame: ImageView<'_>) -> Option<(Rect, f64)> {
        self.calls += 1;
        if self.hide.contains(&self.calls) {
            let blank = ImageView {
                rgb: &self.grey,
                ..frame
            };
            return self.inner.update(blank);
        }
        self.inner.update(frame)
    }
    fn name(&self) -> &'static str {
        "hidden-kcf"
    }
}

#[test]
fn the_three_stage_controller_retries_a_lost_tracker_by_default_and_can_give_up() {
    let sc = person_scenario();
    let mut env = tracking_env::TrackingEnv::new(sc.clone()).unwrap();
    let hide = 10..16;
    let fly = |on_lost: OnLost, env: &mut tracking_env::TrackingEnv| {
        let tracker = Hidden {
            inner: Kcf::default(),
            calls: 0,
            hide: hide.clone(),
            grey: Vec::new(),
        };
        let mut ctrl = ThreeStageController::new(tracker, &sc, ThreeStageGains::default())
            .with_on_lost(on_lost);
        let m = tracking_env::episode::run_episode(env, &mut ctrl, 0, 101, None).unwrap();
        (m.steps, ctrl.boxes.clone(), ctrl.tracker.calls)
    };
    let (retry_steps, retry_boxes, retry_calls) = fly(OnLost::Retry, &mut env);
    let (give_steps, give_boxes, give_calls) = fly(OnLost::GiveUp, &mut env);
    // Both lose the target on the blank frames (box index = call index: box 0 is the
    // initialisation frame).
    let first_lost = |b: &[Option<Rect>]| b.iter().position(|x| x.is_none()).unwrap();
    assert!(hide.contains(&first_lost(&retry_boxes)), "{retry_boxes:?}");
    assert_eq!(first_lost(&retry_boxes), first_lost(&give_boxes));
    // Retry asks the tracker on every frame and flies on its box again once the real
    // frames are back; give-up stops asking.
    // (The first act sees the initialisation frame and does not call the tracker.)
    assert_eq!(retry_calls, retry_steps as usize - 1);
    assert!(
        retry_boxes[hide.end..].iter().take(5).all(|b| b.is_some()),
        "retry did not recover: {:?}",
        &retry_boxes[hide.end..hide.end + 5]
    );
    assert!(
        give_boxes[first_lost(&give_boxes)..]
            .iter()
            .all(|b| b.is_none())
    );
    assert_eq!(give_calls, first_lost(&give_boxes));
    assert!(
        retry_steps >= give_steps,
        "retry {retry_steps} vs give up {give_steps}"
    );
}
