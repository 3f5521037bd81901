//! [`DepthGuard`]: a collision guard on the camera's depth image, and [`Guarded`], any
//! [`HighLevel`] controller flown behind it.
//!
//! The guard reads the newest frame's depth (an RGB-D camera's; the paper's network reads
//! only RGB and uses depth as a training label), puts every pixel in the world with the
//! attitude and altitude estimates, keeps the points higher than
//! [`DepthGuard::min_height`] above the ground (people, trunks, posts, boxes: not the
//! ground), and caps the forward command so that the vehicle slows as the nearest of them
//! comes within reach and backs away inside [`DepthGuard::hold_distance`]:
//! `v <= gain * (d - hold_distance)`, with `d` the horizontal distance of the
//! [`DepthGuard::min_points`]-th nearest such point. It never raises the forward command
//! and never touches the yaw rate, so with nothing near in view a guarded controller flies
//! exactly as without it. What it cannot see (a person walking in from outside the 60
//! degree view) it cannot avoid.

use serde::{Deserialize, Serialize};

use crate::controller::{ControlInput, HighLevel, Sensors};
use crate::error::{Error, Result};
use crate::scenario::{ActionMode, Scenario};

/// The guard's parameters. The defaults were chosen on the validation seeds of the
/// realistic training family (`examples/guard_sweep.rs` in `tracking-bench`): of the
/// settings with no collision there (their mean SRs within 2 points of each other), the
/// smallest hold distance, and the lowest gain at it: the guard that intervenes least.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DepthGuard {
    /// Points lower than this above the ground are not obstacles, m.
    pub min_height: f64,
    /// The horizontal distance kept from the nearest obstacle point, m: inside it the
    /// guard backs away.
    pub hold_distance: f64,
    /// Forward speed allowed per metre beyond `hold_distance`, 1/s.
    pub gain: f64,
    /// How many obstacle points must lie within a distance before it counts (isolated
    /// pixels, a depth sensor's speckle, are passed over); 1 to [`DepthGuard::MAX_POINTS`].
    pub min_points: usize,
}

impl Default for DepthGuard {
    fn default() -> Self {
        Self {
            min_height: 0.5,
            hold_distance: 1.6,
            gain: 4.0,
            min_points: 3,
        }
    }
}

impl DepthGuard {
    /// The largest `min_points` (the nearest points are kept on the stack, per step).
    pub const MAX_POINTS: usize = 64;

    /// Checks that every parameter is finite and in range.
    pub fn validate(&self) -> Result<()> {
        let bad = |k: &str, why: String| Err(Error::Config(format!("guard.{k}: {why}")));
        if !(self.min_height.is_finite() && self.min_height >= 0.0) {
            return bad(
                "min_height",
                format!("must be >= 0, got {}", self.min_height),
            );
        }
        if !(self.hold_distance.is_finite() && self.hold_distance > 0.0) {
            return bad(
                "hold_distance",
                format!("must be > 0, got {}", self.hold_distance),
            );
        }
        if !(self.gain.is_finite() && self.gain > 0.0) {
            return bad("gain", format!("must be > 0, got {}", self.gain));
        }
        if !(1..=Self::MAX_POINTS).contains(&self.min_points) {
            return bad(
                "min_points",
                format!(
                    "must be in 1..={}, got {}",
                    Self::MAX_POINTS,
                    self.min_points
                ),
            );
        }
        Ok(())
    }

    /// [`DepthGuard::validate`], and that `scenario` has a forward command to cap (the
    /// velocity action mode).
    pub fn check_for(&self, scenario: &Scenario) -> Result<()> {
        self.validate()?;
        if scenario.action != ActionMode::Velocity {
            return Err(Error::Config(
                "the depth guard caps the forward command of the velocity action mode".into(),
            ));
        }
        Ok(())
    }

    /// The horizontal distance, m, from the vehicle to the `min_points`-th nearest point
    /// of the newest depth image standing higher than `min_height`; `None` when fewer
    /// such points are in view. Depths outside the camera's `(near, far)` (the sky, a
    /// sensor's no-return zeros) are not points.
    pub fn nearest(&self, sensors: &Sensors<'_>) -> Option<f64> {
        let frame = sensors.frame();
        let model = sensors.camera;
        let pose = sensors.camera_pose();
        let (near, far) = (model.config.near, model.config.far);
        let w = frame.width as usize;
        let n = self.min_points.clamp(1, Self::MAX_POINTS);
        let mut buf = [f32::INFINITY; Self::MAX_POINTS];
        let best = &mut buf[..n];
        for (k, &d) in frame.depth.iter().enumerate() {
            if !(d > near && d < far) {
                continue;
            }
            let (u, v) = ((k % w) as f32 + 0.5, (k / w) as f32 + 0.5);
            let p = model.unproject(&pose, u, v, d);
            if (p.z as f64) < self.min_height {
                continue;
            }
            let r = p.x.hypot(p.y);
            // Insertion into the sorted list of the `min_points` nearest.
            if r < best[n - 1] {
                let mut i = n - 1;
                while i > 0 && best[i - 1] > r {
                    best[i] = best[i - 1];
                    i -= 1;
                }
                best[i] = r;
            }
        }
        let r = best[n - 1];
        r.is_finite().then_some(r as f64)
    }

    /// The largest forward speed, m/s, allowed at horizontal distance `d` from the
    /// nearest obstacle (negative inside `hold_distance`: back away).
    pub fn speed_cap(&self, d: f64) -> f64 {
        self.gain * (d - self.hold_distance)
    }

    /// Caps the forward value of a velocity-mode `action` (normalised by `c_fb`, m/s)
    /// in place; the yaw rate is left alone, and a non-finite command is left for the
    /// environment to reject rather than replaced. A typed error for an action that is
    /// not a velocity-mode pair.
    pub fn limit(&self, sensors: &Sensors<'_>, c_fb: f64, action: &mut [f32]) -> Result<()> {
        if action.len() != 2 {
            return Err(Error::Action(format!(
                "the depth guard caps velocity-mode pairs; got {} values",
                action.len()
            )));
        }
        if !action[0].is_finite() {
            return Ok(());
        }
        if let Some(d) = self.nearest(sensors) {
            let cap = (self.speed_cap(d) / c_fb).clamp(-1.0, 1.0) as f32;
            action[0] = action[0].min(cap);
        }
        Ok(())
    }
}

/// A controller flown behind a [`DepthGuard`].
#[derive(Debug)]
pub struct Guarded<C> {
    /// The controller whose forward command is capped.
    pub inner: C,
    /// The guard.
    pub guard: DepthGuard,
    c_fb: f64,
}

impl<C: HighLevel> Guarded<C> {
    /// `inner` behind `guard` on `scenario`'s forward scale; a typed error for an invalid
    /// guard or a scenario in the motor action mode (there is no forward command to cap).
    pub fn new(inner: C, guard: DepthGuard, scenario: &Scenario) -> Result<Self> {
        guard.check_for(scenario)?;
        Ok(Self {
            inner,
            guard,
            c_fb: scenario.c_fb,
        })
    }
}

impl<C: HighLevel> HighLevel for Guarded<C> {
    fn privileged(&self) -> bool {
        self.inner.privileged()
    }
    fn reset(&mut self, input: &ControlInput<'_>) {
        self.inner.reset(input);
    }
    fn act(&mut self, input: &ControlInput<'_>) -> Result<Vec<f32>> {
        let mut a = self.inner.act(input)?;
        self.guard.limit(&input.sensors, self.c_fb, &mut a)?;
        Ok(a)
    }
}
