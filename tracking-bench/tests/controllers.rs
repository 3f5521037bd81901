//! Every controller of the registry flies the vector env the way it flies one
//! environment: the sensors of each lane (`TrackingEnv::control_input`), reset when its
//! lane starts an episode. The first episode of each lane equals `run_episode` on its seed.

use ppo_aux::VecEnv;
use tracking_baselines::ControllerSpec;
use tracking_env::episode::run_episode;
use tracking_env::vec_env::episode_seed;
use tracking_env::{HighLevel, Scenario, TrackingEnv, TrackingVecEnv};

fn short() -> Scenario {
    Scenario {
        step_limit: 120,
        ..Scenario::default()
    }
}

/// Steps of each lane's first episode under the vector env, with one controller per lane.
fn vec_first_episodes(spec: &ControllerSpec, sc: &Scenario, lanes: usize, seed: u64) -> Vec<u32> {
    let mut venv = TrackingVecEnv::new(sc, lanes, 2).unwrap();
    venv.reset(seed).unwrap();
    let mut ctrls: Vec<Box<dyn HighLevel + Send>> =
        (0..lanes).map(|_| spec.build(sc).unwrap()).collect();
    for (env, c) in venv.envs().zip(ctrls.iter_mut()) {
        c.reset(&env.control_input(c.as_ref()));
    }
    let mut first: Vec<Option<u32>> = vec![None; lanes];
    let mut steps = vec![0u32; lanes];
    while first.iter().any(Option::is_none) {
        let actions: Vec<f32> = venv
            .envs()
            .zip(ctrls.iter_mut())
            .flat_map(|(env, c)| c.act(&env.control_input(c.as_ref())).unwrap())
            .collect();
        let s = venv.step(&actions).unwrap();
        let done: Vec<bool> = s
            .terminated
            .iter()
            .zip(s.truncated)
            .map(|(t, u)| *t || *u)
            .collect();
        for i in 0..lanes {
            steps[i] += 1;
            if done[i] {
                first[i].get_or_insert(steps[i]);
                steps[i] = 0;
            }
        }
        // A lane that autoreset starts its controller's episode too.
        for ((env, c), d) in venv.envs().zip(ctrls.iter_mut()).zip(&done) {
            if *d {
                c.reset(&env.control_input(c.as_ref()));
            }
        }
    }
    first.into_iter().map(Option::unwrap).collect()
}

#[test]
fn every_controller_flies_the_vector_env_as_one_env() {
    let sc = short();
    let seed = 40;
    for name in ["oracle", "kcf", "mil", "hover", "kcf+guard", "oracle+guard"] {
        let spec: ControllerSpec = name.parse().unwrap();
        let vec = vec_first_episodes(&spec, &sc, 3, seed);
        let mut env = TrackingEnv::new(sc.clone()).unwrap();
        let mut ctrl = spec.build(&sc).unwrap();
        let one: Vec<u32> = (0..3)
            .map(|i| {
                run_episode(&mut env, ctrl.as_mut(), i, episode_seed(seed, i, 0), None)
                    .unwrap()
                    .steps
            })
            .collect();
        assert_eq!(vec, one, "{name}");
    }
}

#[test]
fn the_registry_names_every_controller_and_rejects_unknown_ones() {
    let names = ControllerSpec::names();
    for n in ["kcf", "mil", "mil-grey", "oracle", "hover"] {
        assert!(names.iter().any(|x| x == n), "{n} in {names:?}");
        let spec: ControllerSpec = n.parse().unwrap();
        assert_eq!(spec.name(), n);
        assert_eq!(spec.privileged(), n == "oracle");
    }
    // Both privileged built-ins say so (the node refuses them).
    assert!(
        "oracle-clear"
            .parse::<ControllerSpec>()
            .unwrap()
            .privileged()
    );
    let err = "no-such".parse::<ControllerSpec>().unwrap_err().to_string();
    assert!(err.contains("unknown controller `no-such`"), "{err}");
    let err = ControllerSpec::tracker("oracle")
        .err()
        .expect("not a tracker")
        .to_string();
    assert!(err.contains("unknown tracker"), "{err}");
    // A missing checkpoint is a typed error when it is built, not a hover.
    let spec = ControllerSpec::model(std::path::Path::new("/no/such/model.safetensors")).unwrap();
    assert_eq!(spec.name(), "model");
    assert!(spec.build(&short()).is_err());
}

#[test]
fn a_guarded_controller_is_named_for_its_inner_one_and_flies_as_its_wrapper() {
    let spec: ControllerSpec = "realistic+guard".parse().unwrap();
    assert_eq!(spec.name(), "realistic+guard");
    assert!(!spec.privileged());
    assert!(
        spec.model_path()
            .is_some_and(|p| p.ends_with("realistic.safetensors"))
    );
    assert!(
        "oracle+guard"
            .parse::<ControllerSpec>()
            .unwrap()
            .privileged()
    );
    assert_eq!(
        "kcf+guard".parse::<ControllerSpec>().unwrap().model_path(),
        None
    );
    for bad in ["kcf+guard+guard", "no-such+guard", "+guard"] {
        assert!(bad.parse::<ControllerSpec>().is_err(), "{bad}");
    }
    // The batched network path (every lane's actions capped after the forward pass) flies
    // the episodes of the wrapper flown one at a time.
    let mut sc = Scenario::shipped("suite-distractors").unwrap().unwrap();
    sc.step_limit = 150;
    let seeds = [720_003, 720_004];
    let batched = spec.episodes(&sc, &seeds, &mut |_| {}).unwrap();
    let mut env = TrackingEnv::new(sc.clone()).unwrap();
    let mut ctrl = spec.build(&sc).unwrap();
    for (k, (&seed, b)) in seeds.iter().zip(&batched).enumerate() {
        let one = run_episode(&mut env, ctrl.as_mut(), k, seed, None).unwrap();
        assert_eq!(
            (one.steps, one.tracked_steps, one.collision),
            (b.steps, b.tracked_steps, b.collision),
            "seed {seed}"
        );
    }
}
