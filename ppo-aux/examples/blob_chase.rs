//! PPO with the auxiliary segmentation loss on the crate's blob task (a red square drifts
//! sideways over a textured background; the agent pushes it back to the centre): the mean
//! return before and after ten iterations, and the segmentation loss falling as the
//! encoder learns where the square is.
//!
//! `cargo run --release -p ppo-aux --example blob_chase -- [ITERATIONS] [SEED]`

use candle_core::Device;
use ppo_aux::blob::{BlobEnv, BlobPolicy, evaluate_blob};
use ppo_aux::{PpoConfig, PpoTrainer, RunOptions, train};

fn main() -> Result<(), ppo_aux::Error> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let iterations = args.first().and_then(|a| a.parse().ok()).unwrap_or(10);
    let seed = args.get(1).and_then(|a| a.parse().ok()).unwrap_or(3);
    let cfg = PpoConfig {
        num_steps: 64,
        learning_rate: 3e-3,
        update_epochs: 4,
        minibatch_size: 64,
        total_iterations: iterations,
        max_grad_norm: Some(0.5),
        seed,
        // The blob policy has no W map: the motion-in-depth loss stays off.
        aux_dep: false,
        ..PpoConfig::default()
    };
    let policy = BlobPolicy::new(seed, &Device::Cpu)?;
    let before = evaluate_blob(&policy, 16, 1000)?;
    let mut trainer = PpoTrainer::new(policy, cfg)?;
    let out = std::env::temp_dir().join(format!("ppo-aux-blob-chase-{}", std::process::id()));
    let opts = RunOptions {
        out_dir: out.clone(),
        checkpoint_every: iterations,
        total_iterations: iterations,
        progress: false,
    };
    let log = train(&mut trainer, &mut BlobEnv::new(4), &opts, &mut |m| {
        println!(
            "iteration {:2}: seg loss {:.3}, return {}",
            m.iteration,
            m.seg_loss,
            m.episodic_return.map_or("-".into(), |r| format!("{r:.1}"))
        )
    })?;
    let after = evaluate_blob(trainer.policy(), 16, 1000)?;
    println!(
        "mean return {before:.2} -> {after:.2} over {} iterations (metrics in {})",
        log.len(),
        out.display()
    );
    Ok(())
}
