//! Walking speed: random per step (the paper's speed randomisation) or a fixed profile.

use rand::Rng;
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result, invalid};

/// How the walking speed is chosen at each step.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "kind", deny_unknown_fields)]
pub enum SpeedProfile {
    /// A new speed uniform in `[0, max]` every step (the paper's V_target = 0.5 m/s).
    Random {
        /// V_target, m/s.
        max: f64,
    },
    /// Always the same speed, m/s.
    Constant {
        /// Speed, m/s.
        speed: f64,
    },
    /// Piecewise-constant speeds: `speeds[i]` for `durations[i]` seconds, the last one held.
    Schedule {
        /// Segment durations, s.
        durations: Vec<f64>,
        /// Segment speeds, m/s.
        speeds: Vec<f64>,
    },
}

impl Default for SpeedProfile {
    fn default() -> Self {
        SpeedProfile::Random { max: 0.5 }
    }
}

impl SpeedProfile {
    /// Checks the profile: speeds finite and non-negative, durations positive.
    pub fn validate(&self) -> Result<()> {
        let check = |name: &str, v: f64| -> Result<()> {
            if !v.is_finite() {
                Err(Error::NonFinite(name.to_string()))
            } else if v < 0.0 {
                Err(invalid(
                    name,
                    format!("speeds must be non-negative, got {v}"),
                ))
            } else {
                Ok(())
            }
        };
        match self {
            SpeedProfile::Random { max } => check("speed.max", *max),
            SpeedProfile::Constant { speed } => check("speed.speed", *speed),
            SpeedProfile::Schedule { durations, speeds } => {
                if durations.len() != speeds.len() || speeds.is_empty() {
                    return Err(invalid(
                        "speed",
                        "durations and speeds need the same, non-zero length",
                    ));
                }
                for (i, (&d, &v)) in durations.iter().zip(speeds).enumerate() {
                    check(&format!("speed.speeds[{i}]"), v)?;
                    if !(d.is_finite() && d > 0.0) {
                        return Err(invalid(
                            &format!("speed.durations[{i}]"),
                            "must be finite and positive",
                        ));
                    }
                }
                Ok(())
            }
        }
    }

    /// The largest speed the profile can produce, m/s.
    pub fn max_speed(&self) -> f64 {
        match self {
            SpeedProfile::Random { max } => *max,
            SpeedProfile::Constant { speed } => *speed,
            SpeedProfile::Schedule { speeds, .. } => speeds.iter().cloned().fold(0.0, f64::max),
        }
    }

    /// The speed for the step that starts at time `t` (s).
    #[inline]
    pub fn speed(&self, t: f64, rng: &mut impl Rng) -> f64 {
        match self {
            SpeedProfile::Random { max } => max * rng.random::<f64>(),
            SpeedProfile::Constant { speed } => *speed,
            SpeedProfile::Schedule { durations, speeds } => {
                let mut acc = 0.0;
                for (d, v) in durations.iter().zip(speeds) {
                    acc += d;
                    if t < acc {
                        return *v;
                    }
                }
                speeds[speeds.len() - 1]
            }
        }
    }
}
