//! The training smoke test: a few PPO iterations of the paper's network on a shortened
//! training scenario write metrics, checkpoints and the learning curve; resume continues
//! the run; the checkpoint flies as `--controller learned`.

use std::path::PathBuf;

use tracking_baselines::LearnedController;
use tracking_bench::train::{TrainConfig, train};
use tracking_env::episode::run_episode;

fn tmp(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("tb-train-{tag}-{}", std::process::id()));
    std::fs::remove_dir_all(&d).ok();
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn a_short_run_writes_metrics_checkpoints_and_resumes() {
    let dir = tmp("smoke");
    let root = env!("CARGO_MANIFEST_DIR");
    // The training scenario with short episodes.
    let sc = std::fs::read_to_string(format!("{root}/../tracking-env/scenarios/train.toml"))
        .unwrap()
        .replace("step_limit = 2000", "step_limit = 12");
    let sc_path = dir.join("smoke.toml");
    std::fs::write(&sc_path, sc).unwrap();
    let cfg_text = format!(
        "scenario = {:?}\nnum_envs = 2\nthreads = 1\n[ppo]\nnum_steps = 8\nminibatch_size = 8\nupdate_epochs = 1\ncheckpoint_every = 1\ntotal_iterations = 2\nseed = 5\n",
        sc_path.display().to_string()
    );
    let cfg_path = dir.join("smoke-config.toml");
    std::fs::write(&cfg_path, &cfg_text).unwrap();
    let cfg = TrainConfig::from_path(&cfg_path).unwrap();
    let out = dir.join("run");
    let first = train(&cfg, &out, None, false).unwrap();
    assert_eq!(first.len(), 2);
    assert!(
        first
            .iter()
            .all(|m| m.seg_loss > 0.0 && m.dep_loss >= 0.0 && m.policy_loss.is_finite())
    );
    assert!(out.join("learning_curve.png").exists());
    let ckpt = ppo_aux::run::checkpoint_path(&out, 2);
    assert!(ckpt.exists() && ckpt.with_extension("json").exists());
    // Resume to iteration 3.
    let cfg3 = TrainConfig {
        ppo: ppo_aux::PpoConfig {
            total_iterations: 3,
            ..cfg.ppo.clone()
        },
        ..cfg
    };
    let more = train(&cfg3, &out, Some(&ckpt), false).unwrap();
    assert_eq!(more.len(), 1);
    assert_eq!(more[0].iteration, 3);
    assert_eq!(more[0].global_step, 3 * 2 * 8);
    let lines = ppo_aux::metrics::read_jsonl(&out.join("metrics.jsonl")).unwrap();
    assert_eq!(
        lines.iter().map(|m| m.iteration).collect::<Vec<_>>(),
        vec![1, 2, 3]
    );
    // The checkpoint flies.
    let sc = tracking_env::Scenario::from_path(&sc_path).unwrap();
    let mut env = tracking_env::TrackingEnv::new(sc.clone()).unwrap();
    let mut ctrl = LearnedController::load(&ppo_aux::run::checkpoint_path(&out, 3)).unwrap();
    // The checkpoint records the command scales its actions were learned at.
    assert_eq!(
        ctrl.learned_at(),
        Some(tracking_baselines::learned::CommandScales::of(&sc))
    );
    let m = run_episode(&mut env, &mut ctrl, 0, 1, None).unwrap();
    assert!(m.steps >= 1);
    // Unknown keys in the config are rejected.
    std::fs::write(&cfg_path, format!("{cfg_text}bogus = 1\n")).unwrap();
    assert!(TrainConfig::from_path(&cfg_path).is_err());
    std::fs::remove_dir_all(dir).ok();
}

/// The shipped configurations parse and validate; `paper.toml` keeps Table 1's values and
/// the variants differ from it only where their comments say.
#[test]
fn the_shipped_configs_parse_and_differ_only_where_documented() {
    let root = env!("CARGO_MANIFEST_DIR");
    let load = |name: &str| {
        TrainConfig::from_path(&PathBuf::from(format!("{root}/configs/{name}"))).unwrap()
    };
    let paper = load("paper.toml");
    assert_eq!(paper.ppo.learning_rate, 5e-5);
    assert_eq!(paper.ppo.num_steps, 2048);
    assert_eq!(paper.ppo.minibatch_size, 640);
    let chunked = load("paper-chunked.toml");
    assert_eq!(chunked.ppo.chunk_len, 32);
    assert_eq!(chunked.ppo.learning_rate, paper.ppo.learning_rate);
    let fast_lr = load("paper-chunked-lr3e-4.toml");
    assert_eq!(fast_lr.ppo.learning_rate, 3e-4);
    let mut same = fast_lr;
    same.ppo.learning_rate = chunked.ppo.learning_rate;
    assert_eq!(format!("{same:?}"), format!("{chunked:?}"));
    let mastery = load("mastery.toml");
    assert_eq!(mastery.ppo.dep_channels, ppo_aux::DepChannels::First);
    assert_eq!((mastery.num_envs, mastery.ppo.num_steps), (8, 512));
    // The generalisation fine-tune: mastery's recipe but for its learning rate and length,
    // on `train` and `train-varied` alternately.
    let generalise = load("generalise.toml");
    assert_eq!(
        generalise.extra_scenarios,
        vec![PathBuf::from("train-varied")]
    );
    let env = generalise
        .build_env(&generalise.load_scenario().unwrap())
        .unwrap();
    let names: Vec<_> = env.envs().map(|e| e.scenario().name.clone()).collect();
    assert_eq!(names.len(), 8);
    assert_eq!(
        names[..2],
        ["train".to_string(), "train-varied".to_string()]
    );
    assert_eq!(names[6..], names[..2]);
    let steady = load("generalise-steady.toml");
    assert_eq!(
        steady.extra_scenarios,
        vec![PathBuf::from("train-varied"), PathBuf::from("train-steady")]
    );
    let mut same = steady;
    same.extra_scenarios.truncate(1);
    same.ppo.total_iterations = generalise.ppo.total_iterations;
    assert_eq!(format!("{same:?}"), format!("{generalise:?}"));
    let mut same = generalise.clone();
    same.extra_scenarios.clear();
    same.ppo.learning_rate = mastery.ppo.learning_rate;
    same.ppo.total_iterations = mastery.ppo.total_iterations;
    assert_eq!(format!("{same:?}"), format!("{mastery:?}"));
    let mut bad = generalise;
    bad.extra_scenarios = vec!["no-such-scenario".into()];
    assert!(bad.build_env(&bad.load_scenario().unwrap()).is_err());
    let d = tracking_bench::train::DistillRunConfig::from_path(&PathBuf::from(format!(
        "{root}/configs/distill.toml"
    )))
    .unwrap();
    assert_eq!(d.network.action_dim, 2);
    // The faster route differs from it in beta's decay and the run's length and
    // checkpoints only.
    let agg = tracking_bench::train::DistillRunConfig::from_path(&PathBuf::from(format!(
        "{root}/configs/distill-aggregate.toml"
    )))
    .unwrap();
    assert_eq!(
        (agg.distill.replay_iterations, agg.distill.beta_decay),
        (2, 0.95)
    );
    let mut same = agg;
    same.distill.replay_iterations = d.distill.replay_iterations;
    same.distill.beta_decay = d.distill.beta_decay;
    same.distill.checkpoint_every = d.distill.checkpoint_every;
    same.distill.total_iterations = d.distill.total_iterations;
    assert_eq!(format!("{same:?}"), format!("{d:?}"));
    // The clearance teacher's run: stage 3 but for the teacher and the seed.
    let distill = |name: &str| {
        tracking_bench::train::DistillRunConfig::from_path(&PathBuf::from(format!(
            "{root}/configs/{name}"
        )))
        .unwrap()
    };
    let clear = distill("realistic-dagger-clear.toml");
    let stage3 = distill("realistic-dagger-stage3.toml");
    assert_eq!(
        clear.teacher_clearance,
        Some(tracking_bench::train::TeacherClearance {
            radius: 2.0,
            k: 2.0
        })
    );
    assert_eq!(stage3.teacher_clearance, None);
    let mut same = clear;
    same.teacher_clearance = None;
    same.distill.seed = stage3.distill.seed;
    assert_eq!(format!("{same:?}"), format!("{stage3:?}"));
}

fn short_scenario(dir: &std::path::Path, steps: u32) -> PathBuf {
    let root = env!("CARGO_MANIFEST_DIR");
    let sc = std::fs::read_to_string(format!("{root}/../tracking-env/scenarios/train.toml"))
        .unwrap()
        .replace("step_limit = 2000", &format!("step_limit = {steps}"));
    let p = dir.join("short.toml");
    std::fs::write(&p, sc).unwrap();
    p
}

/// `--resume` with changed settings is refused with the differing field named; a longer
/// `total_iterations` is applied.
#[test]
fn resume_refuses_a_changed_config_and_applies_a_new_length() {
    let dir = tmp("resume-cfg");
    let sc_path = short_scenario(&dir, 12);
    let cfg_text = format!(
        "scenario = {:?}\nnum_envs = 2\nthreads = 1\n[ppo]\nnum_steps = 8\nminibatch_size = 8\nupdate_epochs = 1\ncheckpoint_every = 1\ntotal_iterations = 1\nseed = 5\n",
        sc_path.display().to_string()
    );
    let cfg_path = dir.join("c.toml");
    std::fs::write(&cfg_path, &cfg_text).unwrap();
    let cfg = TrainConfig::from_path(&cfg_path).unwrap();
    let out = dir.join("run");
    train(&cfg, &out, None, false).unwrap();
    let ckpt = ppo_aux::run::checkpoint_path(&out, 1);
    let mut changed = cfg.clone();
    changed.ppo.learning_rate = 1e-3;
    let err = train(&changed, &out, Some(&ckpt), false)
        .unwrap_err()
        .to_string();
    assert!(err.contains("learning_rate"), "{err}");
    let mut longer = cfg;
    longer.ppo.total_iterations = 2;
    let ran = train(&longer, &out, Some(&ckpt), false).unwrap();
    assert_eq!(ran.len(), 1);
    std::fs::remove_dir_all(dir).ok();
}

/// A short distillation run learns from the oracle's labels, checkpoints, and a resumed
/// run ends with the same weights as an uninterrupted one.
#[test]
fn distillation_runs_checkpoints_and_resumes_exactly() {
    use tracking_bench::train::{DistillRunConfig, distill};
    let dir = tmp("distill");
    let sc_path = short_scenario(&dir, 40);
    let cfg_text = format!(
        "scenario = {:?}\nnum_envs = 2\nthreads = 1\n[distill]\nnum_steps = 16\nminibatch_size = 16\nchunk_len = 8\nupdate_epochs = 1\nreplay_iterations = 1\ncheckpoint_every = 1\ntotal_iterations = 2\nseed = 3\n",
        sc_path.display().to_string()
    );
    let cfg_path = dir.join("d.toml");
    std::fs::write(&cfg_path, &cfg_text).unwrap();
    let cfg = DistillRunConfig::from_path(&cfg_path).unwrap();
    let whole = distill(&cfg, &dir.join("whole"), None, false).unwrap();
    assert_eq!(whole.len(), 2);
    assert!(
        whole
            .iter()
            .all(|m| m.policy_loss.is_finite() && m.policy_loss > 0.0)
    );
    assert!(whole.iter().all(|m| m.beta.is_some() && m.seg_loss > 0.0));
    let mut one = cfg.clone();
    one.distill.total_iterations = 1;
    let part = dir.join("part");
    distill(&one, &part, None, false).unwrap();
    distill(
        &cfg,
        &part,
        Some(&ppo_aux::run::checkpoint_path(&part, 1)),
        false,
    )
    .unwrap();
    let a = std::fs::read(ppo_aux::run::checkpoint_path(&dir.join("whole"), 2)).unwrap();
    let b = std::fs::read(ppo_aux::run::checkpoint_path(&part, 2)).unwrap();
    assert!(
        a == b,
        "resumed distillation differs from the uninterrupted run"
    );
    // A distilled checkpoint initialises PPO (`train --init`).
    let ppo_text = format!(
        "scenario = {:?}\nnum_envs = 2\nthreads = 1\n[ppo]\nnum_steps = 8\nminibatch_size = 8\nupdate_epochs = 1\ncheckpoint_every = 1\ntotal_iterations = 1\nseed = 5\n",
        sc_path.display().to_string()
    );
    let ppo_path = dir.join("p.toml");
    std::fs::write(&ppo_path, &ppo_text).unwrap();
    let ppo = TrainConfig::from_path(&ppo_path).unwrap();
    let init = ppo_aux::run::checkpoint_path(&part, 2);
    tracking_bench::train::train_from(&ppo, &dir.join("ft"), None, Some(&init), false).unwrap();
    std::fs::remove_dir_all(dir).ok();
}

/// `anneal_lr` takes the distillation's step size linearly to 0 over the run (as PPO's),
/// and without it the step size stays the configured one.
#[test]
fn distillation_anneals_its_learning_rate_over_the_run() {
    use tracking_bench::train::{DistillRunConfig, distill};
    let dir = tmp("distill-anneal");
    let sc_path = short_scenario(&dir, 30);
    let text = |anneal: bool| {
        format!(
            "scenario = {:?}\nnum_envs = 2\nthreads = 1\n[distill]\nnum_steps = 8\nminibatch_size = 8\nchunk_len = 8\nupdate_epochs = 1\nreplay_iterations = 1\ncheckpoint_every = 1\ntotal_iterations = 4\nlearning_rate = 4e-4\nanneal_lr = {anneal}\nseed = 3\n",
            sc_path.display().to_string()
        )
    };
    for anneal in [true, false] {
        let cfg_path = dir.join(format!("d-{anneal}.toml"));
        std::fs::write(&cfg_path, text(anneal)).unwrap();
        let cfg = DistillRunConfig::from_path(&cfg_path).unwrap();
        assert_eq!(cfg.distill.anneal_lr, anneal);
        let ran = distill(&cfg, &dir.join(format!("run-{anneal}")), None, false).unwrap();
        let lrs: Vec<f64> = ran.iter().map(|m| m.learning_rate).collect();
        let want: Vec<f64> = if anneal {
            vec![4e-4, 3e-4, 2e-4, 1e-4]
        } else {
            vec![4e-4; 4]
        };
        for (got, want) in lrs.iter().zip(&want) {
            assert!((got - want).abs() < 1e-12, "anneal {anneal}: {lrs:?}");
        }
    }
    std::fs::remove_dir_all(dir).ok();
}

/// Prioritised replay (`priority_alpha`) repeats itself for one seed and trains on other
/// minibatches than the uniform shuffle.
#[test]
fn prioritised_distillation_is_deterministic_and_not_uniform() {
    use tracking_bench::train::{DistillRunConfig, distill};
    let dir = tmp("distill-priority");
    let sc_path = short_scenario(&dir, 30);
    let run = |alpha: f64, tag: &str| {
        let cfg_path = dir.join(format!("d-{tag}.toml"));
        std::fs::write(
            &cfg_path,
            format!(
                "scenario = {:?}\nnum_envs = 2\nthreads = 1\n[distill]\nnum_steps = 8\nminibatch_size = 4\nchunk_len = 4\nupdate_epochs = 2\nreplay_iterations = 2\ncheckpoint_every = 2\ntotal_iterations = 2\npriority_alpha = {alpha}\nseed = 5\n",
                sc_path.display().to_string()
            ),
        )
        .unwrap();
        let cfg = DistillRunConfig::from_path(&cfg_path).unwrap();
        assert_eq!(cfg.distill.priority_alpha, alpha);
        distill(&cfg, &dir.join(format!("run-{tag}")), None, false)
            .unwrap()
            .iter()
            .map(|m| m.policy_loss)
            .collect::<Vec<f64>>()
    };
    let a = run(2.0, "a");
    assert_eq!(a, run(2.0, "b"));
    assert_ne!(a, run(0.0, "uniform"));
    std::fs::remove_dir_all(dir).ok();
}

/// Batched evaluation flies the same episodes as one controller per episode.
#[test]
fn batched_evaluation_matches_single_episodes() {
    let dir = tmp("eval");
    let sc_path = short_scenario(&dir, 60);
    let sc = tracking_env::Scenario::from_path(&sc_path).unwrap();
    let root = env!("CARGO_MANIFEST_DIR");
    let model = PathBuf::from(format!("{root}/../models/learned.safetensors"));
    let (net, _) = rl_policy::FastNet::load(&model).unwrap();
    let seeds = [7u64, 8, 9];
    let batched =
        tracking_baselines::learned::evaluate(&net, tracking_env::FrameStack::PAPER, &sc, &seeds)
            .unwrap();
    let mut env = tracking_env::TrackingEnv::new(sc).unwrap();
    for (k, &s) in seeds.iter().enumerate() {
        let mut ctrl = LearnedController::load(&model).unwrap();
        let one = run_episode(&mut env, &mut ctrl, k, s, None).unwrap();
        assert_eq!(one.steps, batched[k].steps, "seed {s}");
        assert!((one.episode_return - batched[k].episode_return).abs() < 1e-3);
    }
    std::fs::remove_dir_all(dir).ok();
}

/// The shipped models carry the exact configuration they were trained with: the `.toml`
/// beside each parses to the settings its sidecar records, and the sidecar names the
/// validation and test seeds it was scored on.
#[test]
fn the_shipped_models_match_their_configs_and_name_their_seeds() {
    let root = format!("{}/..", env!("CARGO_MANIFEST_DIR"));
    let side = |name: &str| -> serde_json::Value {
        serde_json::from_str(
            &std::fs::read_to_string(format!("{root}/models/{name}.json")).unwrap(),
        )
        .unwrap()
    };
    // Each PPO-trained model and the config it was trained with: `learned` was fine-tuned
    // from `learned-varied`, itself from `learned-mastery` (a fresh network); `distilled` is
    // the distillation (`distilled-dagger`) fine-tuned with PPO.
    let mut sides = Vec::new();
    for (model, config) in [
        ("learned", "generalise-steady"),
        ("learned-varied", "generalise"),
        ("learned-mastery", "mastery"),
        ("distilled", "finetune"),
    ] {
        let toml = format!("{root}/models/{model}.toml");
        let cfg = TrainConfig::from_path(&PathBuf::from(&toml)).unwrap();
        let s = side(model);
        let ppo: ppo_aux::PpoConfig =
            serde_json::from_value(s["extra"]["trainer"]["config"].clone()).unwrap();
        assert_eq!(ppo, cfg.ppo, "{model}");
        let arch: rl_policy::TrackerNetConfig =
            serde_json::from_value(s["architecture"].clone()).unwrap();
        assert_eq!(arch, cfg.network, "{model}");
        assert_eq!(
            std::fs::read(&toml).unwrap(),
            std::fs::read(format!("{root}/tracking-bench/configs/{config}.toml")).unwrap(),
            "models/{model}.toml is configs/{config}.toml byte for byte"
        );
        sides.push(s);
    }
    let dagger = tracking_bench::train::DistillRunConfig::from_path(&PathBuf::from(format!(
        "{root}/models/distilled-dagger.toml"
    )))
    .unwrap();
    let g = side("distilled-dagger");
    let dc: ppo_aux::DistillConfig =
        serde_json::from_value(g["extra"]["distill"]["config"].clone()).unwrap();
    assert_eq!(dc, dagger.distill);
    sides.push(g);
    // The realistic model (stage 3 of DAgger on the realistic family, at the suite's
    // scales) and its ground-filled variant (the same stages with `frame_stack.ground`).
    let suite = tracking_env::Scenario::load("suite-single", None).unwrap();
    for (model, config, filled) in [
        ("realistic", "realistic-dagger-stage3", false),
        ("realistic-fill", "realistic-fill-dagger-stage3", true),
    ] {
        let toml = format!("{root}/models/{model}.toml");
        let cfg =
            tracking_bench::train::DistillRunConfig::from_path(&PathBuf::from(&toml)).unwrap();
        assert_eq!(
            std::fs::read(&toml).unwrap(),
            std::fs::read(format!("{root}/tracking-bench/configs/{config}.toml")).unwrap(),
            "models/{model}.toml is configs/{config}.toml byte for byte"
        );
        let s = side(model);
        let dc: ppo_aux::DistillConfig =
            serde_json::from_value(s["extra"]["distill"]["config"].clone()).unwrap();
        assert_eq!(dc, cfg.distill, "{model}");
        let scales: tracking_baselines::learned::CommandScales =
            serde_json::from_value(s["extra"]["command_scales"].clone()).unwrap();
        assert_eq!(
            scales,
            tracking_baselines::learned::CommandScales::of(&suite),
            "{model}"
        );
        let stack = tracking_baselines::learned::frame_stack_of(
            &serde_json::from_value(s.clone()).unwrap(),
        )
        .unwrap();
        assert_eq!(stack, cfg.frame_stack, "{model}");
        assert_eq!(stack.ground.is_some(), filled, "{model}");
        sides.push(s);
    }
    for s in &sides {
        let ev = &s["extra"]["evaluation"];
        for key in ["train/validation", "train/test", "eval-25m/test"] {
            assert!(ev[key]["seeds"].is_string(), "{key} missing in a sidecar");
            assert!(ev[key]["episodes"].as_u64().unwrap() >= 30);
        }
    }
}

/// Scenarios load by shipped name from any directory, and a config's relative scenario
/// path is taken from the config file's directory, not the working directory.
#[test]
fn scenarios_load_by_name_and_config_paths_are_config_relative() {
    let root = env!("CARGO_MANIFEST_DIR");
    for (name, file) in [
        ("train", "train"),
        ("eval-25m", "eval-25m"),
        ("eval-25m-fixed-colours", "eval-25m-fixed-colours"),
    ] {
        let by_name = tracking_env::Scenario::load(name, None).unwrap();
        let by_file = tracking_env::Scenario::from_path(format!(
            "{root}/../tracking-env/scenarios/{file}.toml"
        ))
        .unwrap();
        assert_eq!(by_name, by_file, "{name}");
    }
    let err = tracking_env::Scenario::load("no-such-scenario", None).unwrap_err();
    assert!(err.to_string().contains("eval-25m"), "{err}");
    // A config beside its own scenario file, loaded from elsewhere.
    let dir = std::env::temp_dir().join(format!("tb-config-rel-{}", std::process::id()));
    std::fs::create_dir_all(dir.join("sub")).unwrap();
    std::fs::write(
        dir.join("sub/mine.toml"),
        "name = \"mine\"\nstep_limit = 77\n",
    )
    .unwrap();
    std::fs::write(dir.join("run.toml"), "scenario = \"sub/mine.toml\"\n").unwrap();
    let cfg = TrainConfig::from_path(&dir.join("run.toml")).unwrap();
    let sc = cfg.load_scenario().unwrap();
    assert_eq!((sc.name.as_str(), sc.step_limit), ("mine", 77));
    std::fs::remove_dir_all(&dir).ok();
    // The shipped models are found without a path.
    let m = tracking_baselines::learned::shipped_model("learned").unwrap();
    assert!(m.ends_with("models/learned.safetensors"), "{}", m.display());
    assert!(tracking_baselines::learned::shipped_model("no-such-model").is_err());
}

/// A run killed with SIGKILL at many moments (between and during iterations, plotting and
/// checkpoint writes), each time resumed from its newest checkpoint, ends with the same
/// weights, bit for bit, as an uninterrupted run with the same seed; its metrics log holds
/// each iteration once. A torn metrics line, a stray temporary file and a sidecar without
/// its tensors (what kills during writes leave) do not stop the resume.
#[test]
fn a_run_killed_at_random_moments_resumes_to_the_same_weights() {
    use std::process::{Command, Stdio};
    use std::time::{Duration, Instant};
    let dir = tmp("sigkill");
    let root = env!("CARGO_MANIFEST_DIR");
    let sc = std::fs::read_to_string(format!("{root}/../tracking-env/scenarios/train.toml"))
        .unwrap()
        .replace("step_limit = 2000", "step_limit = 12");
    std::fs::write(dir.join("short.toml"), sc).unwrap();
    let iterations = 10;
    std::fs::write(
        dir.join("run.toml"),
        format!(
            "scenario = \"short.toml\"\nnum_envs = 2\nthreads = 1\n[ppo]\nnum_steps = 8\nminibatch_size = 8\nupdate_epochs = 1\ncheckpoint_every = 1\ntotal_iterations = {iterations}\nseed = 9\n"
        ),
    )
    .unwrap();
    let bin = env!("CARGO_BIN_EXE_tracking-bench");
    let spawn = |out: &std::path::Path| {
        let mut c = Command::new(bin);
        c.args(["train", "--config"])
            .arg(dir.join("run.toml"))
            .arg("--out")
            .arg(out)
            .stdout(Stdio::null())
            .stderr(Stdio::null());
        if let Some(p) = ppo_aux::run::latest_checkpoint(out) {
            c.arg("--resume").arg(p);
        }
        c.spawn().unwrap()
    };
    let reference = dir.join("reference");
    assert!(spawn(&reference).wait().unwrap().success());
    let killed = dir.join("killed");
    let logged = |d: &std::path::Path| {
        std::fs::read_to_string(d.join("metrics.jsonl")).map_or(0, |t| t.lines().count())
    };
    let mut kills = 0;
    // Each kill lands a fixed few milliseconds after the run logs a new iteration: while it
    // plots, writes a checkpoint or starts the next iteration (a fixed list, so the test
    // repeats whatever the machine's speed).
    let delays_ms = [0u64, 7, 23, 41, 3, 60, 15, 30];
    for d in delays_ms.iter().cycle().take(24) {
        if kills >= 6 {
            break;
        }
        let before = logged(&killed);
        let mut child = spawn(&killed);
        let t0 = Instant::now();
        while logged(&killed) <= before && child.try_wait().unwrap().is_none() {
            assert!(t0.elapsed() < Duration::from_secs(120), "no progress");
            std::thread::sleep(Duration::from_millis(2));
        }
        std::thread::sleep(Duration::from_millis(*d));
        if child.try_wait().unwrap().is_none() {
            child.kill().unwrap(); // SIGKILL
            kills += 1;
        }
        child.wait().unwrap();
    }
    assert!(kills >= 5, "only {kills} kills landed before the run ended");
    // What a kill during a write leaves behind: a torn metrics line, a temporary file, a
    // sidecar whose tensors were never written.
    use std::io::Write;
    let mut f = std::fs::OpenOptions::new()
        .append(true)
        .open(killed.join("metrics.jsonl"))
        .unwrap();
    write!(f, "{{\"iteration\": 99, \"glob").unwrap();
    drop(f);
    let ck = killed.join("checkpoints");
    std::fs::write(ck.join(".iter-000099.safetensors.tmp1"), b"partial").unwrap();
    if let Some(last) = ppo_aux::run::latest_checkpoint(&killed) {
        let it: usize = last.file_stem().unwrap().to_string_lossy()[5..]
            .parse()
            .unwrap();
        if it < iterations {
            let next = ppo_aux::run::checkpoint_path(&killed, it + 1);
            std::fs::copy(last.with_extension("json"), next.with_extension("json")).unwrap();
        }
    }
    assert!(spawn(&killed).wait().unwrap().success());
    let last =
        |d: &std::path::Path| std::fs::read(ppo_aux::run::checkpoint_path(d, iterations)).unwrap();
    assert!(
        last(&reference) == last(&killed),
        "the resumed run's weights differ from the uninterrupted run's"
    );
    let its: Vec<usize> = ppo_aux::metrics::read_jsonl(&killed.join("metrics.jsonl"))
        .unwrap()
        .iter()
        .map(|m| m.iteration)
        .collect();
    assert_eq!(its, (1..=iterations).collect::<Vec<_>>());
    std::fs::remove_dir_all(&dir).ok();
}

/// Distillation mixes scenarios that share the command scales, each actor taught by its
/// own scenario's oracle, and records the scales in every checkpoint; scenarios with
/// other scales are refused by name.
#[test]
fn distillation_mixes_scenarios_and_records_their_command_scales() {
    use tracking_bench::train::{DistillRunConfig, distill};
    let dir = tmp("distill-mixed");
    let first = short_scenario(&dir, 30);
    let text = std::fs::read_to_string(&first).unwrap();
    let second = dir.join("second.toml");
    std::fs::write(
        &second,
        text.replace("name = \"train\"", "name = \"second\"") + "\n[random_props]\nmax_count = 3\n",
    )
    .unwrap();
    let faster = dir.join("faster.toml");
    std::fs::write(
        &faster,
        text.replace("name = \"train\"", "name = \"faster\"\nc_fb = 2.5"),
    )
    .unwrap();
    let write_cfg = |extra: &PathBuf| {
        let p = dir.join("m.toml");
        std::fs::write(
            &p,
            format!(
                "scenario = {:?}\nextra_scenarios = [{:?}]\nnum_envs = 2\nthreads = 1\n[distill]\nnum_steps = 8\nminibatch_size = 8\nchunk_len = 8\nupdate_epochs = 1\nreplay_iterations = 1\ncheckpoint_every = 1\ntotal_iterations = 1\nseed = 3\n",
                first.display().to_string(),
                extra.display().to_string()
            ),
        )
        .unwrap();
        DistillRunConfig::from_path(&p).unwrap()
    };
    let out = dir.join("ok");
    distill(&write_cfg(&second), &out, None, false).unwrap();
    let ctrl = LearnedController::load(&ppo_aux::run::checkpoint_path(&out, 1)).unwrap();
    let sc = tracking_env::Scenario::from_path(&first).unwrap();
    assert_eq!(
        ctrl.learned_at(),
        Some(tracking_baselines::learned::CommandScales::of(&sc))
    );
    // A second stage starts from the first's weights; `--init` with `--resume`, or from a
    // missing file, is refused.
    use tracking_bench::train::distill_from;
    let ckpt = ppo_aux::run::checkpoint_path(&out, 1);
    let cfg = write_cfg(&second);
    distill_from(&cfg, &dir.join("stage2"), None, Some(&ckpt), false).unwrap();
    assert!(distill_from(&cfg, &dir.join("x"), Some(&ckpt), Some(&ckpt), false).is_err());
    assert!(
        distill_from(
            &cfg,
            &dir.join("y"),
            None,
            Some(&dir.join("none.safetensors")),
            false
        )
        .is_err()
    );
    let e = distill(&write_cfg(&faster), &dir.join("bad"), None, false)
        .expect_err("scenarios with other command scales must be refused");
    assert!(e.to_string().contains("faster"), "{e}");
    std::fs::remove_dir_all(dir).ok();
}

#[test]
fn a_template_stack_trains_records_itself_and_needs_a_four_frame_network() {
    use tracking_bench::train::{DistillRunConfig, distill};
    let dir = tmp("distill-template");
    let sc = short_scenario(&dir, 30);
    let write_cfg = |frames: usize| {
        let p = dir.join(format!("t{frames}.toml"));
        std::fs::write(
            &p,
            format!(
                "scenario = {:?}\nnum_envs = 2\nthreads = 1\n[frame_stack]\ntemplate = true\n[distill]\nnum_steps = 8\nminibatch_size = 8\nchunk_len = 8\nupdate_epochs = 1\nreplay_iterations = 1\ncheckpoint_every = 1\ntotal_iterations = 1\nseed = 3\n[network]\nframes = {frames}\n",
                sc.display().to_string()
            ),
        )
        .unwrap();
        p
    };
    let e = DistillRunConfig::from_path(&write_cfg(3)).expect_err("3 frames with a template");
    assert!(e.to_string().contains("frame_stack"), "{e}");
    let cfg = DistillRunConfig::from_path(&write_cfg(4)).unwrap();
    assert_eq!(cfg.frame_stack, tracking_env::FrameStack::TEMPLATE);
    let out = dir.join("ok");
    distill(&cfg, &out, None, false).unwrap();
    let ctrl = LearnedController::load(&ppo_aux::run::checkpoint_path(&out, 1)).unwrap();
    assert_eq!(ctrl.frame_stack(), tracking_env::FrameStack::TEMPLATE);
    let flown = ctrl
        .evaluate(&tracking_env::Scenario::from_path(&sc).unwrap(), &[5])
        .unwrap();
    assert_eq!(flown.len(), 1);
    std::fs::remove_dir_all(dir).ok();
}
