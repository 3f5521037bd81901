//! [`train`]: the run loop around a [`Trainer`]: progress bar, metrics log, periodic
//! atomic checkpoints, and the NaN guard's clean stop.

use std::path::{Path, PathBuf};

use crate::error::Result;
use crate::metrics::{IterationMetrics, MetricsLog};
use crate::trainer::Trainer;
use crate::vec_env::VecEnv;

/// Where a run writes and how it reports.
#[derive(Debug, Clone)]
pub struct RunOptions {
    /// Output folder: `metrics.jsonl`, `metrics.csv`, `checkpoints/`.
    pub out_dir: PathBuf,
    /// Iterations between checkpoints.
    pub checkpoint_every: usize,
    /// Stop after this many iterations in total (counting those of a resumed run).
    pub total_iterations: usize,
    /// Draw a progress bar on stderr.
    pub progress: bool,
}

/// The checkpoint file of iteration `it` in `out_dir`.
pub fn checkpoint_path(out_dir: &Path, it: usize) -> PathBuf {
    out_dir
        .join("checkpoints")
        .join(format!("iter-{it:06}.safetensors"))
}

/// The newest checkpoint in `out_dir/checkpoints`, if any.
pub fn latest_checkpoint(out_dir: &Path) -> Option<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(out_dir.join("checkpoints"))
        .ok()?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "safetensors"))
        .collect();
    v.sort();
    v.pop()
}

/// Runs `trainer` until `total_iterations`, logging every iteration and checkpointing
/// every `checkpoint_every` (and at the end). `on_iteration` sees each iteration's
/// metrics (to refresh a plot, say). On an error (a NaN loss included) nothing more is
/// written: the last checkpoint on disk is the last good one.
pub fn train(
    trainer: &mut dyn Trainer,
    env: &mut dyn VecEnv,
    opts: &RunOptions,
    on_iteration: &mut dyn FnMut(&IterationMetrics),
) -> Result<Vec<IterationMetrics>> {
    let mut log = MetricsLog::open_at(&opts.out_dir, trainer.iteration())?;
    let todo = opts.total_iterations.saturating_sub(trainer.iteration());
    let bar = Bar::new(opts.progress, opts.total_iterations, trainer.iteration());
    let mut all = Vec::with_capacity(todo);
    for _ in 0..todo {
        let m = trainer.iterate(env)?;
        log.write(&m)?;
        bar.show(m.iteration, || {
            format!(
                "return {} len {} SPS {:.0}",
                m.episodic_return
                    .map(|r| format!("{r:.2}"))
                    .unwrap_or("-".into()),
                m.episodic_length
                    .map(|r| format!("{r:.0}"))
                    .unwrap_or("-".into()),
                m.sps
            )
        });
        let it = m.iteration;
        on_iteration(&m);
        all.push(m);
        if it.is_multiple_of(opts.checkpoint_every.max(1)) || it == opts.total_iterations {
            trainer.save(&checkpoint_path(&opts.out_dir, it))?;
        }
    }
    bar.finish();
    Ok(all)
}

/// The run loop's progress bar on stderr (indicatif, with the `progress` feature); without
/// the feature, or with `RunOptions::progress` off, it draws nothing.
struct Bar {
    #[cfg(feature = "progress")]
    bar: indicatif::ProgressBar,
}

impl Bar {
    #[cfg_attr(not(feature = "progress"), allow(unused_variables))]
    fn new(show: bool, total: usize, position: usize) -> Self {
        #[cfg(feature = "progress")]
        {
            let bar = if show {
                let b = indicatif::ProgressBar::new(total as u64);
                b.set_style(
                    indicatif::ProgressStyle::with_template(
                        "{elapsed_precise} [{bar:30}] {pos}/{len} it {msg}",
                    )
                    .expect("template")
                    .progress_chars("=> "),
                );
                b.set_position(position as u64);
                b
            } else {
                indicatif::ProgressBar::hidden()
            };
            Self { bar }
        }
        #[cfg(not(feature = "progress"))]
        Self {}
    }

    #[cfg_attr(not(feature = "progress"), allow(unused_variables))]
    fn show(&self, position: usize, message: impl FnOnce() -> String) {
        #[cfg(feature = "progress")]
        if !self.bar.is_hidden() {
            self.bar.set_position(position as u64);
            self.bar.set_message(message());
        }
    }

    fn finish(&self) {
        #[cfg(feature = "progress")]
        self.bar.finish_and_clear();
    }
}
