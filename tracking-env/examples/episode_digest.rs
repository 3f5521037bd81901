//! One episode flown by the oracle, printed as one line per step with a 64-bit FNV-1a
//! digest of the observation's RGB bytes and of its target masks: a fingerprint to check
//! that another front end (the Python bindings' `make(...)`) gives the same episodes.
//!
//! `cargo run --release -p tracking-env --example episode_digest -- train 7 100`
//! (scenario, seed, steps). Each line: `step reward terminated truncated rgb_digest
//! mask_digest`; the reset is step 0.

use tracking_env::{Oracle, Scenario, TrackingEnv};

/// FNV-1a, 64 bits.
fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| {
        (h ^ b as u64).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let scenario = args.first().map_or("train", String::as_str);
    let seed: u64 = args.get(1).map_or(Ok(7), |s| s.parse())?;
    let steps: u32 = args.get(2).map_or(Ok(100), |s| s.parse())?;
    let sc = Scenario::load(scenario, None)?;
    let mut env = TrackingEnv::new(sc.clone())?;
    let mut oracle = Oracle::for_scenario(&sc);
    let (h, w) = (sc.camera.height as usize, sc.camera.width as usize);
    let mut rgb = vec![0u8; 3 * h * w * 3];
    let mut mask = vec![0u8; 3 * h * w];
    let (obs, _) = env.reset(seed)?;
    obs.write_rgb(&mut rgb);
    obs.write_masks(&mut mask);
    println!("0 0 false false {:016x} {:016x}", fnv1a(&rgb), fnv1a(&mask));
    for _ in 0..steps {
        let action = oracle.act(env.info());
        let s = env.step(&action)?;
        s.obs.write_rgb(&mut rgb);
        s.obs.write_masks(&mut mask);
        println!(
            "{} {:.9} {} {} {:016x} {:016x}",
            s.info.step,
            s.reward,
            s.terminated,
            s.truncated,
            fnv1a(&rgb),
            fnv1a(&mask)
        );
        if s.terminated || s.truncated {
            break;
        }
    }
    Ok(())
}
