//! [`Limits`] and the [`Limiter`] that applies them: every command the node sends is within
//! the configured speed and yaw-rate bounds and changes no faster than the configured
//! accelerations; a hold is immediate.

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

/// A body-frame velocity command: what the network's two outputs mean once scaled.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Command {
    /// Forward speed along the vehicle's heading (horizontal), m/s; negative is backwards.
    pub forward: f64,
    /// Yaw rate about the vertical axis, rad/s, positive counter-clockwise seen from above
    /// (ROS's z-up convention, REP 103; the simulator's ENU world).
    pub yaw_rate: f64,
}

impl Command {
    /// Zero speed, zero yaw rate.
    pub const HOLD: Self = Self {
        forward: 0.0,
        yaw_rate: 0.0,
    };

    /// Whether both values are finite.
    pub fn is_finite(&self) -> bool {
        self.forward.is_finite() && self.yaw_rate.is_finite()
    }
}

/// The bounds of every command sent.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Limits {
    /// Largest forward or backward speed, m/s.
    pub max_speed: f64,
    /// Largest yaw rate either way, rad/s.
    pub max_yaw_rate: f64,
    /// Largest change of forward speed, m/s per second (the tilt the autopilot needs for
    /// it: 4 m/s^2 is about 22 degrees).
    pub max_accel: f64,
    /// Largest change of yaw rate, rad/s per second.
    pub max_yaw_accel: f64,
}

impl Default for Limits {
    /// The paper's command scales (Eq. 21: 0.8 m/s, 0.1 rad/s) as bounds, and accelerations
    /// a small quadrotor flies comfortably.
    fn default() -> Self {
        Self {
            max_speed: 0.8,
            max_yaw_rate: 0.1,
            max_accel: 4.0,
            max_yaw_accel: 4.0,
        }
    }
}

impl Limits {
    /// Every bound finite and positive, or an error naming the first that is not.
    pub fn validate(&self) -> Result<()> {
        for (k, v) in [
            ("max_speed", self.max_speed),
            ("max_yaw_rate", self.max_yaw_rate),
            ("max_accel", self.max_accel),
            ("max_yaw_accel", self.max_yaw_accel),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(Error::Config(format!(
                    "limits.{k} = {v} (must be finite and > 0)"
                )));
            }
        }
        Ok(())
    }
}

/// Applies [`Limits`] to a stream of commands.
#[derive(Debug, Clone)]
pub struct Limiter {
    limits: Limits,
    last: Command,
    last_time: Option<f64>,
}

impl Limiter {
    /// A limiter starting from a hold.
    pub fn new(limits: Limits) -> Result<Self> {
        limits.validate()?;
        Ok(Self {
            limits,
            last: Command::HOLD,
            last_time: None,
        })
    }

    /// The limits.
    pub fn limits(&self) -> &Limits {
        &self.limits
    }

    /// The last command given out.
    pub fn last(&self) -> Command {
        self.last
    }

    /// `target` clamped to the bounds and slewed from the last command by at most the
    /// accelerations times the time since it (the very first command, with no time before
    /// it, is only clamped). A non-finite `target` or `now` gives a hold.
    pub fn apply(&mut self, target: Command, now: f64) -> Command {
        if !target.is_finite() || !now.is_finite() {
            return self.hold(now);
        }
        let l = &self.limits;
        let want = Command {
            forward: target.forward.clamp(-l.max_speed, l.max_speed),
            yaw_rate: target.yaw_rate.clamp(-l.max_yaw_rate, l.max_yaw_rate),
        };
        // The first command of all has no time to slew over: it is only clamped.
        let dt = self.last_time.map_or(f64::INFINITY, |t| (now - t).max(0.0));
        let slew = |from: f64, to: f64, rate: f64| {
            let d = rate * dt;
            if d.is_finite() {
                from + (to - from).clamp(-d, d)
            } else {
                to
            }
        };
        let out = Command {
            forward: slew(self.last.forward, want.forward, l.max_accel),
            yaw_rate: slew(self.last.yaw_rate, want.yaw_rate, l.max_yaw_accel),
        };
        self.last = out;
        self.last_time = Some(now);
        out
    }

    /// A hold: zero at once (stopping is the autopilot's job and is never delayed); the next
    /// command ramps up from zero.
    pub fn hold(&mut self, now: f64) -> Command {
        self.last = Command::HOLD;
        if now.is_finite() {
            self.last_time = Some(now);
        }
        Command::HOLD
    }
}
