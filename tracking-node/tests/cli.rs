//! The binary on a folder of PNG frames: one command row per readable frame, a corrupt
//! file logged and skipped, a missing folder or model a clean error.

use std::process::Command;

use tracking_env::{Oracle, Scenario, TrackingEnv};

fn exe() -> Command {
    Command::new(env!("CARGO_BIN_EXE_tracking-node"))
}

#[test]
fn a_folder_of_frames_gives_one_command_per_frame() {
    let dir = std::env::temp_dir().join(format!("tracking-node-frames-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let sc = Scenario::default();
    let mut env = TrackingEnv::new(sc.clone()).unwrap();
    let mut oracle = Oracle::for_scenario(&sc);
    env.reset(9).unwrap();
    for k in 0..12 {
        let f = env.frame();
        // Enlarged 2x, as a camera of the model's field of view at 128x128 would give.
        let img = image::RgbImage::from_fn(128, 128, |x, y| {
            let i = (((y / 2) * 64 + x / 2) * 3) as usize;
            image::Rgb([f.rgb[i], f.rgb[i + 1], f.rgb[i + 2]])
        });
        img.save(dir.join(format!("{k:04}.png"))).unwrap();
        let a = oracle.act(env.info()).to_vec();
        env.step(&a).unwrap();
    }
    std::fs::write(dir.join("0005.png"), b"not a png").unwrap();
    let out = exe()
        .args(["frames", dir.to_str().unwrap(), "--fps", "20"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let csv = String::from_utf8(out.stdout).unwrap();
    let rows: Vec<&str> = csv.lines().collect();
    assert_eq!(
        rows[0],
        "frame,stamp_s,forward_mps,yaw_rate_radps,hold,target_cells"
    );
    assert_eq!(rows.len(), 1 + 11, "{csv}");
    for r in &rows[1..] {
        let v: Vec<&str> = r.split(',').collect();
        let (f, y): (f64, f64) = (v[2].parse().unwrap(), v[3].parse().unwrap());
        assert!(f.abs() <= 0.8 && y.abs() <= 0.1, "{r}");
    }
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("0005.png"), "{err}");
    // Frame 6 comes 0.1 s after frame 4 (the corrupt one skipped): within the gap time.
    assert!(rows[6].starts_with("6,0.300,"), "{}", rows[6]);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_missing_folder_or_model_is_an_error_not_a_panic() {
    let out = exe()
        .args(["frames", "/nonexistent/frames"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("/nonexistent/frames"));
    let dir = std::env::temp_dir();
    let out = exe()
        .args([
            "frames",
            dir.to_str().unwrap(),
            "--controller",
            "/tmp/none.safetensors",
        ])
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(!String::from_utf8_lossy(&out.stderr).contains("panicked"));
}
