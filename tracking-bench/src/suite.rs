//! `tracking-bench suite`: every controller on the realistic splits and the paper's
//! `eval-25m`, scored as the embodied-tracking benchmarks score (EVT-Bench's SR, TR, CR).

use std::path::Path;

use serde::Serialize;

use tracking_env::episode::EpisodeMetrics;

use crate::bars::{Bar, Layout, grouped_bars};
use crate::error::Result;
use crate::eval::wilson;

/// The suite's splits, in the order of its report (the first is the single-target split):
/// shipped scenario names. Each split's test seeds are its scenario's `seed` onwards.
pub const SPLITS: [&str; 6] = [
    "suite-single",
    "suite-hairpin",
    "suite-distractors",
    "suite-lookalike",
    "suite-occlusion-light",
    "eval-25m",
];

/// One controller on one split.
#[derive(Debug, Clone, Serialize)]
pub struct SuiteRow {
    /// The split (scenario name).
    pub split: String,
    /// The controller, as `rollout --controller` names it.
    pub controller: String,
    /// Episodes.
    pub episodes: usize,
    /// SR: share of episodes that ran to their end with the target tracked at the last
    /// step and no collision.
    pub sr: f64,
    /// Wilson 95% interval of SR.
    pub sr_ci: (f64, f64),
    /// TR: mean share of the episode's horizon on which the target was tracked.
    pub tr: f64,
    /// Half-width of TR's normal 95% interval.
    pub tr_ci95: f64,
    /// CR: share of episodes with a collision.
    pub cr: f64,
    /// Wilson 95% interval of CR.
    pub cr_ci: (f64, f64),
    /// Mean steps flown.
    pub mean_steps: f64,
    /// Mean distance, m.
    pub mean_rho: f64,
    /// Mean |phi|, rad (the yaw error).
    pub mean_abs_phi: f64,
    /// Share of steps on which a distractor was nearer the image centre than the target.
    pub distractor_share: f64,
    /// Mean share of the target hidden by occluders.
    pub mean_occlusion: f64,
}

impl SuiteRow {
    /// Summarises one controller's episodes on one split.
    pub fn of(split: &str, controller: &str, eps: &[EpisodeMetrics]) -> Self {
        let n = eps.len().max(1) as f64;
        let mean = |f: &dyn Fn(&EpisodeMetrics) -> f64| eps.iter().map(f).sum::<f64>() / n;
        let sr = eps.iter().filter(|e| e.sr).count() as f64;
        let cr = eps.iter().filter(|e| e.collision).count() as f64;
        let tr = mean(&|e| e.tracking_rate);
        let tr_var = eps
            .iter()
            .map(|e| (e.tracking_rate - tr).powi(2))
            .sum::<f64>()
            / (n - 1.0).max(1.0);
        let steps: f64 = eps.iter().map(|e| e.steps as f64).sum();
        Self {
            split: split.to_string(),
            controller: controller.to_string(),
            episodes: eps.len(),
            sr: sr / n,
            sr_ci: wilson(sr, n),
            tr,
            tr_ci95: 1.96 * (tr_var / n).sqrt(),
            cr: cr / n,
            cr_ci: wilson(cr, n),
            mean_steps: steps / n,
            mean_rho: mean(&|e| e.mean_rho),
            mean_abs_phi: mean(&|e| e.mean_abs_phi),
            distractor_share: eps.iter().map(|e| e.distractor_steps as f64).sum::<f64>()
                / steps.max(1.0),
            mean_occlusion: mean(&|e| e.mean_occlusion),
        }
    }
}

/// The CSV of the rows (columns as the book's metrics chapter names them).
pub fn csv(rows: &[SuiteRow]) -> String {
    let mut s = String::from(
        "split,controller,episodes,sr,sr_lo,sr_hi,tr,tr_ci95,cr,cr_lo,cr_hi,mean_steps,mean_rho_m,mean_abs_yaw_error_rad,distractor_share,mean_occlusion\n",
    );
    for r in rows {
        s.push_str(&format!(
            "{},{},{},{:.4},{:.4},{:.4},{:.4},{:.4},{:.4},{:.4},{:.4},{:.1},{:.3},{:.4},{:.4},{:.4}\n",
            r.split,
            r.controller,
            r.episodes,
            r.sr,
            r.sr_ci.0,
            r.sr_ci.1,
            r.tr,
            r.tr_ci95,
            r.cr,
            r.cr_ci.0,
            r.cr_ci.1,
            r.mean_steps,
            r.mean_rho,
            r.mean_abs_phi,
            r.distractor_share,
            r.mean_occlusion
        ));
    }
    s
}

/// The Markdown table of the rows.
pub fn markdown(rows: &[SuiteRow]) -> String {
    let mut s = String::from(
        "| split | controller | SR (95% CI) | TR (+-95%) | CR (95% CI) | mean steps | mean distance (m) | mean abs yaw error (rad) | distractor centred | occluded |\n|---|---|---|---|---|---|---|---|---|---|\n",
    );
    let pct = |v: f64| format!("{:.0}%", 100.0 * v);
    for r in rows {
        s.push_str(&format!(
            "| {} | {} | {} ({}-{}) | {:.3} (+-{:.3}) | {} ({}-{}) | {:.1} | {:.2} | {:.3} | {} | {} |\n",
            r.split,
            r.controller,
            pct(r.sr),
            pct(r.sr_ci.0),
            pct(r.sr_ci.1),
            r.tr,
            r.tr_ci95,
            pct(r.cr),
            pct(r.cr_ci.0),
            pct(r.cr_ci.1),
            r.mean_steps,
            r.mean_rho,
            r.mean_abs_phi,
            pct(r.distractor_share),
            pct(r.mean_occlusion)
        ));
    }
    s
}

/// The last lines of the command, one per split: `suite=<split> <c>_sr=<x> <c>_tr=<y> ...`.
pub fn summary_lines(rows: &[SuiteRow], splits: &[String], controllers: &[String]) -> Vec<String> {
    splits
        .iter()
        .map(|split| {
            let mut line = format!("suite={split}");
            for c in controllers {
                if let Some(r) = rows
                    .iter()
                    .find(|r| &r.split == split && &r.controller == c)
                {
                    line.push_str(&format!(
                        " {c}_sr={:.3} {c}_tr={:.3} {c}_cr={:.3}",
                        r.sr, r.tr, r.cr
                    ));
                }
            }
            line
        })
        .collect()
}

/// Per split a group of bars, one per controller: SR with its Wilson interval as whiskers,
/// and TR as a dot.
pub fn plot(
    rows: &[SuiteRow],
    splits: &[String],
    controllers: &[String],
    path: &Path,
) -> Result<()> {
    let series: Vec<(String, Vec<Option<Bar>>)> = controllers
        .iter()
        .map(|name| {
            let bars = splits
                .iter()
                .map(|split| {
                    rows.iter()
                        .find(|r| &r.controller == name && &r.split == split)
                        .map(|r| Bar {
                            value: r.sr,
                            lo: r.sr_ci.0,
                            hi: r.sr_ci.1,
                            dot: Some(r.tr),
                        })
                })
                .collect();
            (name.clone(), bars)
        })
        .collect();
    grouped_bars(
        path,
        Layout {
            caption: "success rate SR (bars, whiskers: Wilson 95%) and tracking rate TR (dots)",
            y_desc: "rate",
            y_max: 1.05,
            size: (1200, 520),
        },
        splits,
        &series,
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use tracking_env::EndReason;

    fn ep(sr: bool, tr: f64, collision: bool) -> EpisodeMetrics {
        EpisodeMetrics {
            episode: 0,
            seed: 0,
            steps: 100,
            success: sr,
            episode_return: 0.0,
            mean_abs_rho_err: 0.1,
            mean_abs_phi: 0.05,
            end: Some(if sr {
                EndReason::StepLimit
            } else {
                EndReason::Lost
            }),
            sr,
            tracked_steps: (tr * 100.0) as u32,
            horizon: 100,
            tracking_rate: tr,
            collision,
            mean_rho: 3.0,
            distractor_steps: 10,
            mean_occlusion: 0.2,
        }
    }

    #[test]
    fn rows_summarise_and_lines_name_every_controller() {
        let eps = [
            ep(true, 1.0, false),
            ep(false, 0.5, true),
            ep(true, 0.9, false),
            ep(false, 0.2, false),
        ];
        let r = SuiteRow::of("suite-single", "oracle", &eps);
        assert_eq!(r.sr, 0.5);
        assert_eq!(r.cr, 0.25);
        assert!((r.tr - 0.65).abs() < 1e-12);
        assert!((r.distractor_share - 0.1).abs() < 1e-12);
        assert!(r.sr_ci.0 < 0.5 && r.sr_ci.1 > 0.5);
        let rows = vec![r, SuiteRow::of("suite-single", "kcf", &eps[1..2])];
        let lines = summary_lines(
            &rows,
            &["suite-single".into()],
            &["oracle".into(), "kcf".into()],
        );
        assert_eq!(
            lines,
            [
                "suite=suite-single oracle_sr=0.500 oracle_tr=0.650 oracle_cr=0.250 kcf_sr=0.000 kcf_tr=0.500 kcf_cr=1.000"
            ]
        );
        assert_eq!(csv(&rows).lines().count(), 3);
        assert_eq!(markdown(&rows).lines().count(), 4);
    }
}
