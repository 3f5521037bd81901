//! The command line as a user runs it: summary lines and typed errors.

#[test]
fn the_cli_rollout_prints_its_summary_line() {
    let dir = std::env::temp_dir().join(format!("tb-cli-{}", std::process::id()));
    let scenario = dir.join("short.toml");
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(&scenario, "name = \"short\"\nstep_limit = 30\n").unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_tracking-bench"))
        .args([
            "rollout",
            "--controller",
            "oracle",
            "--episodes",
            "2",
            "--seed",
            "4",
        ])
        .arg("--scenario")
        .arg(&scenario)
        .arg("--out")
        .arg(dir.join("metrics"))
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    let last = stdout.lines().last().unwrap();
    assert!(
        last.starts_with("episodes=2 success_rate=0.000 mean_steps=30.0 mean_return="),
        "{last}"
    );
    assert!(dir.join("metrics/episodes.csv").exists() && dir.join("metrics/summary.json").exists());
    // A bad scenario file is an error naming it.
    std::fs::write(&scenario, "nmae = 3\n").unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_tracking-bench"))
        .args(["rollout", "--scenario"])
        .arg(&scenario)
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("short.toml"));
    std::fs::remove_dir_all(dir).ok();
}

#[test]
fn a_guarded_name_takes_the_model_flag_and_one_guard_only() {
    let dir = std::env::temp_dir().join(format!("tb-cli-guard-{}", std::process::id()));
    let model = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../models/realistic.safetensors"
    );
    let run = |name: &str| {
        std::process::Command::new(env!("CARGO_BIN_EXE_tracking-bench"))
            .args(["rollout", "--controller", name, "--model", model])
            .args([
                "--scenario",
                "suite-single",
                "--episodes",
                "1",
                "--seed",
                "7",
            ])
            .arg("--out")
            .arg(dir.join(name))
            .output()
            .unwrap()
    };
    let out = run("mine+guard");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let out = run("mine+guard+guard");
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("one guard is enough"));
    std::fs::remove_dir_all(dir).ok();
}

#[test]
fn average_writes_a_loadable_model_and_names_a_missing_checkpoint() {
    let dir = std::env::temp_dir().join(format!("tb-cli-avg-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let model = concat!(env!("CARGO_MANIFEST_DIR"), "/../models/learned.safetensors");
    let out_path = dir.join("avg.safetensors");
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_tracking-bench"))
        .args(["average", "--checkpoints", model, model])
        .args(["--recalibrate", "train", "--episodes", "1", "--out"])
        .arg(&out_path)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        stdout.contains("averaged=2 recalibrated_on=train episodes=1"),
        "{stdout}"
    );
    // The mean of a checkpoint and itself is that checkpoint; only the batch-norm
    // statistics are new.
    let (orig, _) = rl_policy::FastNet::load(std::path::Path::new(model)).unwrap();
    let (avg, sidecar) = rl_policy::FastNet::load(&out_path).unwrap();
    use rl_policy::Policy;
    let (a, b) = (orig.state_tensors(), avg.state_tensors());
    for (name, t) in &a {
        let same = t.flatten_all().unwrap().to_vec1::<f32>().unwrap()
            == b[name].flatten_all().unwrap().to_vec1::<f32>().unwrap();
        assert_eq!(same, !name.starts_with("enc.bn.running"), "{name}");
    }
    assert!(
        sidecar.extra["recalibrated"]["observations"]
            .as_u64()
            .unwrap()
            >= 128
    );
    // A missing checkpoint is an error naming it, and nothing is written.
    let missing = dir.join("missing.safetensors");
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_tracking-bench"))
        .args(["average", "--checkpoints", model])
        .arg(&missing)
        .arg("--out")
        .arg(dir.join("none.safetensors"))
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("missing"));
    assert!(!dir.join("none.safetensors").exists());
    std::fs::remove_dir_all(dir).ok();
}
