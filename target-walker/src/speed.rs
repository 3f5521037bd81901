//! Walking speed: random per step (the paper's speed randomisation), random segments of
//! steady walking and standing, or a fixed profile.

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
    /// Random segments of steady walking: each lasts a duration uniform in
    /// `[min_duration, max_duration]` s and holds one speed, 0 (standing) with probability
    /// `stop_probability`, otherwise uniform in `[min, max]` (a deviation from the paper's
    /// per-step draw for training variety: long stretches near `max`, and stops; people walk
    /// at 1.0-1.5 m/s, so `min = 0.8, max = 1.6` is walking and brisk walking pace).
    RandomSegments {
        /// Smallest walking speed, m/s (default 0).
        #[serde(default)]
        min: f64,
        /// Largest speed, m/s.
        max: f64,
        /// Shortest segment, s.
        min_duration: f64,
        /// Longest segment, s.
        max_duration: f64,
        /// Probability that a segment stands still.
        stop_probability: f64,
    },
}

/// What a [`SpeedProfile`] carries from one step to the next: the current segment of
/// [`SpeedProfile::RandomSegments`] (the other profiles keep nothing).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SpeedState {
    /// Time the current segment ends, s (0 before the first step).
    pub segment_end: f64,
    /// The current segment's speed, m/s.
    pub segment_speed: f64,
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
            SpeedProfile::RandomSegments {
                min,
                max,
                min_duration,
                max_duration,
                stop_probability,
            } => {
                check("speed.min", *min)?;
                check("speed.max", *max)?;
                if min > max {
                    return Err(invalid(
                        "speed.min",
                        format!("must be at most max ({max}), got {min}"),
                    ));
                }
                if !(min_duration.is_finite() && *min_duration > 0.0) {
                    return Err(invalid(
                        "speed.min_duration",
                        format!("must be finite and positive, got {min_duration}"),
                    ));
                }
                if !(max_duration.is_finite() && max_duration >= min_duration) {
                    return Err(invalid(
                        "speed.max_duration",
                        format!("must be finite and at least min_duration, got {max_duration}"),
                    ));
                }
                if !(stop_probability.is_finite() && (0.0..=1.0).contains(stop_probability)) {
                    return Err(invalid(
                        "speed.stop_probability",
                        format!("must be in [0, 1], got {stop_probability}"),
                    ));
                }
                Ok(())
            }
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
            SpeedProfile::Random { max } | SpeedProfile::RandomSegments { max, .. } => *max,
            SpeedProfile::Constant { speed } => *speed,
            SpeedProfile::Schedule { speeds, .. } => speeds.iter().cloned().fold(0.0, f64::max),
        }
    }

    /// The speed for the step that starts at time `t` (s); `state` is the profile's state
    /// from the previous step (`SpeedState::default()` at the start of an episode). Check
    /// the profile with [`SpeedProfile::validate`] first ([`crate::Walker`] does).
    #[inline]
    pub fn speed(&self, t: f64, state: &mut SpeedState, rng: &mut impl Rng) -> f64 {
        match self {
            SpeedProfile::Random { max } => max * rng.random::<f64>(),
            SpeedProfile::RandomSegments {
                min,
                max,
                min_duration,
                max_duration,
                stop_probability,
            } => {
                while t >= state.segment_end {
                    let d = min_duration + (max_duration - min_duration) * rng.random::<f64>();
                    // An unvalidated profile (no positive duration) holds its segment
                    // rather than loop for ever.
                    state.segment_end = if d > 0.0 {
                        state.segment_end + d
                    } else {
                        f64::INFINITY
                    };
                    state.segment_speed = if rng.random::<f64>() < *stop_probability {
                        0.0
                    } else {
                        min + (max - min) * rng.random::<f64>()
                    };
                }
                state.segment_speed
            }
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
