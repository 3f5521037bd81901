//! Other people in the scene: [`Distractors`] (the `[distractors]` section of a scenario)
//! and the [`Crowd`] that walks them. Each walks its own random path with its own speed
//! profile; a `crossing` one is sent between the target and the camera once per episode, so
//! that a person occludes the target. They are drawn in RGB and depth, never in the mask.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use target_walker::glam::{DVec2, DVec3};
use target_walker::{
    Appearance, BodyConfig, Palette, PathSpec, Primitive, RandomPathConfig, SpeedProfile,
    TargetMotion, TargetState, Walker, WalkerConfig,
};

use crate::error::{Error, Result};
use crate::props::{along, reference_line};

/// What the distractors wear.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Look {
    /// Their own clothing, one random palette per person and episode.
    #[default]
    Different,
    /// The target's clothing at every step (look-alikes: only position and motion tell
    /// them apart).
    SameAsTarget,
}

/// Distractor people (`[distractors]` in a scenario file).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Distractors {
    /// How many people besides the target (at most 16); the crossing one, if any, among them.
    pub count: usize,
    /// What they wear.
    pub appearance: Look,
    /// Their walking speed (each person draws their own from the profile).
    pub speed: SpeedProfile,
    /// Their paths start within this distance of the target's reference line, m.
    pub spread: f64,
    /// Start-to-end length of their random paths, m.
    pub path_length: f64,
    /// One of them crosses between the target and the camera once per episode.
    pub crossing: bool,
    /// The crossing happens at a time uniform in this window, s after the start.
    pub crossing_time: [f64; 2],
    /// The crossing person's speed is uniform in this range, m/s.
    pub crossing_speed: [f64; 2],
    /// The crossing walk starts this far to one side of the target-camera line and ends
    /// three times as far on the other, m.
    pub crossing_half_width: f64,
    /// Where the crossing meets the target-camera segment, as a fraction of its length from
    /// the target (0: at the target, 1: under the camera).
    pub crossing_point: f64,
}

impl Default for Distractors {
    fn default() -> Self {
        Self {
            count: 2,
            appearance: Look::Different,
            speed: SpeedProfile::RandomSegments {
                min: 0.8,
                max: 1.6,
                min_duration: 2.0,
                max_duration: 6.0,
                stop_probability: 0.15,
            },
            spread: 5.0,
            path_length: 15.0,
            crossing: false,
            crossing_time: [3.0, 12.0],
            crossing_speed: [1.0, 1.5],
            crossing_half_width: 4.0,
            crossing_point: 0.2,
        }
    }
}

impl Distractors {
    /// Checks the settings against the episode's length (`duration`, s); errors name the key.
    pub fn validate(&self, duration: f64) -> Result<()> {
        let bad =
            |key: &str, why: String| Err(Error::Config(format!("`distractors.{key}`: {why}")));
        if self.count > 16 {
            return bad("count", format!("at most 16, got {}", self.count));
        }
        self.speed
            .validate()
            .map_err(|e| Error::Config(format!("`distractors.speed`: {e}")))?;
        for (k, v) in [
            ("spread", self.spread),
            ("path_length", self.path_length),
            ("crossing_half_width", self.crossing_half_width),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return bad(k, format!("must be finite and positive, got {v}"));
            }
        }
        if !(self.crossing_point.is_finite() && (0.05..=0.95).contains(&self.crossing_point)) {
            return bad(
                "crossing_point",
                format!("must be in [0.05, 0.95], got {}", self.crossing_point),
            );
        }
        let [t0, t1] = self.crossing_time;
        if !(t0.is_finite() && t1.is_finite() && 0.0 <= t0 && t0 <= t1) {
            return bad(
                "crossing_time",
                format!("need 0 <= low <= high, got [{t0}, {t1}]"),
            );
        }
        let [v0, v1] = self.crossing_speed;
        if !(v0.is_finite() && v1.is_finite() && 0.1 <= v0 && v0 <= v1) {
            return bad(
                "crossing_speed",
                format!("need 0.1 <= low <= high, got [{v0}, {v1}]"),
            );
        }
        if self.crossing {
            if self.count == 0 {
                return bad(
                    "crossing",
                    "needs at least one distractor (`count` is 0)".into(),
                );
            }
            // The walk from the side to the line takes `half_width / speed`; it must start
            // after the episode does and reach the line before it ends.
            let lead = self.crossing_half_width / v0;
            if t1 < lead {
                return bad(
                    "crossing_time",
                    format!(
                        "no room: at {v0} m/s a crossing person needs {lead:.1} s to reach the line from {} m away, but the window ends at {t1} s",
                        self.crossing_half_width
                    ),
                );
            }
            if t0 >= duration {
                return bad(
                    "crossing_time",
                    format!(
                        "no room: the window starts at {t0} s, after the episode's {duration} s"
                    ),
                );
            }
        }
        Ok(())
    }
}

/// The crossing person's plan for the episode. It walks across the target-camera segment
/// in the frame that moves with the segment's crossing point (so that it passes between
/// them however fast the target walks), then stands where it ended.
#[derive(Debug, Clone)]
struct Crossing {
    /// When it sets off, s.
    start: f64,
    /// Its walking speed across the segment, m/s.
    speed: f64,
    /// The side it comes from (+1 left of the camera-to-target direction, -1 right).
    side: f64,
    /// Its clothes (when not the target's).
    palette: Palette,
    /// Once it has set off: the unit direction it walks along (across the segment), its
    /// signed offset from the segment, its ground position and the distance walked.
    walk: Option<(DVec2, f64, DVec2, f64)>,
}

/// The distractors of one environment: their walkers and posed bodies.
#[derive(Debug, Clone)]
pub struct Crowd {
    config: Distractors,
    body: BodyConfig,
    walkers: Vec<Walker>,
    crossing: Option<Crossing>,
    time: f64,
    /// Posed primitives of every visible person, one vector each.
    parts: Vec<Vec<Primitive>>,
}

impl Crowd {
    /// A crowd for `config` around a target of `walker`'s configuration.
    pub fn new(config: Distractors, walker: &WalkerConfig) -> Result<Self> {
        let n_random = config.count - usize::from(config.crossing);
        let walkers = (0..n_random)
            .map(|_| Walker::new(person_config(&config, walker, [0.0, 0.0], 0.0)))
            .collect::<target_walker::Result<Vec<_>>>()?;
        Ok(Self {
            parts: vec![Vec::new(); config.count],
            body: walker.body,
            config,
            walkers,
            crossing: None,
            time: 0.0,
        })
    }

    /// Starts an episode: new paths, speeds and (for `different`) colours from `seed`,
    /// around the target's path `target`.
    pub fn reset(&mut self, seed: u64, target: &WalkerConfig, start: &TargetState) -> Result<()> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x00c4_0d0f_9e0f_1e00);
        let (line, clearance) = reference_line(&target.path);
        let lens: Vec<f64> = line.windows(2).map(|w| (w[1] - w[0]).length()).collect();
        let total: f64 = lens.iter().sum();
        let n_random = self.walkers.len();
        for i in 0..n_random {
            // A start beside the line, at least 2.5 m from the target's start (and so from
            // the quadrotor's, 3 m behind it, to within half a metre).
            let at = loop {
                let (on, dir) = along(
                    &line,
                    &lens,
                    rng.random::<f64>() * (total + self.config.spread),
                );
                let off = (clearance + self.config.spread) * (2.0 * rng.random::<f64>() - 1.0);
                let p = on + dir.perp() * off;
                if (p - start.position.truncate()).length() > 2.5 {
                    break p;
                }
            };
            let heading = std::f64::consts::TAU * rng.random::<f64>();
            let cfg = person_config(&self.config, target, at.to_array(), heading);
            self.walkers[i] = Walker::new(cfg)?;
            self.walkers[i].reset(rng.random())?;
        }
        self.crossing = self.config.crossing.then(|| {
            let [t0, t1] = self.config.crossing_time;
            let [v0, v1] = self.config.crossing_speed;
            let speed = v0 + (v1 - v0) * rng.random::<f64>();
            let lead = self.config.crossing_half_width / speed;
            let at = (t0 + (t1 - t0) * rng.random::<f64>()).max(lead);
            Crossing {
                start: at - lead,
                speed,
                side: if rng.random::<bool>() { 1.0 } else { -1.0 },
                palette: Palette::random(&mut rng),
                walk: None,
            }
        });
        self.time = 0.0;
        self.pose(&start.palette);
        Ok(())
    }

    /// Advances every person by `dt`; `target` is the target's state after its step and
    /// `camera` the quadrotor's ground position (the crossing is aimed between them).
    pub fn step(&mut self, dt: f64, target: &TargetState, camera: DVec2) -> Result<()> {
        self.time += dt;
        for w in &mut self.walkers {
            w.step(dt)?;
        }
        if let Some(c) = &mut self.crossing {
            let hw = self.config.crossing_half_width;
            let t = target.position.truncate();
            let anchor = t + (camera - t) * self.config.crossing_point;
            match &mut c.walk {
                None if self.time >= c.start => {
                    let axis = (t - camera)
                        .try_normalize()
                        .unwrap_or(DVec2::from_angle(target.heading));
                    let dir = -axis.perp() * c.side;
                    c.walk = Some((dir, -hw, anchor - dir * hw, 0.0));
                }
                Some((dir, offset, at, walked)) if *offset < 3.0 * hw => {
                    let d = c.speed * dt;
                    *offset += d;
                    *walked += d;
                    *at = anchor + *dir * *offset;
                }
                _ => {}
            }
        }
        self.pose(&target.palette);
        Ok(())
    }

    /// Re-poses every person (look-alikes in the target's `palette`).
    fn pose(&mut self, palette: &Palette) {
        let same = self.config.appearance == Look::SameAsTarget;
        let mut k = 0;
        for w in &self.walkers {
            let s = w.state();
            let out = &mut self.parts[k];
            if same {
                self.body
                    .pose(s.position, s.heading, s.gait_phase, palette, out);
            } else {
                out.clone_from(&s.parts);
            }
            k += 1;
        }
        if let Some(c) = &self.crossing
            && let Some((dir, _, at, walked)) = c.walk
        {
            let look = if same { palette } else { &c.palette };
            self.body.pose(
                at.extend(0.0),
                dir.y.atan2(dir.x),
                self.body.gait_phase(walked),
                look,
                &mut self.parts[k],
            );
            k += 1;
        }
        for out in &mut self.parts[k..] {
            out.clear();
        }
    }

    /// The posed primitives of every person in the scene (empty for one not yet there).
    pub fn parts(&self) -> impl Iterator<Item = &[Primitive]> {
        self.parts
            .iter()
            .map(|p| p.as_slice())
            .filter(|p| !p.is_empty())
    }

    /// Ground position and torso height of every person in the scene.
    pub fn people(&self) -> impl Iterator<Item = DVec3> + '_ {
        let crossing = self.crossing.as_ref().and_then(|c| c.walk.map(|w| w.2));
        let h = 0.68 * self.body.height;
        self.walkers
            .iter()
            .map(|w| w.state().position.truncate())
            .chain(crossing)
            .map(move |p| p.extend(h))
    }
}

/// The walker configuration of one random distractor.
fn person_config(
    d: &Distractors,
    target: &WalkerConfig,
    start: [f64; 2],
    heading: f64,
) -> WalkerConfig {
    WalkerConfig {
        path: PathSpec::Random(RandomPathConfig {
            start,
            heading,
            length: d.path_length,
            control_points: 4,
            lateral_spread: 1.5,
            along_jitter: 0.5,
        }),
        speed: d.speed.clone(),
        appearance: Appearance::RandomPerEpisode,
        body: target.body,
    }
}

#[cfg(test)]
mod tests;
