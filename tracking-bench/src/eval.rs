//! `tracking-bench eval`: the evaluation protocol. Checkpoints are scored on named seed
//! splits of a scenario (validation seeds pick a checkpoint, disjoint test seeds report
//! it), many episodes at once with batched inference, with 95% confidence intervals.

use std::path::{Path, PathBuf};

use plotters::prelude::*;
use serde::{Deserialize, Serialize};
use tracking_baselines::LearnedController;

use tracking_env::episode::EpisodeMetrics;
use tracking_env::{EndReason, Scenario};

use crate::error::{Error, Result};

/// Which seeds of a scenario an evaluation uses. Episode `k` of a split runs with seed
/// `scenario.seed + offset + k`; training draws its episode seeds from a hash of the run
/// seed, so neither split meets a training episode except by a 2^-64 chance.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Split {
    /// Seeds that choose checkpoints: offset 10,000.
    Validation,
    /// Seeds that report them: offset 20,000.
    Test,
}

impl Split {
    /// The split's offset from the scenario's seed.
    pub fn offset(self) -> u64 {
        match self {
            Split::Validation => 10_000,
            Split::Test => 20_000,
        }
    }

    /// The seeds of `episodes` episodes of this split on `scenario`.
    pub fn seeds(self, scenario: &Scenario, episodes: usize) -> Vec<u64> {
        (0..episodes as u64)
            .map(|k| scenario.seed + self.offset() + k)
            .collect()
    }

    /// Its name in files.
    pub fn name(self) -> &'static str {
        match self {
            Split::Validation => "validation",
            Split::Test => "test",
        }
    }
}

/// A set of episodes summarised with 95% confidence intervals.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct EvalSummary {
    /// Episodes.
    pub episodes: usize,
    /// Fraction that reached the end of the path.
    pub completion: f64,
    /// Wilson 95% interval of the completion rate.
    pub completion_ci: (f64, f64),
    /// Mean steps tracked.
    pub mean_steps: f64,
    /// Half-width of the normal 95% interval of the mean steps (1.96 standard errors).
    pub steps_ci95: f64,
    /// Mean return.
    pub mean_return: f64,
    /// Episodes by how they ended: out of view, distance, finished, crash, step limit.
    pub ends: [usize; 5],
    /// Episodes that ended lost (the scenario's `lost_patience_steps` ran out; 0 in rows
    /// written before the column existed, which had no such end).
    #[serde(default)]
    pub lost: usize,
    /// Episodes that ended in a collision (`end_on_collision`; 0 in older rows likewise).
    #[serde(default)]
    pub collided: usize,
    /// The field's success rate, tracking rate and collision rate (SR, TR, CR:
    /// [`EpisodeMetrics`]); `None` in rows written before the columns existed.
    #[serde(default)]
    pub sr_tr_cr: Option<(f64, f64, f64)>,
}

impl EvalSummary {
    /// Summarises episodes.
    pub fn of(eps: &[EpisodeMetrics]) -> Self {
        let n = eps.len();
        let nf = n.max(1) as f64;
        let done = eps.iter().filter(|e| e.success).count() as f64;
        let mean = eps.iter().map(|e| e.steps as f64).sum::<f64>() / nf;
        let var = eps
            .iter()
            .map(|e| (e.steps as f64 - mean).powi(2))
            .sum::<f64>()
            / (nf - 1.0).max(1.0);
        let mut ends = [0; 5];
        let (mut lost, mut collided) = (0, 0);
        for e in eps {
            let k = match e.end {
                Some(EndReason::OutOfView) => 0,
                Some(EndReason::Distance) => 1,
                Some(EndReason::TargetFinished) => 2,
                Some(EndReason::Crash) => 3,
                Some(EndReason::StepLimit) | None => 4,
                Some(EndReason::Lost) => {
                    lost += 1;
                    continue;
                }
                Some(EndReason::Collision) => {
                    collided += 1;
                    continue;
                }
            };
            ends[k] += 1;
        }

        Self {
            episodes: n,
            completion: done / nf,
            completion_ci: wilson(done, nf),
            mean_steps: mean,
            steps_ci95: 1.96 * (var / nf).sqrt(),
            mean_return: eps.iter().map(|e| e.episode_return).sum::<f64>() / nf,
            ends,
            lost,
            collided,
            sr_tr_cr: Some((
                eps.iter().filter(|e| e.sr).count() as f64 / nf,
                eps.iter().map(|e| e.tracking_rate).sum::<f64>() / nf,
                eps.iter().filter(|e| e.collision).count() as f64 / nf,
            )),
        }
    }

    /// One line: `episodes=.. completion=.. [lo, hi] mean_steps=.. +- ..`.
    pub fn line(&self) -> String {
        format!(
            "episodes={} completion={:.3} completion_ci95=[{:.3},{:.3}] mean_steps={:.1} steps_ci95={:.1} mean_return={:.2}{}",
            self.episodes,
            self.completion,
            self.completion_ci.0,
            self.completion_ci.1,
            self.mean_steps,
            self.steps_ci95,
            self.mean_return,
            self.sr_tr_cr.map_or(String::new(), |(sr, tr, cr)| format!(
                " sr={sr:.3} tr={tr:.3} cr={cr:.3}"
            ))
        )
    }
}

/// Wilson score interval (95%) of `k` successes in `n` trials.
pub fn wilson(k: f64, n: f64) -> (f64, f64) {
    if n <= 0.0 {
        return (0.0, 1.0);
    }
    let z = 1.96f64;
    let p = k / n;
    let den = 1.0 + z * z / n;
    let centre = (p + z * z / (2.0 * n)) / den;
    let half = z * ((p * (1.0 - p) / n + z * z / (4.0 * n * n)).sqrt()) / den;
    ((centre - half).max(0.0), (centre + half).min(1.0))
}

pub use tracking_baselines::learned::evaluate;

/// One scored checkpoint: a row of `eval-<scenario>-<split>.csv`.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct EvalRow {
    /// The checkpoint file.
    pub checkpoint: String,
    /// Training iteration (0 when the sidecar has none).
    pub iteration: usize,
    /// Environment steps trained.
    pub global_step: u64,
    /// Wall-clock seconds trained.
    pub wall_s: f64,
    /// Scenario name.
    pub scenario: String,
    /// Seed split.
    pub split: Split,
    /// First seed (the rest follow).
    pub first_seed: u64,
    /// The result.
    pub summary: EvalSummary,
}

/// The CSV header of [`EvalRow`]s.
pub const CSV_HEADER: &str = "checkpoint,iteration,global_step,wall_s,scenario,split,first_seed,episodes,completion,completion_lo,completion_hi,mean_steps,steps_ci95,mean_return,out_of_view,distance,finished,crash,step_limit,lost,collision,sr,tr,cr";

impl EvalRow {
    /// The CSV line.
    pub fn csv(&self) -> String {
        let s = &self.summary;
        format!(
            "{},{},{},{:.1},{},{},{},{},{:.4},{:.4},{:.4},{:.2},{:.2},{:.3},{},{},{},{},{},{},{},{}",
            self.checkpoint,
            self.iteration,
            self.global_step,
            self.wall_s,
            self.scenario,
            self.split.name(),
            self.first_seed,
            s.episodes,
            s.completion,
            s.completion_ci.0,
            s.completion_ci.1,
            s.mean_steps,
            s.steps_ci95,
            s.mean_return,
            s.ends[0],
            s.ends[1],
            s.ends[2],
            s.ends[3],
            s.ends[4],
            s.lost,
            s.collided,
            s.sr_tr_cr.map_or(",,".to_string(), |(a, b, c)| format!(
                "{a:.4},{b:.4},{c:.4}"
            ))
        )
    }

    /// Parses a line written by [`EvalRow::csv`] (or by its older form, without the `lost`
    /// and `collision` columns).
    pub fn parse(line: &str) -> Option<Self> {
        let f: Vec<&str> = line.split(',').collect();
        if ![19, 21, 24].contains(&f.len()) {
            return None;
        }
        let split = match f[5] {
            "validation" => Split::Validation,
            "test" => Split::Test,
            _ => return None,
        };
        let u = |i: usize| f[i].parse::<usize>().ok();
        Some(Self {
            checkpoint: f[0].to_string(),
            iteration: u(1)?,
            global_step: f[2].parse().ok()?,
            wall_s: f[3].parse().ok()?,
            scenario: f[4].to_string(),
            split,
            first_seed: f[6].parse().ok()?,
            summary: EvalSummary {
                episodes: u(7)?,
                completion: f[8].parse().ok()?,
                completion_ci: (f[9].parse().ok()?, f[10].parse().ok()?),
                mean_steps: f[11].parse().ok()?,
                steps_ci95: f[12].parse().ok()?,
                mean_return: f[13].parse().ok()?,
                ends: [u(14)?, u(15)?, u(16)?, u(17)?, u(18)?],
                lost: if f.len() > 19 { u(19)? } else { 0 },
                collided: if f.len() > 19 { u(20)? } else { 0 },
                sr_tr_cr: if f.len() == 24 && !f[21].is_empty() {
                    Some((
                        f[21].parse().ok()?,
                        f[22].parse().ok()?,
                        f[23].parse().ok()?,
                    ))
                } else {
                    None
                },
            },
        })
    }
}

/// Training position recorded in a checkpoint's sidecar: (iteration, env steps, wall s).
pub fn training_position(sidecar: &rl_policy::Sidecar) -> (usize, u64, f64) {
    let t = &sidecar.extra["trainer"];
    (
        t["iteration"].as_u64().unwrap_or(0) as usize,
        sidecar.step,
        t["wall_s"].as_f64().unwrap_or(0.0),
    )
}

/// Scores one checkpoint.
pub fn score_checkpoint(
    path: &Path,
    scenario: &Scenario,
    split: Split,
    episodes: usize,
) -> Result<(EvalRow, Vec<EpisodeMetrics>)> {
    let sidecar = rl_policy::checkpoint::read_sidecar(path)?;
    let seeds = split.seeds(scenario, episodes);
    let eps = LearnedController::load(path)?.evaluate(scenario, &seeds)?;
    let (iteration, global_step, wall_s) = training_position(&sidecar);
    Ok((
        EvalRow {
            checkpoint: path.display().to_string(),
            iteration,
            global_step,
            wall_s,
            scenario: scenario.name.clone(),
            split,
            first_seed: seeds.first().copied().unwrap_or(0),
            summary: EvalSummary::of(&eps),
        },
        eps,
    ))
}

/// Reads an evaluation CSV (missing file: no rows; a malformed line is an error).
pub fn read_csv(path: &Path) -> Result<Vec<EvalRow>> {
    let Ok(s) = std::fs::read_to_string(path) else {
        return Ok(Vec::new());
    };
    s.lines()
        .skip(1)
        .filter(|l| !l.trim().is_empty())
        .map(|l| {
            EvalRow::parse(l).ok_or_else(|| Error::Output {
                path: path.display().to_string(),
                message: format!("malformed evaluation row: {l}"),
            })
        })
        .collect()
}

/// Appends a row, writing the header first into a new file.
pub fn append_csv(path: &Path, row: &EvalRow) -> Result<()> {
    use std::io::Write;
    let err = |e: std::io::Error| Error::Output {
        path: path.display().to_string(),
        message: e.to_string(),
    };
    let fresh = !path.exists();
    let mut f = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(path)
        .map_err(err)?;
    if fresh {
        writeln!(f, "{CSV_HEADER}").map_err(err)?;
    }
    writeln!(f, "{}", row.csv()).map_err(err)
}

/// The checkpoints of a run folder, oldest first.
pub fn run_checkpoints(run: &Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(run.join("checkpoints"))
        .map(|d| {
            d.filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| p.extension().is_some_and(|x| x == "safetensors"))
                .collect()
        })
        .unwrap_or_default();
    v.sort();
    v
}

/// An x coordinate of an evaluation row.
type XAxis = fn(&EvalRow) -> f64;
/// A value of an evaluation row with its interval (value, low, high).
type YBand = fn(&EvalRow) -> (f64, f64, f64);

/// Draws the evaluation curve: mean steps tracked (with its 95% band) and completion rate
/// against wall-clock hours and against environment steps.
pub fn plot_eval_curve(rows: &[EvalRow], path: &Path) -> Result<()> {
    let text = crate::rollout::register_font();
    let out_err = |e: &dyn std::fmt::Display| Error::Output {
        path: path.display().to_string(),
        message: e.to_string(),
    };
    let mut rows: Vec<&EvalRow> = rows.iter().collect();
    rows.sort_by_key(|r| r.iteration);
    let root = BitMapBackend::new(path, (1000, 700)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| out_err(&e))?;
    let panels = root.split_evenly((2, 2));
    let xs: [(&str, XAxis); 2] = [
        ("wall-clock (h)", |r| r.wall_s / 3600.0),
        ("env steps", |r| r.global_step as f64),
    ];
    let ys: [(&str, YBand); 2] = [
        ("mean steps tracked (95% CI)", |r| {
            let s = &r.summary;
            (
                s.mean_steps,
                s.mean_steps - s.steps_ci95,
                s.mean_steps + s.steps_ci95,
            )
        }),
        ("completion rate (95% CI)", |r| {
            let s = &r.summary;
            (s.completion, s.completion_ci.0, s.completion_ci.1)
        }),
    ];
    for (k, area) in panels.iter().enumerate() {
        let (ytitle, yf) = ys[k / 2];
        let (xlabel, xf) = xs[k % 2];
        let pts: Vec<(f64, (f64, f64, f64))> = rows.iter().map(|r| (xf(r), yf(r))).collect();
        let xmax = pts.iter().map(|p| p.0).fold(1e-9, f64::max);
        let ymax = pts.iter().map(|p| p.1.2).fold(1.0, f64::max);
        let mut builder = ChartBuilder::on(area);
        builder.margin(10);
        if text {
            builder
                .caption(ytitle, ("sans-serif", 18))
                .x_label_area_size(35)
                .y_label_area_size(50);
        }
        let mut chart = builder
            .build_cartesian_2d(0.0..xmax * 1.05, 0.0..ymax * 1.05)
            .map_err(|e| out_err(&e))?;
        if text {
            chart
                .configure_mesh()
                .x_desc(xlabel)
                .label_style(("sans-serif", 12))
                .draw()
                .map_err(|e| out_err(&e))?;
        }
        if pts.len() > 1 {
            let band: Vec<(f64, f64)> = pts
                .iter()
                .map(|p| (p.0, p.1.2))
                .chain(pts.iter().rev().map(|p| (p.0, p.1.1)))
                .collect();
            chart
                .draw_series(std::iter::once(Polygon::new(band, BLUE.mix(0.15).filled())))
                .map_err(|e| out_err(&e))?;
        }
        chart
            .draw_series(LineSeries::new(pts.iter().map(|p| (p.0, p.1.0)), &BLUE))
            .map_err(|e| out_err(&e))?;
        chart
            .draw_series(
                pts.iter()
                    .map(|p| Circle::new((p.0, p.1.0), 3, BLUE.filled())),
            )
            .map_err(|e| out_err(&e))?;
    }
    root.present().map_err(|e| out_err(&e))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wilson_interval_by_hand() {
        // 8 of 10: centre (0.8 + 0.192) / 1.384 = 0.7168, half 0.1998 (textbook values).
        let (lo, hi) = wilson(8.0, 10.0);
        assert!(
            (lo - 0.4902).abs() < 1e-3 && (hi - 0.9433).abs() < 1e-3,
            "{lo} {hi}"
        );
        let (lo, hi) = wilson(0.0, 50.0);
        assert!(lo == 0.0 && (hi - 0.0714).abs() < 1e-3, "{hi}");
    }

    #[test]
    fn splits_are_disjoint_and_csv_round_trips() {
        let sc = Scenario::default();
        let v = Split::Validation.seeds(&sc, 100);
        let t = Split::Test.seeds(&sc, 100);
        assert!(v.iter().all(|s| !t.contains(s)));
        let row = EvalRow {
            checkpoint: "a/b.safetensors".into(),
            iteration: 5,
            global_step: 20480,
            wall_s: 123.4,
            scenario: "train".into(),
            split: Split::Test,
            first_seed: 20000,
            summary: EvalSummary {
                episodes: 50,
                completion: 0.5,
                completion_ci: (0.3664, 0.6336),
                mean_steps: 700.25,
                steps_ci95: 30.5,
                mean_return: 400.125,
                ends: [10, 15, 25, 0, 0],
                lost: 0,
                collided: 0,
                sr_tr_cr: Some((0.5, 0.75, 0.0)),
            },
        };
        assert_eq!(EvalRow::parse(&row.csv()), Some(row.clone()));
        // A row of the older 19-column form parses, without SR, TR and CR.
        let line = row.csv();
        let old: Vec<&str> = line.split(',').take(19).collect();
        let parsed = EvalRow::parse(&old.join(",")).unwrap();
        assert_eq!(parsed.summary.sr_tr_cr, None);
        assert_eq!(parsed.summary.completion, row.summary.completion);
        assert!(EvalRow::parse("x,1,2").is_none());
    }
}
