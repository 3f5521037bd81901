//! [`IterationMetrics`]: what each iteration logs, under CleanRL's metric names, and the
//! JSONL and CSV writers.

use std::io::Write;
use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

/// One iteration's figures. Field names in JSON are CleanRL's TensorBoard tags.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct IterationMetrics {
    /// Iteration number (1-based, after the update).
    pub iteration: usize,
    /// Environment steps so far (all actors).
    pub global_step: u64,
    /// Mean return of the episodes that ended in this iteration.
    #[serde(rename = "charts/episodic_return")]
    pub episodic_return: Option<f64>,
    /// Mean length of those episodes.
    #[serde(rename = "charts/episodic_length")]
    pub episodic_length: Option<f64>,
    /// How many episodes ended.
    #[serde(rename = "charts/episodes")]
    pub episodes: usize,
    /// Adam step size.
    #[serde(rename = "charts/learning_rate")]
    pub learning_rate: f64,
    /// Clipped surrogate loss (mean over minibatches).
    #[serde(rename = "losses/policy_loss")]
    pub policy_loss: f64,
    /// Value loss.
    #[serde(rename = "losses/value_loss")]
    pub value_loss: f64,
    /// Entropy of the policy.
    #[serde(rename = "losses/entropy")]
    pub entropy: f64,
    /// Segmentation loss L_Seg (Eq. 14).
    #[serde(rename = "losses/seg_loss")]
    pub seg_loss: f64,
    /// Motion-in-depth loss L_Dep (Eq. 19).
    #[serde(rename = "losses/dep_loss")]
    pub dep_loss: f64,
    /// CleanRL's old KL estimator `mean(-log r)` (last minibatch).
    #[serde(rename = "losses/old_approx_kl")]
    pub old_approx_kl: f64,
    /// CleanRL's KL estimator `mean((r - 1) - log r)` (last minibatch).
    #[serde(rename = "losses/approx_kl")]
    pub approx_kl: f64,
    /// Fraction of clipped ratios (mean over minibatches).
    #[serde(rename = "losses/clipfrac")]
    pub clipfrac: f64,
    /// Explained variance of the values on the rollout.
    #[serde(rename = "losses/explained_variance")]
    pub explained_variance: f64,
    /// Gradient norm before clipping (mean over minibatches).
    #[serde(rename = "losses/grad_norm")]
    pub grad_norm: f64,
    /// Environment steps per second over the iteration (rollout + update).
    #[serde(rename = "charts/SPS")]
    pub sps: f64,
    /// Seconds spent collecting (environment + inference).
    #[serde(rename = "time/rollout_s")]
    pub rollout_s: f64,
    /// Of which stepping the environments.
    #[serde(rename = "time/env_s")]
    pub env_s: f64,
    /// Seconds spent in the update.
    #[serde(rename = "time/update_s")]
    pub update_s: f64,
    /// Wall-clock seconds since the run started (including earlier runs it resumed).
    #[serde(rename = "time/wall_s")]
    pub wall_s: f64,
    /// Mean standard deviation of the Gaussian head, `mean(exp(log_std))`, after the update.
    #[serde(rename = "policy/sigma", default)]
    pub sigma: f64,
    /// Mean of `W^2` over the channels the motion-in-depth loss reads (mean over minibatches).
    #[serde(rename = "diag/w_sq", default)]
    pub w_sq: f64,
    /// Mean of the squared motion-in-depth label `(log m)^2` (mean over minibatches).
    #[serde(rename = "diag/label_sq", default)]
    pub label_sq: f64,
    /// Minibatches the update ran (fewer than planned when `target_kl` stopped it).
    #[serde(rename = "diag/minibatches", default)]
    pub minibatches: usize,
    /// Gradient norm of each weighted loss term alone on the first minibatch (policy,
    /// value, segmentation, motion in depth), when `grad_diagnostics_every` asks for it.
    #[serde(rename = "diag/term_grad_norms", default)]
    pub term_grad_norms: Option<[f64; 4]>,
    /// Distillation only: the probability of executing the teacher's action.
    #[serde(
        rename = "distill/beta",
        default,
        skip_serializing_if = "Option::is_none"
    )]
    pub beta: Option<f64>,
}

const COLUMNS: [&str; 30] = [
    "iteration",
    "global_step",
    "charts/episodic_return",
    "charts/episodic_length",
    "charts/episodes",
    "charts/learning_rate",
    "losses/policy_loss",
    "losses/value_loss",
    "losses/entropy",
    "losses/seg_loss",
    "losses/dep_loss",
    "losses/old_approx_kl",
    "losses/approx_kl",
    "losses/clipfrac",
    "losses/explained_variance",
    "losses/grad_norm",
    "charts/SPS",
    "time/rollout_s",
    "time/env_s",
    "time/update_s",
    "time/wall_s",
    "policy/sigma",
    "diag/w_sq",
    "diag/label_sq",
    "diag/minibatches",
    "diag/grad_norm_policy",
    "diag/grad_norm_value",
    "diag/grad_norm_seg",
    "diag/grad_norm_dep",
    "diag/grad_share_value",
];

impl IterationMetrics {
    /// One CSV row in [`COLUMNS`] order (empty cells for missing episode statistics).
    fn csv_row(&self) -> String {
        let o = |v: Option<f64>| v.map(|x| x.to_string()).unwrap_or_default();
        let g = |i: usize| o(self.term_grad_norms.map(|n| n[i]));
        let share = self.term_grad_norms.map(|n| {
            let sq: f64 = n.iter().map(|x| x * x).sum();
            if sq > 0.0 { n[1] * n[1] / sq } else { 0.0 }
        });
        [
            self.iteration.to_string(),
            self.global_step.to_string(),
            o(self.episodic_return),
            o(self.episodic_length),
            self.episodes.to_string(),
            self.learning_rate.to_string(),
            self.policy_loss.to_string(),
            self.value_loss.to_string(),
            self.entropy.to_string(),
            self.seg_loss.to_string(),
            self.dep_loss.to_string(),
            self.old_approx_kl.to_string(),
            self.approx_kl.to_string(),
            self.clipfrac.to_string(),
            self.explained_variance.to_string(),
            self.grad_norm.to_string(),
            self.sps.to_string(),
            self.rollout_s.to_string(),
            self.env_s.to_string(),
            self.update_s.to_string(),
            self.wall_s.to_string(),
            self.sigma.to_string(),
            self.w_sq.to_string(),
            self.label_sq.to_string(),
            self.minibatches.to_string(),
            g(0),
            g(1),
            g(2),
            g(3),
            o(share),
        ]
        .join(",")
    }
}

/// Appends metrics to `metrics.jsonl` and `metrics.csv` in a folder.
#[derive(Debug)]
pub struct MetricsLog {
    jsonl: std::fs::File,
    csv: std::fs::File,
    dir: std::path::PathBuf,
}

impl MetricsLog {
    /// Opens the log of a run that has done `iteration` iterations (0 for a new one): the
    /// records of later iterations (written before a crash, and about to be redone) are
    /// dropped, as is a last line cut short by a kill; both files are rewritten atomically
    /// from the records kept, then appended to. Any other malformed line is an error.
    pub fn open_at(dir: &Path, iteration: usize) -> Result<Self> {
        let path = dir.join("metrics.jsonl");
        if path.exists() {
            let text = std::fs::read_to_string(&path).map_err(|source| Error::Io {
                path: path.display().to_string(),
                source,
            })?;
            let lines: Vec<&str> = text.lines().filter(|l| !l.trim().is_empty()).collect();
            let complete = text.ends_with('\n');
            let mut kept: Vec<IterationMetrics> = Vec::with_capacity(lines.len());
            for (k, l) in lines.iter().enumerate() {
                match serde_json::from_str::<IterationMetrics>(l) {
                    Ok(m) if m.iteration <= iteration => kept.push(m),
                    Ok(_) => {}
                    // Only the last line can be torn by a kill (it lacks its newline).
                    Err(_) if k + 1 == lines.len() && !complete => {}
                    Err(e) => {
                        return Err(Error::Checkpoint(format!(
                            "{} line {}: {e}",
                            path.display(),
                            k + 1
                        )));
                    }
                }
            }
            if kept.len() < lines.len() || (!text.is_empty() && !complete) {
                Self::rewrite(dir, &kept)?;
            }
        }
        Self::open(dir)
    }

    /// Replaces both files, atomically, by `records`.
    fn rewrite(dir: &Path, records: &[IterationMetrics]) -> Result<()> {
        let mut jsonl = String::new();
        let mut csv = format!("{}\n", COLUMNS.join(","));
        for m in records {
            jsonl.push_str(&serde_json::to_string(m).expect("metrics serialise"));
            jsonl.push('\n');
            csv.push_str(&m.csv_row());
            csv.push('\n');
        }
        rl_policy::checkpoint::write_atomic(&dir.join("metrics.jsonl"), jsonl.as_bytes())?;
        rl_policy::checkpoint::write_atomic(&dir.join("metrics.csv"), csv.as_bytes())?;
        Ok(())
    }

    /// Opens (creating, or appending to) the two files in `dir`.
    pub fn open(dir: &Path) -> Result<Self> {
        let io = |p: &Path| {
            let p = p.display().to_string();
            move |source| Error::Io { path: p, source }
        };
        std::fs::create_dir_all(dir).map_err(io(dir))?;
        let open = |name: &str| {
            let p = dir.join(name);
            std::fs::OpenOptions::new()
                .create(true)
                .append(true)
                .open(&p)
                .map_err(io(&p))
        };
        let jsonl = open("metrics.jsonl")?;
        let mut csv = open("metrics.csv")?;
        if csv.metadata().map(|m| m.len() == 0).unwrap_or(true) {
            writeln!(csv, "{}", COLUMNS.join(",")).map_err(io(&dir.join("metrics.csv")))?;
        }
        Ok(Self {
            jsonl,
            csv,
            dir: dir.to_path_buf(),
        })
    }

    /// Appends one iteration.
    pub fn write(&mut self, m: &IterationMetrics) -> Result<()> {
        let io = |source| Error::Io {
            path: self.dir.display().to_string(),
            source,
        };
        let line = serde_json::to_string(m).expect("metrics serialise");
        writeln!(self.jsonl, "{line}").map_err(io)?;
        writeln!(self.csv, "{}", m.csv_row()).map_err(io)?;
        self.jsonl.flush().map_err(io)?;
        self.csv.flush().map_err(io)
    }
}

/// Reads a `metrics.jsonl` back.
pub fn read_jsonl(path: &Path) -> Result<Vec<IterationMetrics>> {
    let s = std::fs::read_to_string(path).map_err(|source| Error::Io {
        path: path.display().to_string(),
        source,
    })?;
    s.lines()
        .filter(|l| !l.trim().is_empty())
        .map(|l| {
            serde_json::from_str(l)
                .map_err(|e| Error::Checkpoint(format!("{}: {e}", path.display())))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn record(iteration: usize) -> String {
        serde_json::to_string(&IterationMetrics {
            iteration,
            ..IterationMetrics::default()
        })
        .unwrap()
    }

    #[test]
    fn reopening_at_a_checkpoint_drops_later_records_and_a_torn_last_line() {
        let dir = std::env::temp_dir().join(format!("ppo-metrics-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("metrics.jsonl");
        // Iterations 1-4 logged, then a kill cut the fifth line short.
        let text = format!(
            "{}\n{}\n{}\n{}\n{{\"iteration\": 5, \"glo",
            record(1),
            record(2),
            record(3),
            record(4)
        );
        std::fs::write(&p, text).unwrap();
        let mut log = MetricsLog::open_at(&dir, 2).unwrap();
        log.write(&IterationMetrics {
            iteration: 3,
            ..IterationMetrics::default()
        })
        .unwrap();
        drop(log);
        let its: Vec<usize> = read_jsonl(&p)
            .unwrap()
            .iter()
            .map(|m| m.iteration)
            .collect();
        assert_eq!(its, [1, 2, 3]);
        let csv = std::fs::read_to_string(dir.join("metrics.csv")).unwrap();
        assert_eq!(csv.lines().count(), 4, "header and three rows");
        // A malformed line that is not the torn last one is an error, not dropped.
        std::fs::write(&p, format!("{}\nnot json\n{}\n", record(1), record(2))).unwrap();
        assert!(MetricsLog::open_at(&dir, 2).is_err());
        std::fs::remove_dir_all(&dir).ok();
    }
}
