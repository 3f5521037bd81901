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
