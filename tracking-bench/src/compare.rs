//! `tracking-bench compare` (the paper's Fig. 8): every controller on the same episodes of
//! a scenario under the four randomness conditions, colours fixed or new at every step
//! crossed with speed fixed or new at every step.

use std::path::Path;

use serde::Serialize;
use target_walker::{Appearance, SpeedProfile};

use tracking_env::Scenario;
use tracking_env::episode::EpisodeMetrics;

use crate::bars::{Bar, Layout, grouped_bars};
use crate::error::{Error, Result};

/// One of Fig. 8's four randomness conditions.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct Condition {
    /// Clothing colours new at every step (`false`: one random palette per episode).
    pub colours_per_step: bool,
    /// Walking speed new at every step, uniform in `[0, V_target]` (`false`: constant at
    /// `V_target / 2`, the mean of the random speed, so a path takes as long on average).
    pub speed_per_step: bool,
}

impl Condition {
    /// The four conditions, in Fig. 8's order.
    pub const ALL: [Condition; 4] = [
        Condition {
            colours_per_step: false,
            speed_per_step: false,
        },
        Condition {
            colours_per_step: true,
            speed_per_step: false,
        },
        Condition {
            colours_per_step: false,
            speed_per_step: true,
        },
        Condition {
            colours_per_step: true,
            speed_per_step: true,
        },
    ];

    /// A short label: `colours fixed, speed random`.
    pub fn label(&self) -> String {
        format!(
            "colours {}, speed {}",
            if self.colours_per_step {
                "random"
            } else {
                "fixed"
            },
            if self.speed_per_step {
                "random"
            } else {
                "fixed"
            }
        )
    }

    /// `scenario` under this condition. The scenario's speed profile must be the paper's
    /// `random` one (its maximum is V_target).
    pub fn apply(&self, scenario: &Scenario) -> Result<Scenario> {
        let SpeedProfile::Random { max } = scenario.walker.speed else {
            return Err(Error::Config(format!(
                "compare needs a scenario with `walker.speed.kind = \"random\"` (V_target); {} has {:?}",
                scenario.name, scenario.walker.speed
            )));
        };
        let mut sc = scenario.clone();
        sc.walker.appearance = if self.colours_per_step {
            Appearance::RandomPerStep
        } else {
            Appearance::RandomPerEpisode
        };
        sc.randomisation.visual = true;
        sc.walker.speed = if self.speed_per_step {
            SpeedProfile::Random { max }
        } else {
            SpeedProfile::Constant { speed: 0.5 * max }
        };
        sc.randomisation.speed = self.speed_per_step;
        Ok(sc)
    }
}

/// One controller under one condition.
#[derive(Debug, Clone, Serialize)]
pub struct CompareRow {
    /// Controller name.
    pub controller: String,
    /// The condition.
    pub condition: Condition,
    /// Episodes.
    pub episodes: usize,
    /// Mean steps tracked.
    pub mean_steps: f64,
    /// Fewest.
    pub min_steps: u32,
    /// Most.
    pub max_steps: u32,
    /// Fraction of episodes that reached the end of the path.
    pub completion: f64,
    /// Return per step (Eq. 12 averaged over every step flown).
    pub return_per_step: f64,
    /// Mean |rho - rho_d|, m (per-episode means averaged).
    pub mean_abs_distance_error: f64,
    /// Mean |phi|, rad.
    pub mean_abs_yaw_error: f64,
}

impl CompareRow {
    /// Summarises one controller's episodes under one condition.
    pub fn of(controller: &str, condition: Condition, eps: &[EpisodeMetrics]) -> Self {
        let n = eps.len().max(1) as f64;
        let steps: u64 = eps.iter().map(|e| e.steps as u64).sum();
        Self {
            controller: controller.to_string(),
            condition,
            episodes: eps.len(),
            mean_steps: steps as f64 / n,
            min_steps: eps.iter().map(|e| e.steps).min().unwrap_or(0),
            max_steps: eps.iter().map(|e| e.steps).max().unwrap_or(0),
            completion: eps.iter().filter(|e| e.success).count() as f64 / n,
            return_per_step: eps.iter().map(|e| e.episode_return).sum::<f64>()
                / (steps.max(1) as f64),
            mean_abs_distance_error: eps.iter().map(|e| e.mean_abs_rho_err).sum::<f64>() / n,
            mean_abs_yaw_error: eps.iter().map(|e| e.mean_abs_phi).sum::<f64>() / n,
        }
    }
}

/// The CSV of the rows.
pub fn csv(rows: &[CompareRow]) -> String {
    let mut s = String::from(
        "controller,colours,speed,episodes,mean_steps,min_steps,max_steps,completion,return_per_step,mean_abs_distance_error_m,mean_abs_yaw_error_rad\n",
    );
    for r in rows {
        s.push_str(&format!(
            "{},{},{},{},{:.1},{},{},{:.3},{:.4},{:.4},{:.4}\n",
            r.controller,
            if r.condition.colours_per_step {
                "random"
            } else {
                "fixed"
            },
            if r.condition.speed_per_step {
                "random"
            } else {
                "fixed"
            },
            r.episodes,
            r.mean_steps,
            r.min_steps,
            r.max_steps,
            r.completion,
            r.return_per_step,
            r.mean_abs_distance_error,
            r.mean_abs_yaw_error
        ));
    }
    s
}

/// The Markdown table of the rows.
pub fn markdown(rows: &[CompareRow]) -> String {
    let mut s = String::from(
        "| condition | controller | mean steps (min-max) | completed | return/step | mean abs distance error (m) | mean abs yaw error (rad) |\n|---|---|---|---|---|---|---|\n",
    );
    for r in rows {
        s.push_str(&format!(
            "| {} | {} | {:.1} ({}-{}) | {:.0}% | {:.3} | {:.3} | {:.3} |\n",
            r.condition.label(),
            r.controller,
            r.mean_steps,
            r.min_steps,
            r.max_steps,
            100.0 * r.completion,
            r.return_per_step,
            r.mean_abs_distance_error,
            r.mean_abs_yaw_error
        ));
    }
    s
}

/// Fig. 8's layout: per condition a group of bars (one per controller, mean steps) with
/// min/max whiskers.
pub fn plot(rows: &[CompareRow], controllers: &[String], path: &Path) -> Result<()> {
    let groups: Vec<String> = Condition::ALL.iter().map(Condition::label).collect();
    let series: Vec<(String, Vec<Option<Bar>>)> = controllers
        .iter()
        .map(|name| {
            let bars = Condition::ALL
                .iter()
                .map(|cond| {
                    rows.iter()
                        .find(|r| &r.controller == name && r.condition == *cond)
                        .map(|r| Bar {
                            value: r.mean_steps,
                            lo: r.min_steps as f64,
                            hi: r.max_steps as f64,
                            dot: None,
                        })
                })
                .collect();
            (name.clone(), bars)
        })
        .collect();
    let y_max = rows.iter().map(|r| r.max_steps as f64).fold(1.0, f64::max) * 1.1;
    grouped_bars(
        path,
        Layout {
            caption: "steps tracked (bars: mean, whiskers: min-max)",
            y_desc: "steps",
            y_max,
            size: (1100, 550),
        },
        &groups,
        &series,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn conditions_set_colours_and_speed() {
        let sc = Scenario::default();
        let fixed = Condition::ALL[0].apply(&sc).unwrap();
        assert_eq!(fixed.walker.appearance, Appearance::RandomPerEpisode);
        assert!(matches!(fixed.walker.speed, SpeedProfile::Constant { speed } if speed == 0.25));
        let random = Condition::ALL[3].apply(&sc).unwrap();
        assert_eq!(random.walker.appearance, Appearance::RandomPerStep);
        assert!(matches!(random.walker.speed, SpeedProfile::Random { max } if max == 0.5));
        let mut constant = sc;
        constant.walker.speed = SpeedProfile::Constant { speed: 0.3 };
        assert!(Condition::ALL[0].apply(&constant).is_err());
    }
}
