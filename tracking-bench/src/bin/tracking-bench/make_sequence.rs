//! `tracking-bench make-sequence`: a tracking sequence with ground truth (PNG frames and
//! `gt.json`).

use std::path::PathBuf;

use clap::ValueEnum;
use tracking_baselines::sequence::{SyntheticConfig, person, synthetic, write_folder};
use tracking_env::Scenario;

#[derive(Clone, Copy, ValueEnum)]
pub enum SequenceKind {
    /// A textured patch over a textured background.
    Synthetic,
    /// The walking person seen by the oracle-flown camera.
    Person,
}

/// The arguments of `tracking-bench make-sequence`.
#[derive(clap::Args)]
pub struct Args {
    /// What to generate.
    #[arg(long, value_enum)]
    pub kind: SequenceKind,
    /// Seed.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Most frames.
    #[arg(long, default_value_t = 120)]
    pub frames: usize,
    /// Scenario of person sequences (one palette per episode is forced: a passive
    /// tracker cannot follow colours that change at every step).
    #[arg(long, default_value = "train")]
    pub scenario: PathBuf,
    /// Output folder.
    #[arg(long)]
    pub out: PathBuf,
}

/// Runs the command.
pub fn run(args: Args) -> anyhow::Result<()> {
    let Args {
        kind,
        seed,
        frames,
        scenario,
        out,
    } = args;

    let seq = match kind {
        SequenceKind::Synthetic => synthetic(
            &SyntheticConfig {
                frames,
                ..SyntheticConfig::default()
            },
            seed,
        ),
        SequenceKind::Person => {
            let mut sc = Scenario::load(&scenario, None)?;
            sc.walker.appearance = target_walker::Appearance::RandomPerEpisode;
            person(&sc, seed, frames)?
        }
    };
    write_folder(&seq, &out)?;
    let b = seq.truth[0];
    println!(
        "{} frames in {}; initial box {},{},{},{}",
        seq.frames.len(),
        out.display(),
        b.x,
        b.y,
        b.w,
        b.h
    );
    Ok(())
}
