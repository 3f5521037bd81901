//! [`ThreeStageController`]: tracker box -> high-level PID -> the low-level `quad-pid`
//! cascade (the environment's), the paper's three-stage baseline (Fig. 7).

use glam::{Quat, Vec3};
use serde::{Deserialize, Serialize};

use tracking_env::error::Result;
use tracking_env::{ControlInput, HighLevel, Sensors};

use crate::tracker::{ImageView, Rect, Tracker};

/// Gains of the high-level PID (the oracle's, chosen on the training scenario; see
/// [`tracking_env::OracleGains`]), applied to the distance and bearing estimated from the box.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ThreeStageGains {
    /// Forward speed per metre of estimated distance error, 1/s.
    pub kp_rho: f64,
    /// Forward speed per metre per second of its rate.
    pub kd_rho: f64,
    /// Forward speed per metre-second of accumulated error, 1/s^2 (0: none, as in the
    /// paper's scenarios).
    #[serde(default)]
    pub ki_rho: f64,
    /// Yaw rate per radian of estimated bearing, 1/s.
    pub kp_phi: f64,
    /// Weight of the box-height term: `rho_0 (h_0 / h - 1)` metres of distance error.
    pub size_weight: f64,
    /// Weight of the box-row term: the change, since initialisation, of the ground
    /// distance at the box's bottom edge seen through the (level) tilted camera.
    pub row_weight: f64,
}

impl Default for ThreeStageGains {
    fn default() -> Self {
        Self {
            kp_rho: 1.2,
            kd_rho: 0.6,
            ki_rho: 0.0,
            kp_phi: 1.5,
            size_weight: 1.0,
            row_weight: 1.0,
        }
    }
}

/// What the controller does on the frames where its tracker reports failure.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum OnLost {
    /// Keep calling the tracker on every new frame (its model unchanged while it fails,
    /// as OpenCV's KCF and MIL behave) and hold the safe command, zero speed and zero yaw
    /// rate (the low-level PID holds position, heading and height), until it reports
    /// success again; then fly on its box. How OpenCV's users run these trackers.
    #[default]
    Retry,
    /// Stop calling the tracker after its first failure and hold the safe command for the
    /// rest of the episode.
    GiveUp,
}

/// A passive tracker with a high-level PID on its box.
///
/// The forward command comes from two distance cues. The box height relative to its
/// height at initialisation (`size_weight`): the target at `rho_0 h_0 / h`. Trackers
/// without scale estimation (OpenCV's KCF and MIL, and these) keep the initial size, so
/// this term is then zero; the second cue (`row_weight`) carries the distance: with the
/// camera tilted down, a receding target's feet rise in the image, and the ground point
/// under the box's bottom edge moves away. Both cues and the bearing are computed with the
/// vehicle's roll and pitch taken out (the attitude estimate), since a quadrotor tilts to
/// accelerate and would otherwise see its own tilt as target motion (the coupling the
/// paper names as a cause of the baselines' failures). The yaw command is the bearing of
/// the box centre's ground point. On frames where the tracker reports the target lost,
/// the controller holds zero commands; [`OnLost`] says whether it keeps asking the
/// tracker (the default) or gives up for the episode.
pub struct ThreeStageController<T: Tracker> {
    /// The tracker.
    pub tracker: T,
    /// Gains.
    pub gains: ThreeStageGains,
    /// Behaviour while the tracker reports failure.
    pub on_lost: OnLost,
    rho_0: f64,
    init: Option<(Rect, f64)>,
    prev_err: Option<f64>,
    integral: f64,
    lost: bool,
    c_fb: f64,
    c_yaw: f64,
    dt: f64,
    /// Boxes of the episode so far (`None` where lost), for recordings and scoring.
    pub boxes: Vec<Option<Rect>>,
}

impl<T: Tracker> std::fmt::Debug for ThreeStageController<T> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ThreeStageController")
            .field("tracker", &self.tracker.name())
            .field("gains", &self.gains)
            .field("lost", &self.lost)
            .finish()
    }
}

impl ThreeStageGains {
    /// The scenario's oracle gains on the estimated errors (the paper's scenarios: the
    /// defaults), with the default cue weights.
    pub fn for_scenario(scenario: &tracking_env::Scenario) -> Self {
        let o = scenario.oracle;
        Self {
            kp_rho: o.kp_rho,
            kd_rho: o.kd_rho,
            ki_rho: o.ki_rho,
            kp_phi: o.kp_phi,
            ..Self::default()
        }
    }
}

impl<T: Tracker> ThreeStageController<T> {
    /// A controller for a scenario's limits.
    pub fn new(tracker: T, scenario: &tracking_env::Scenario, gains: ThreeStageGains) -> Self {
        Self {
            tracker,
            gains,
            on_lost: OnLost::Retry,
            rho_0: scenario.start_distance,
            init: None,
            prev_err: None,
            integral: 0.0,
            lost: true,
            c_fb: scenario.c_fb,
            c_yaw: scenario.c_yaw,
            dt: scenario.control_period,
            boxes: Vec::new(),
        }
    }

    /// The same controller with another [`OnLost`] behaviour.
    pub fn with_on_lost(mut self, on_lost: OnLost) -> Self {
        self.on_lost = on_lost;
        self
    }

    /// Whether the tracker's last answer was a failure (or it never initialised).
    pub fn is_lost(&self) -> bool {
        self.lost
    }

    /// Where the ray through pixel `(u, v)` meets the ground, in the horizontal body frame
    /// (x forward, y left), m: the camera at altitude `alt` with the body's roll and pitch
    /// from the attitude estimate (the IMU's job on a real vehicle), yaw removed, so that
    /// the vehicle's own tilting does not read as target motion. `None` above the horizon.
    fn ground_point(s: &Sensors<'_>, u: f64, v: f64, alt: f64) -> Option<(f64, f64)> {
        let cam = s.camera;
        let q = s.attitude;
        let (roll, pitch, _yaw) = q.euler_angles();
        let level = Quat::from_euler(glam::EulerRot::ZYX, 0.0, pitch as f32, roll as f32);
        let pose = cam.pose(Vec3::new(0.0, 0.0, alt as f32), level);
        let (o, d) = cam.pixel_ray(&pose, u as f32, v as f32);
        (d.z < -1e-6).then(|| {
            let t = -o.z / d.z;
            ((o.x + t * d.x) as f64, (o.y + t * d.y) as f64)
        })
    }

    /// Horizontal distance of the ground point under the box's bottom centre, m.
    fn ground_distance(s: &Sensors<'_>, r: &Rect, alt: f64) -> Option<f64> {
        let (u, _) = r.center();
        Self::ground_point(s, u, r.y + r.h, alt).map(|(x, y)| (x * x + y * y).sqrt())
    }

    fn view<'a>(s: &Sensors<'a>) -> ImageView<'a> {
        let f = s.obs.frames[2];
        ImageView {
            width: f.width as usize,
            height: f.height as usize,
            rgb: &f.rgb,
        }
    }
}

impl<T: Tracker> HighLevel for ThreeStageController<T> {
    fn reset(&mut self, input: &ControlInput<'_>) {
        let s = &input.sensors;
        self.prev_err = None;
        self.integral = 0.0;
        self.boxes.clear();
        self.init = None;
        self.lost = true;
        // Initialised with the true box of the first frame (from the mask).
        if let Some(b) = s.frame().bbox {
            let r = Rect::from(b);
            if self.tracker.init(Self::view(s), r).is_ok() {
                let alt = s.altitude;
                let g0 = Self::ground_distance(s, &r, alt).unwrap_or(self.rho_0);
                self.init = Some((r, g0));
                self.lost = false;
                self.boxes.push(Some(r));
            }
        }
    }

    fn act(&mut self, input: &ControlInput<'_>) -> Result<Vec<f32>> {
        let s = &input.sensors;
        // The first call sees the frame the tracker was initialised on.
        if self.init.is_none() {
            self.boxes.push(None);
            return Ok(vec![0.0, 0.0]);
        }
        if s.step > 0 {
            if self.lost && self.on_lost == OnLost::GiveUp {
                self.boxes.push(None);
                return Ok(vec![0.0, 0.0]);
            }
            match self.tracker.update(Self::view(s)) {
                Some((r, _)) => {
                    self.lost = false;
                    self.boxes.push(Some(r));
                }
                None => {
                    self.lost = true;
                    self.prev_err = None;
                    self.boxes.push(None);
                    return Ok(vec![0.0, 0.0]);
                }
            }
        }
        let Some((r0, g0)) = self.init else {
            return Ok(vec![0.0, 0.0]);
        };
        let r = self.boxes.last().copied().flatten().unwrap_or(r0);
        let g = self.gains;
        let alt = s.altitude;
        let size_err = self.rho_0 * (r0.h / r.h - 1.0);
        let row_err = Self::ground_distance(s, &r, alt).map_or(0.0, |d| d - g0);
        let err = g.size_weight * size_err + g.row_weight * row_err;
        let rate = self.prev_err.map_or(0.0, |p| (err - p) / self.dt);
        self.prev_err = Some(err);
        // Bearing of the box centre's ground point (tilt-compensated); above the horizon,
        // of the image column.
        let (u, v) = r.center();
        let cam = s.camera;
        let phi = Self::ground_point(s, u, v, alt)
            .map(|(x, y)| y.atan2(x))
            .unwrap_or_else(|| ((0.5 * cam.config.width as f64 - u) / cam.focal as f64).atan());
        let mut v_fb = g.kp_rho * err + g.kd_rho * rate;
        if g.ki_rho > 0.0 {
            let lim = self.c_fb / g.ki_rho;
            self.integral = (self.integral + err * self.dt).clamp(-lim, lim);
            v_fb += g.ki_rho * self.integral;
        }
        let v_yaw = g.kp_phi * phi;
        Ok(vec![
            (v_fb / self.c_fb).clamp(-1.0, 1.0) as f32,
            (v_yaw / self.c_yaw).clamp(-1.0, 1.0) as f32,
        ])
    }
}
