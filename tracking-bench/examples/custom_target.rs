//! Your own parts in the tracking task: a target that walks away, stops, turns round and
//! walks back past its start (a `TargetMotion` of its own), seen through a grainy camera
//! (a `Camera` that wraps the CPU renderer and adds sensor noise), flown by the paper's
//! quadrotor and PID. Every controller runs the same episodes on it.
//!
//! `cargo run --release -p tracking-bench --example custom_target`
//!
//! The last line has the format of `tracking-bench rollout`'s (for the learned controller).

use cam_render::{Camera, CameraModel, CameraPose, CpuRenderer, Frame, GroundTexture, Scene};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use target_walker::glam::DVec3;
use target_walker::{BodyConfig, Palette, TargetMotion, TargetState};
use tracking_baselines::ControllerSpec;
use tracking_env::episode::{EpisodeMetrics, Summary, run_episode};
use tracking_env::{Parts, Scenario, TrackingEnv};

/// Walks `leg` metres at `speed`, stands for `pause` seconds while turning round, walks
/// back `2 leg` metres; the first heading is drawn from the episode's seed.
struct OutAndBack {
    leg: f64,
    speed: f64,
    pause: f64,
    body: BodyConfig,
    state: TargetState,
    start: DVec3,
    first_heading: f64,
}

impl OutAndBack {
    fn new(leg: f64, speed: f64, pause: f64) -> Self {
        let body = BodyConfig::default();
        Self {
            leg,
            speed,
            pause,
            state: TargetState::standing(&body, DVec3::ZERO, 0.0, Palette::default()),
            body,
            start: DVec3::ZERO,
            first_heading: 0.0,
        }
    }

    /// Position, heading and speed at time `t`.
    fn at(&self, t: f64) -> (DVec3, f64, f64) {
        let out = self.leg / self.speed;
        let dir = |h: f64| DVec3::new(h.cos(), h.sin(), 0.0);
        let h0 = self.first_heading;
        if t < out {
            (self.start + dir(h0) * (self.speed * t), h0, self.speed)
        } else if t < out + self.pause {
            // Turning on the spot: the heading sweeps half a turn during the pause.
            let f = (t - out) / self.pause;
            let h = h0 + std::f64::consts::PI * f;
            (self.start + dir(h0) * self.leg, h, 0.0)
        } else {
            let back = (self.speed * (t - out - self.pause)).min(2.0 * self.leg);
            let h = h0 + std::f64::consts::PI;
            (
                self.start + dir(h0) * self.leg + dir(h) * back,
                h,
                self.speed,
            )
        }
    }

    fn pose(&mut self) {
        let s = &mut self.state;
        self.body.pose(
            s.position,
            s.heading,
            s.gait_phase,
            &s.palette,
            &mut s.parts,
        );
    }
}

impl TargetMotion for OutAndBack {
    fn reset(&mut self, seed: u64) -> target_walker::Result<()> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        self.first_heading = rng.random_range(-std::f64::consts::PI..std::f64::consts::PI);
        self.state.palette = Palette::random(&mut rng);
        self.state.time = 0.0;
        self.state.distance = 0.0;
        self.state.finished = false;
        let (p, h, v) = self.at(0.0);
        (self.state.position, self.state.heading, self.state.speed) = (p, h, v);
        self.state.gait_phase = 0.0;
        self.pose();
        Ok(())
    }

    fn step(&mut self, dt: f64) -> target_walker::Result<()> {
        let s = &mut self.state;
        s.time += dt;
        let total = 3.0 * self.leg / self.speed + self.pause;
        let (p, h, v) = {
            let t = s.time.min(total);
            self.at(t)
        };
        let s = &mut self.state;
        s.distance += (p - s.position).length();
        (s.position, s.heading, s.speed) = (p, h, v);
        s.gait_phase = self.body.gait_phase(s.distance);
        s.finished = s.time >= total;
        self.pose();
        Ok(())
    }

    fn state(&self) -> &TargetState {
        &self.state
    }

    fn centre(&self) -> DVec3 {
        self.state.position + DVec3::Z * (0.68 * self.body.height)
    }
}

/// The CPU renderer with Gaussian sensor noise on every RGB value.
struct GrainyCamera {
    inner: CpuRenderer,
    sigma: f32,
    rng: ChaCha8Rng,
}

impl Camera for GrainyCamera {
    fn model(&self) -> &CameraModel {
        self.inner.model()
    }

    fn render(
        &mut self,
        scene: &Scene,
        pose: &CameraPose,
        frame: &mut Frame,
    ) -> cam_render::Result<()> {
        self.inner.render(scene, pose, frame)?;
        for v in frame.rgb.iter_mut() {
            // Irwin-Hall approximation of a unit Gaussian: cheap and deterministic.
            let n: f32 = (0..4).map(|_| self.rng.random::<f32>()).sum::<f32>() - 2.0;
            *v = (*v as f32 + self.sigma * 1.73 * n)
                .round()
                .clamp(0.0, 255.0) as u8;
        }
        Ok(())
    }
}

fn env(sc: &Scenario) -> anyhow::Result<TrackingEnv> {
    let mut parts = Parts::paper(sc)?;
    parts.target = Box::new(OutAndBack::new(4.0, 0.35, 3.0));
    parts.camera = Box::new(GrainyCamera {
        inner: CpuRenderer::new(sc.camera, GroundTexture::default())?,
        sigma: 6.0,
        rng: ChaCha8Rng::seed_from_u64(7),
    });
    Ok(TrackingEnv::with_parts(sc.clone(), parts)?)
}

fn main() -> anyhow::Result<()> {
    let sc = Scenario {
        name: "out-and-back".into(),
        ..Scenario::default()
    };
    let episodes = 3;
    // Every controller by its registry name; the shipped model is found from any
    // directory of a checkout.
    let mut controllers = Vec::new();
    for name in ["hover", "kcf", "oracle", "learned"] {
        match name.parse::<ControllerSpec>().and_then(|c| c.build(&sc)) {
            Ok(c) => controllers.push((name, c)),
            Err(e) => println!("{name}: skipped ({e})"),
        }
    }
    let mut last = String::new();
    for (name, ctrl) in controllers.iter_mut() {
        let mut e = env(&sc)?;
        let eps: Vec<EpisodeMetrics> = (0..episodes)
            .map(|k| run_episode(&mut e, ctrl.as_mut(), k, 100 + k as u64, None))
            .collect::<Result<_, _>>()?;
        last = Summary::of(&eps).line();
        println!("{name}: {last}");
    }
    println!("{last}");
    Ok(())
}
