//! Every loader a user feeds, under arbitrary and mutated input: scenario and training
//! TOML, safetensors checkpoints with their JSON sidecars, and PNG frame folders with their
//! `gt.json`. Each case must return a value or a typed error; a panic fails the test.
//!
//! `FUZZ_CASES` sets the cases per loader (default 2,000, what CI runs):
//! `FUZZ_CASES=100000 cargo test --release -p tracking-bench --test fuzz`.

use std::path::PathBuf;
use std::sync::OnceLock;

use proptest::prelude::*;
use tracking_bench::train::{DistillRunConfig, TrainConfig};
use tracking_env::Scenario;

fn cases() -> u32 {
    std::env::var("FUZZ_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(2000)
}

/// One edit: (kind, position, byte).
type Edit = (u8, usize, u8);

/// Bytes that matter to the formats: digits, signs, separators, quotes, brackets.
const SYNTAX: &[u8] = b"0123456789-+.eE\"'[]{}=,:\n #\\nul";

fn edits(max: usize) -> impl Strategy<Value = Vec<Edit>> {
    let byte = prop_oneof![any::<u8>(), prop::sample::select(SYNTAX)];
    prop::collection::vec((any::<u8>(), any::<usize>(), byte), 1..max)
}

/// Applies the edits: overwrite, insert, delete, truncate.
fn mutate(base: &[u8], edits: &[Edit]) -> Vec<u8> {
    let mut v = base.to_vec();
    for &(kind, pos, b) in edits {
        let i = pos % (v.len() + 1);
        match kind % 8 {
            0..=2 if i < v.len() => v[i] = b,
            3 | 4 => v.insert(i, b),
            5 | 6 if i < v.len() => {
                v.remove(i);
            }
            7 => v.truncate(i),
            _ => {}
        }
    }
    v
}

fn scratch(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!(
        "tb-fuzz-{tag}-{}-{:?}",
        std::process::id(),
        std::thread::current().id()
    ));
    std::fs::create_dir_all(&d).unwrap();
    d
}

const TRAIN: &str = include_str!("../../tracking-env/scenarios/train.toml");
const EVAL: &str = include_str!("../../tracking-env/scenarios/eval-25m.toml");
const MASTERY: &str = include_str!("../configs/mastery.toml");
const DISTILL: &str = include_str!("../configs/distill.toml");

proptest! {
    #![proptest_config(ProptestConfig { cases: cases(), failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn scenario_toml_never_panics(e in edits(12), which in any::<bool>(), junk in ".{0,64}") {
        let base = if which { TRAIN } else { EVAL };
        let text = String::from_utf8_lossy(&mutate(base.as_bytes(), &e)).into_owned();
        let _ = Scenario::from_toml_str(&text, "fuzz");
        let _ = Scenario::from_toml_str(&junk, "fuzz");
    }

    #[test]
    fn training_configs_never_panic(e in edits(12), which in any::<bool>()) {
        let dir = scratch("config");
        let p = dir.join("run.toml");
        let base = if which { MASTERY } else { DISTILL };
        std::fs::write(&p, mutate(base.as_bytes(), &e)).unwrap();
        // A config that parses must also load its scenario without panicking.
        if let Ok(c) = TrainConfig::from_path(&p) {
            let _ = c.load_scenario();
        }
        let _ = DistillRunConfig::from_path(&p);
    }

    #[test]
    fn checkpoints_and_sidecars_never_panic(
        tensors in edits(6),
        header in edits(6),
        sidecar in edits(10),
        which in 0u8..3,
    ) {
        let (bytes, json) = small_checkpoint();
        let dir = scratch("ckpt");
        let p = dir.join("net.safetensors");
        // Mutate the tensor file (its JSON header is its first few hundred bytes), the
        // sidecar, or both.
        let hdr: Vec<Edit> = header.iter().map(|&(k, pos, b)| (k, pos % 400, b)).collect();
        let t = if which != 1 { mutate(&mutate(bytes, &hdr), &tensors) } else { bytes.to_vec() };
        let s = if which != 0 { mutate(json, &sidecar) } else { json.to_vec() };
        std::fs::write(&p, t).unwrap();
        std::fs::write(p.with_extension("json"), s).unwrap();
        let _ = rl_policy::FastNet::load(&p);
        let _ = rl_policy::checkpoint::read_sidecar(&p);
    }

    #[test]
    fn frame_folders_and_ground_truth_never_panic(
        gt in edits(10),
        png in edits(6),
        which in 0u8..3,
    ) {
        let (frames, truth) = small_folder();
        let dir = scratch("frames");
        for (k, f) in frames.iter().enumerate() {
            let bytes = if which != 1 && k == 1 { mutate(f, &png) } else { f.clone() };
            std::fs::write(dir.join(format!("frame_{k:04}.png")), bytes).unwrap();
        }
        let g = if which != 0 { mutate(truth, &gt) } else { truth.to_vec() };
        std::fs::write(dir.join("gt.json"), g).unwrap();
        let _ = tracking_baselines::sequence::read_folder(&dir);
    }
}

/// A small network's checkpoint (tensors, sidecar), written once.
fn small_checkpoint() -> (&'static [u8], &'static [u8]) {
    static CELL: OnceLock<(Vec<u8>, Vec<u8>)> = OnceLock::new();
    let (t, s) = CELL.get_or_init(|| {
        let cfg = rl_policy::TrackerNetConfig {
            image_size: 32,
            encoder_channels: 4,
            attention_hidden: 2,
            temporal_channels: 4,
            w_channels: 2,
            feature_dim: 8,
            actor_hidden: [8, 8],
            critic_hidden: 8,
            ..rl_policy::TrackerNetConfig::default()
        };
        let net = rl_policy::TrackerNet::new(cfg, 1, &rl_policy::Device::Cpu).unwrap();
        let dir = scratch("base");
        let p = dir.join("base.safetensors");
        net.save(&p, 0, 1).unwrap();
        let t = std::fs::read(&p).unwrap();
        let s = std::fs::read(p.with_extension("json")).unwrap();
        // The base case loads.
        rl_policy::FastNet::load(&p).unwrap();
        (t, s)
    });
    (t, s)
}

/// Three 24x24 PNG frames and a `gt.json`, written once by `write_folder`.
fn small_folder() -> (&'static [Vec<u8>], &'static [u8]) {
    static CELL: OnceLock<(Vec<Vec<u8>>, Vec<u8>)> = OnceLock::new();
    let (f, g) = CELL.get_or_init(|| {
        use tracking_baselines::sequence::{SyntheticConfig, read_folder, synthetic, write_folder};
        let seq = synthetic(
            &SyntheticConfig {
                size: 24,
                frames: 3,
                patch: (6.0, 8.0),
                ..SyntheticConfig::default()
            },
            0,
        );
        let dir = scratch("base-frames");
        write_folder(&seq, &dir).unwrap();
        read_folder(&dir).unwrap();
        let frames = (0..3)
            .map(|k| std::fs::read(dir.join(format!("frame_{k:04}.png"))).unwrap())
            .collect();
        (frames, std::fs::read(dir.join("gt.json")).unwrap())
    });
    (f, g)
}

#[test]
fn the_bases_are_valid_inputs() {
    assert!(Scenario::from_toml_str(TRAIN, "train").is_ok());
    small_checkpoint();
    small_folder();
}
